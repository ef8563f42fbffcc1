"""`rig session new/list/show/export/import` and `rig measure`: parsing, output, files, exit codes."""

import json
import re

import pytest
from experiment_support import one_line_error, rig, rig_json, xdg  # noqa: F401  (fixture)

from spinrig.host.experiment.shotlog import ShotLog, ShotLogError


def test_new_plans_every_setting_times_trials_and_show_lists_the_plan(xdg):
    made = rig_json("--json", "session", "new", "sweep", "--spins", "-12,-9.5,0,9.5,12", "--trials", "3")
    assert made["shots"] == 15 and made["spins"] == [-12, -9.5, 0, 9.5, 12] and made["order"] == "as-given"
    shown = rig_json("session", "show", "sweep", "--json")
    assert [(p["setting_hz"], p["trial"]) for p in shown["plan"][:4]] == [(-12, 1), (-12, 2), (-12, 3), (-9.5, 1)]
    assert shown["progress"] == {"planned": 15, "measured": 0, "skipped": 0, "pending": 0}
    text = rig("session", "show", "sweep")
    assert text.exit_code == 0 and "0 of 15 measured" in text.stdout and "rig session run sweep" in text.stdout
    listed = rig_json("session", "list", "--json")
    assert [(r["name"], r["planned"], r["measured"]) for r in listed] == [("sweep", 15, 0)]


def test_random_order_stores_its_seed_and_replays_it(xdg):
    first = rig_json("--json", "session", "new", "a", "--spins", "-7,0,7", "--trials", "2", "--order", "random")
    assert isinstance(first["seed"], int)
    rig_json(
        "--json",
        "session",
        "new",
        "b",
        "--spins",
        "-7,0,7",
        "--trials",
        "2",
        "--order",
        "random",
        "--seed",
        str(first["seed"]),
    )
    plans = [[(p["setting_hz"], p["trial"]) for p in rig_json("session", "show", n, "--json")["plan"]] for n in "ab"]
    assert plans[0] == plans[1]
    assert sorted(plans[0]) == [(-7, 1), (-7, 2), (0, 1), (0, 2), (7, 1), (7, 2)]


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--spins", "-12,abc"], "abc"),
        (["--spins", "-12,99"], "between -16 and 16"),
        (["--spins", "-12,,4"], "separated by commas"),
        (["--spins", "4,4"], "twice"),
        (["--spins", "4", "--trials", "0"], "--trials"),
        (["--spins", "4", "--order", "shuffled"], "--order"),
    ],
)
def test_new_refuses_bad_plans_with_one_line_and_exit_2(xdg, args, fragment):
    line = one_line_error(rig("session", "new", "bad", *args), 2)
    assert fragment in line and "rig session new" in line


def test_bad_names_and_duplicate_or_unknown_sessions_exit_2(xdg):
    assert "not a session name" in one_line_error(rig("session", "new", "no/slash", "--spins", "4"), 2)
    rig_json("--json", "session", "new", "dup", "--spins", "4")
    assert "already exists" in one_line_error(rig("session", "new", "dup", "--spins", "5"), 2)
    unknown = one_line_error(rig("session", "show", "other"), 2)
    assert "no session named 'other'" in unknown and "`rig session list`" in unknown and "dup" not in unknown
    assert "did you mean 'dup'?" in one_line_error(rig("session", "show", "dupp"), 2)
    assert "FILE" in one_line_error(rig("session", "import"), 2)


def _measured_session(name="m"):
    rig_json("--json", "session", "new", name, "--spins", "-10,10", "--trials", "2")
    with ShotLog() as log:
        s = log.session(name)
        for slot, spin, dist in zip(log.plan(s), (-10.1, -9.9, 10.0, 9.8), (3.49, 3.51, 3.02, 3.06)):
            shot = log.record_firing(
                s,
                slot,
                target_hz=slot.setting_hz,
                motor_a_hz=spin,
                motor_b_hz=spin,
                valve_ms=0,
                device_shot=slot.position + 1,
                predicted_m=3.2,
            )
            log.record_measurement(shot, distance_m=dist, spin_hz=spin, spin_source="motors", entry=f"{dist}")
        log.record_skip(s, log.plan(s)[0], note="extra record kept for the audit trail")


OLD_NAME = "weird name $(id)"  # an older spinrig took any name


def _with_old_name(name="m"):
    with ShotLog() as log:  # as an older spinrig wrote it: today's rule for new names never ran
        log.db.execute("UPDATE sessions SET name = ? WHERE name = ?", (OLD_NAME, name))


def test_a_session_whose_name_breaks_todays_rule_can_still_be_used(xdg, tmp_path):
    _measured_session()
    _with_old_name()
    assert rig_json("session", "show", OLD_NAME, "--json")["session"]["name"] == OLD_NAME
    assert rig("report", OLD_NAME).exit_code == 0
    exported = rig("session", "export", OLD_NAME, "--json")
    assert exported.exit_code == 0 and len(json.loads(exported.stdout)["shots"]) == 5
    refused = one_line_error(rig("session", "delete", OLD_NAME), 2)
    assert "`rig session rename 'weird name $(id)' NEW`" in refused
    assert "not a session name" in one_line_error(rig("session", "rename", OLD_NAME, "still weird", "--yes"), 2)
    assert rig("session", "rename", OLD_NAME, "tidy", "--yes").exit_code == 0
    assert rig_json("session", "list", "--json")[0]["name"] == "tidy"
    _with_old_name("tidy")
    deleted = rig_json("--json", "session", "delete", OLD_NAME, "--force", "--yes")
    backup = deleted["backup"]
    assert deleted["shots"] == 5 and "/" not in backup.rsplit("/", 1)[1].removeprefix("weird_name___id_")
    assert backup.rsplit("/", 1)[1].startswith("weird_name___id_-")
    assert rig_json("session", "list", "--json") == []
    assert "not a session name" in one_line_error(rig("session", "import", backup), 2)
    assert rig("session", "import", backup, "--name", "restored").exit_code == 0
    assert rig_json("session", "export", "restored", "--json")["shots"] == json.loads(exported.stdout)["shots"]


def test_the_restore_hint_of_a_deleted_old_name_asks_for_a_new_name(xdg):
    _measured_session()
    _with_old_name()
    said = rig("session", "delete", OLD_NAME, "--force", "--yes")
    assert said.exit_code == 0 and "--name NEW (letters, digits" in said.stdout, said.output


def test_export_json_then_import_reproduces_every_record(xdg, tmp_path):
    _measured_session()
    exported = rig("session", "export", "m", "--json")
    path = tmp_path / "m.json"
    path.write_text(exported.stdout)
    again = rig("session", "import", str(path), "--name", "m2")
    assert again.exit_code == 0, again.stderr
    original, copy = json.loads(exported.stdout), rig_json("session", "export", "m2", "--json")
    assert copy["session"] == {**original["session"], "name": "m2"}
    assert copy["plan"] == original["plan"] and copy["shots"] == original["shots"]
    assert len(copy["shots"]) == 5
    taken = one_line_error(rig("session", "import", str(path)), 2)
    assert "already exists" in taken and f"`rig session import {path} --name NEW`" in taken


def test_export_csv_then_import_keeps_the_measurements(xdg, tmp_path):
    _measured_session()
    out = tmp_path / "m.csv"
    assert rig("session", "export", "m", "--csv", str(out)).exit_code == 0
    assert out.read_text().splitlines()[0].startswith("session,position,setting_hz,trial,status")
    imported = rig("session", "import", str(out), "--name", "fromcsv")
    assert imported.exit_code == 0, imported.stderr
    shots = rig_json("session", "export", "fromcsv", "--json")["shots"]
    assert [(s["setting_hz"], s["trial"], s["status"], s["spin_hz"], s["distance_m"]) for s in shots] == [
        (-10, 1, "ok", -10.1, 3.49),
        (-10, 2, "ok", -9.9, 3.51),
        (10, 1, "ok", 10.0, 3.02),
        (10, 2, "ok", 9.8, 3.06),
        (-10, 1, "skipped", None, None),
    ]


@pytest.mark.parametrize(
    "row, fragment",
    [
        ("4,1,abc", "distance_m: 'abc' is not a number"),
        ("4,1,-3.2", "not a distance"),
        ("40,1,3.2", "out of range"),
        ("4,1,", "needs distance_m"),
    ],
)
def test_import_refuses_bad_rows_naming_the_line_and_stores_nothing(xdg, tmp_path, row, fragment):
    path = tmp_path / "bad.csv"
    path.write_text(f"setting_hz,trial,distance_m\n4,2,3.1\n{row}\n")
    line = one_line_error(rig("session", "import", str(path)), 2)
    assert fragment in line and "line 3" in line
    assert rig_json("session", "list", "--json") == []


def test_import_refuses_files_that_are_not_sessions(xdg, tmp_path):
    path = tmp_path / "x.json"
    path.write_text('{"hello": 1}')
    assert "not a spinrig-session document" in one_line_error(rig("session", "import", str(path)), 2)
    path.write_text('{"format": "spinrig-session", "schema": 99}')
    assert "newer spinrig" in one_line_error(rig("session", "import", str(path)), 2)
    path.write_text("garbage\n")
    assert "invalid JSON" in one_line_error(rig("session", "import", str(path)), 2), "not read as a CSV"


def test_a_corrupt_log_gives_one_line_and_exit_2_and_stays(xdg):
    db = xdg["data"] / "spinrig" / "shots.sqlite3"
    db.parent.mkdir(parents=True)
    db.write_bytes(b"\x00garbage" * 500)
    line = one_line_error(rig("session", "list"), 2)
    assert str(db) in line and "untouched" in line
    assert db.read_bytes() == b"\x00garbage" * 500


def test_db_option_and_env_choose_the_log_file(xdg, tmp_path, monkeypatch):
    other = tmp_path / "elsewhere.sqlite3"
    rig_json("--json", "session", "new", "here", "--spins", "4", "--db", str(other))
    assert other.exists() and rig_json("session", "list", "--json") == []
    monkeypatch.setenv("RIG_DB", str(other))
    assert [r["name"] for r in rig_json("session", "list", "--json")] == ["here"]


def test_reading_commands_never_create_a_log_behind_a_mistyped_db(xdg, tmp_path):
    typo = tmp_path / "nowhere" / "shots.sqlte3"
    for args in (
        ["session", "list"],
        ["session", "show", "x"],
        ["report", "x"],
        ["calibrate", "x"],
        ["session", "export", "x"],
    ):
        line = one_line_error(rig(*args, "--db", str(typo)), 2)
        assert f"no shot log at {typo}" in line and "--db" in line, args
    assert not typo.parent.exists()
    default = xdg["data"] / "spinrig"
    assert rig_json("session", "list", "--json") == [] and not default.exists()
    assert "no sessions yet" in one_line_error(rig("report", "essay"), 2) and not default.exists()


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--frames", "24"], 10.0),
        (["--frames", "6", "--per", "quarter"], 10.0),
        (["--frames", "28"], 240 / 28),
        (["--frames", "14", "--per", "quarter", "--backspin"], -240 / 56),
        (["--frames", "12", "--fps", "120"], 10.0),
    ],
)
def test_measure_spin_is_fps_over_frames(xdg, args, expected):
    assert rig_json("--json", "measure", "spin", *args)["spin_hz"] == pytest.approx(expected)


def test_measure_spin_reproduces_the_essays_video_spins(xdg):
    text = [rig("measure", "spin", "--frames", n, "--per", "quarter").stdout.split()[0] for n in (14, 16, 9, 8, 7)]
    assert text == ["4.29", "3.75", "6.67", "7.50", "8.57"]


def test_measure_distance_scales_pixels_by_the_ruler(xdg):
    assert rig_json("--json", "measure", "distance", "--pixels", "1490", "--ruler-pixels", "45")[
        "distance_m"
    ] == pytest.approx(3.3111, abs=1e-4)
    assert rig_json("--json", "measure", "distance", "--pixels", "1490", "--ruler-pixels", "90", "--ruler-m", "0.2")[
        "distance_m"
    ] == pytest.approx(3.3111, abs=1e-4)
    assert "--ruler-pixels" in one_line_error(rig("measure", "distance", "--pixels", "9", "--ruler-pixels", "0"), 2)
    assert "--frames" in one_line_error(rig("measure", "spin", "--frames", "-3"), 2)


@pytest.mark.parametrize("ruler", ["0.2", "0,2", "20cm", "200mm", "0.2m"])
def test_measure_distance_takes_the_ruler_length_in_the_distance_notation(xdg, ruler):
    answer = rig_json("--json", "measure", "distance", "--pixels", "1490", "--ruler-pixels", "90", "--ruler-m", ruler)
    assert answer["ruler_m"] == pytest.approx(0.2) and answer["distance_m"] == pytest.approx(3.3111, abs=1e-4)


@pytest.mark.parametrize("ruler", ["5mm", "21m", "-0.2", "px:1/ruler:2", "20 furlongs"])
def test_measure_distance_refuses_a_ruler_length_out_of_bounds_in_one_line(xdg, ruler):
    line = one_line_error(rig("measure", "distance", "--pixels", "1490", "--ruler-pixels", "90", "--ruler-m", ruler), 2)
    assert "--ruler-m" in line and "1 cm to 20 m" in line


def test_a_second_run_of_the_same_session_is_refused_while_one_holds_it(xdg):
    from spinrig.host.experiment.campaign import run_lock
    from spinrig.host.experiment.shotlog import default_db_path

    rig_json("--json", "session", "new", "busy", "--spins", "4")
    with run_lock(default_db_path(), "busy"):
        line = one_line_error(rig("--port", "loop://", "session", "run", "busy"), 2)
    assert "being run by another process" in line


def test_an_inconsistent_document_is_refused_whole(xdg, tmp_path):
    _measured_session()
    doc = rig_json("session", "export", "m", "--json")
    doc["shots"][2]["setting_hz"] = 4.0  # a shot at a setting the plan does not have
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(doc))
    assert "not in the plan" in one_line_error(rig("session", "import", path, "--name", "copy"), 2)
    assert [r["name"] for r in rig_json("session", "list", "--json")] == ["m"]


def _analysis_json(video):
    """A video analysis as `rig measure video --json` prints it (the same keys, plausible values)."""
    from spinrig.host.experiment.video.analysis import VideoResult

    def fitted(value):  # a fit's number, unrounded as the analysis leaves it
        return value * (1 + 1 / 3e4) + 1e-9 / 7

    bounce = {
        key: fitted(value)
        for key, value in dict(t_s=0.61, x_m=2.114, vx_in=3.21, vy_in=-2.95, vx_out=2.71, vy_out=1.84).items()
    }
    bounce |= {"e_y": fitted(0.624), "mu": fitted(0.412)}
    bounces = [
        {**bounce, "unc_m": fitted(0.021)},
        {**bounce, "t_s": fitted(1.12), "x_m": fitted(3.431), "unc_m": fitted(0.034)},
        {**bounce, "t_s": fitted(1.49), "x_m": fitted(4.02), "e_y": None, "mu": None, "unc_m": fitted(0.041)},
    ]
    result = VideoResult(
        file=str(video),
        fps=240.0,
        fps_source="--fps",
        frames=412,
        width=1920,
        height=1080,
        scale_px_per_m=fitted(321.44),
        scale_source="ball",
        ball_radius_px=fitted(10.45),
        origin_px=[121.5, 811.25],
        origin_source="first-seen",
        launch_frame=14,
        launch_speed_mps=fitted(5.612),
        launch_angle_deg=fitted(31.7),
        spin_hz=fitted(-9.61),
        spin_unc_hz=fitted(0.12),
        spin_after_hz=fitted(-3.02),
        spin_after_unc_hz=fitted(0.35),
        first_bounce_m=bounces[0]["x_m"],
        first_bounce_unc_m=bounces[0]["unc_m"],
        second_bounce_m=bounces[1]["x_m"],
        second_bounce_unc_m=bounces[1]["unc_m"],
        bounces=bounces,
        warnings=[
            "no --ruler or --scale: the scale (321.4 px/m) is estimated from the ball's 65 mm diameter, +-3.1 %: "
            "give --ruler for millimetres",
            "the ball was not seen at rest in the launcher: distances are from where it was first seen",
            "bounce 2: the ball left it rolling, so friction stopped early: mu >= 0.412",
            "the file says 30 fps: a phone's slow motion is often stored so; give the capture rate with --fps "
            "(e.g. --fps 240) or every speed and spin is off",
        ],
        analysis_s=fitted(1.84),
    )
    return json.dumps(result.to_dict())


def test_a_session_with_video_measured_shots_survives_export_delete_import(xdg, tmp_path):
    from spinrig.host.experiment.limits import MAX_NOTE

    rig_json("--json", "session", "new", "v", "--spins", "-10,10", "--trials", "1")
    video = tmp_path / "campaign videos" / "court 2" / "sweep-2026-05-01-shot-0001.mp4"
    analysis = _analysis_json(video)
    assert len(analysis) > MAX_NOTE  # longer than any free text field may be
    with ShotLog() as log:
        s = log.session("v")
        first, second = log.plan(s)
        kw = dict(motor_a_hz=-10.0, motor_b_hz=-10.0, valve_ms=0, device_shot=1, predicted_m=3.4)
        shot = log.record_firing(s, first, target_hz=-10.0, **kw)
        log.record_measurement(
            shot,
            distance_m=3.431,
            spin_hz=-9.61,
            spin_source="video",
            first_bounce_m=2.114,
            entry=f"video:{video}",
            video_path=str(video),
            video_json=analysis,
        )
        typed = log.record_firing(s, second, target_hz=10.0, **{**kw, "device_shot": 2})
        log.record_measurement(typed, distance_m=3.0, spin_hz=10.0, spin_source="motors", entry="3.0")
        log.attach_video(typed, str(video), analysis, {"distance_m": 3.05, "first_bounce_m": 2.0, "spin_hz": 9.8})
    exported = rig_json("session", "export", "v", "--json")
    backup = rig_json("--json", "session", "delete", "v", "--force", "--yes")["backup"]
    assert rig("session", "import", backup).exit_code == 0
    assert rig_json("session", "export", "v", "--json") == exported
    assert [json.loads(s["video_json"]) for s in exported["shots"]] == [json.loads(analysis)] * 2


@pytest.mark.parametrize(
    "change, fragment",
    [
        ({"video_json": "not json"}, "video_json: not a JSON document"),
        ({"video_json": "[1, 2]"}, "is not a video analysis"),
        ({"video_json": json.dumps({"warnings": ["x" * 300_000]})}, "at most 262144"),
        ({"video_path": "v" * 5000}, "video_path: 5000 characters"),
        ({"distance_m": 250.0}, "distance_m: 250 m is not a distance"),
        ({"spin_hz": float("nan")}, "spin_hz: nan is not a finite number"),
        ({"note": "n" * 3000}, "note: 3000 characters"),
    ],
)
def test_a_measurement_is_checked_as_an_import_would_check_it_and_nothing_stored(xdg, change, fragment):
    rig_json("--json", "session", "new", "v", "--spins", "-10", "--trials", "1")
    with ShotLog() as log:
        s = log.session("v")
        (slot,) = log.plan(s)
        shot = log.record_firing(
            s, slot, target_hz=-10.0, motor_a_hz=-10.0, motor_b_hz=-10.0, valve_ms=0, device_shot=1, predicted_m=3.4
        )
        values = {"distance_m": 3.4, "spin_hz": -9.6, "spin_source": "video", "video_path": "a.mp4", "video_json": "{}"}
        with pytest.raises(ShotLogError, match=re.escape(fragment)):
            log.record_measurement(shot, **{**values, **change})
        assert [r.status for r in log.shots(s)] == ["pending"]
        log.record_measurement(shot, **values)
        if "distance_m" not in change and "spin_hz" not in change and "note" not in change:
            with pytest.raises(ShotLogError, match=re.escape(fragment)):
                log.attach_video(shot, change.get("video_path", "a.mp4"), change.get("video_json", "{}"))
        assert log.shots(s)[0].video_json == "{}"
