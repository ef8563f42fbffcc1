"""Videos in the campaign: `video:PATH` at `session run`'s prompt on the emulated rig, `session measure`."""

import json
import os
import shutil
import sys

import pytest
from conftest import ruler_args

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "experiment"))
from experiment_support import one_line_error, rig, rig_json, xdg  # noqa: E402, F401  (fixture)

from spinrig.host.emulator.harness import default_binary  # noqa: E402
from spinrig.host.experiment.shotlog import ShotLog  # noqa: E402


def answered(text, *args):
    """`rig ARGS` in-process with `text` typed at its prompts."""
    from click.testing import CliRunner

    from spinrig.host.cli.main import main

    return CliRunner().invoke(main, [str(a) for a in args], prog_name="rig", input=text)


def video_args(truth):
    return [a.replace("--ruler", "--video-ruler") for a in ruler_args(truth)]


def logged_shots(name):
    with ShotLog() as log:
        return log.shots(log.session(name))


@pytest.mark.emulator
@pytest.mark.slow
def test_video_entry_in_session_run_fills_both_bounces_and_spin(xdg, firmware_elf, clip):
    from pty_operator import PtyOperator
    from test_session_run import fire

    if not default_binary().exists():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")
    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    rig_json("--json", "session", "new", "filmed", "--spins", "-9", "--trials", "1")
    op = PtyOperator("--port", "emu://", "session", "run", "filmed", *video_args(truth))
    try:
        fire(op)
        op.send("video:/no/such/clip.mp4\r")
        op.expect(r"refused: .*no such file.*type the distance instead")
        op.expect(r"distance to the 2nd bounce .*: $")
        op.send(f"video:{truth['file']}\r")
        op.expect(r"2nd bounce\s+\d\.\d{4} m", timeout=120)
        op.expect(r"picture\s+\S+\.measure\.png")
        op.expect(r"use the video's .*: $")
        op.send("\r")
        op.expect(r"logged -9 Hz trial 1: ([\d.]+) m at (-[\d.]+) Hz \(video\)")
        assert op.wait() == 0
    finally:
        op.close()
    (shot,) = logged_shots("filmed")
    assert shot.spin_source == "video" and shot.video_path == truth["file"]
    assert abs(shot.distance_m - truth["second_bounce_m"]) < 0.006
    assert abs(shot.first_bounce_m - truth["first_bounce_m"]) < 0.006
    assert abs(shot.spin_hz - truth["spin_hz"]) < 0.09
    assert shot.video()["bounces"][0]["e_y"] == pytest.approx(truth["e_y"], abs=0.06)


def _fired_session(name, spins, distances):
    """A session whose shots were fired and typed in (imported as a run would have logged them)."""
    rig_json(
        "--json", "session", "new", name, "--spins", ",".join(map(str, spins)), "--trials", "1", "--order", "as-given"
    )
    with ShotLog() as log:
        s = log.session(name)
        for slot, distance in zip(log.plan(s), distances):
            shot_id = log.record_firing(
                s,
                slot,
                target_hz=slot.setting_hz,
                motor_a_hz=None,
                motor_b_hz=None,
                valve_ms=0,
                device_shot=None,
                predicted_m=None,
            )
            if distance is not None:
                log.record_measurement(shot_id, distance_m=distance, spin_hz=slot.setting_hz, spin_source="setting")


@pytest.mark.slow
def test_session_measure_matches_by_shot_number_shows_the_list_then_stores(xdg, clip, tmp_path):
    back, top = clip("backspin", spin_hz=-9.0, fit_until_m=3.7), clip("topspin", spin_hz=12.0, seed=5, fit_until_m=3.7)
    _fired_session("later", [-9, 12], [3.40, None])
    folder = tmp_path / "clips"
    folder.mkdir()
    shutil.copy(top["file"], folder / "shot2.mp4")  # named by shot number, listed first by name
    shutil.copy(back["file"], folder / "shot1.mp4")
    listed = answered("n\n", "session", "measure", "later", folder, *video_args(back))
    assert listed.exit_code == 0, listed.stderr
    assert "by the shot number" in listed.stdout and "nothing written" in listed.stdout
    assert all(s.video_path is None for s in logged_shots("later"))

    doc = json.loads(rig("session", "measure", "later", folder, *video_args(back), "--yes", "--json").stdout)
    assert doc["written"] and [r["shot"] for r in doc["shots"]] == [1, 2]
    first, second = logged_shots("later")
    assert first.distance_m == 3.40 and first.spin_source == "setting"  # typed numbers kept
    assert first.video_path.endswith("shot1.mp4") and first.video()["spin_hz"] < 0
    assert second.status == "ok" and second.spin_source == "video"  # the pending shot took the video's
    assert abs(second.distance_m - top["second_bounce_m"]) < 0.006


@pytest.mark.slow
def test_session_measure_replace_takes_the_videos_numbers(xdg, clip, tmp_path):
    back = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    _fired_session("redo", [-9], [3.40])
    folder = tmp_path / "clips"
    folder.mkdir()
    shutil.copy(back["file"], folder / "a.mp4")
    result = rig("session", "measure", "redo", folder, *video_args(back), "--replace", "--yes")
    assert result.exit_code == 0, result.stderr
    (shot,) = logged_shots("redo")
    assert shot.spin_source == "video" and abs(shot.distance_m - back["second_bounce_m"]) < 0.006


def test_session_measure_refuses_an_empty_folder_and_writes_nothing(xdg, tmp_path):
    _fired_session("empty", [-9], [3.40])
    (tmp_path / "clips").mkdir()
    assert "holds no videos" in one_line_error(rig("session", "measure", "empty", tmp_path / "clips"), 2)
    assert "not a folder" in one_line_error(rig("session", "measure", "empty", tmp_path / "none"), 2)
    line = one_line_error(
        rig("session", "measure", "empty", tmp_path, "--video-ruler", "1,1,1,1", "--video-ruler-m", "3"), 2
    )
    assert "zero length" in line
    line = one_line_error(
        rig("session", "measure", "empty", tmp_path, "--video-ruler", "1,1,1,1", "--video-ruler-m", "300cm"), 2
    )
    assert "zero length" in line  # 300cm taken: the marks are what is refused
    line = one_line_error(rig("session", "measure", "empty", tmp_path, "--video-ruler-m", "0,0"), 2)
    assert "--video-ruler-m" in line and "1 cm to 20 m" in line
    assert all(s.video_path is None for s in logged_shots("empty"))


SLIDES = dict(spin_hz=-9.0, mu=0.25, seed=8)  # the 1st bounce slides throughout: mu is the friction
ROLLS = dict(spin_hz=0.0, model="roll", seed=9)  # the ball rolls out of the 1st bounce: mu a lower bound


def _attach(clip, recipes):
    """The essay's measured shots, each given the analysis of a rendered video (as session measure
    stores), the recipes taken in turn; the analyses."""
    analysed = []
    for name, recipe in recipes:
        truth = clip(name, **recipe)
        analysed.append(json.loads(rig("measure", "video", truth["file"], *ruler_args(truth), "--json").stdout))
    rig_json("--json", "session", "import", "--essay", "essay")
    with ShotLog() as log:
        for n, shot in enumerate(log.shots(log.session("essay"), statuses=("ok",))):
            log.attach_video(shot.id, f"shot{n}.mp4", json.dumps(analysed[n % len(analysed)]))
    return analysed


@pytest.fixture
def essay_with_videos(xdg, clip):
    """The essay's measured shots, each with the analysis of one video whose 1st bounce slid throughout."""
    (analysed,) = _attach(clip, [("slides", SLIDES)])
    assert analysed["bounces"][0]["mu_kind"] == "sliding"
    return analysed


@pytest.mark.slow
def test_report_shows_measured_e_y_and_friction_per_setting(essay_with_videos):
    rows = rig_json("report", "essay", "--json")
    bounce = essay_with_videos["bounces"][0]
    assert all(r["e_y"] == pytest.approx(bounce["e_y"]) and r["mu"] == pytest.approx(bounce["mu"]) for r in rows)
    assert all(r["video_n"] == r["n"] == r["mu_n"] for r in rows)
    text = rig("report", "essay").stdout
    assert "e_y" in text and "mu" in text and f"{bounce['e_y']:.3f}" in text
    assert "0 left out" in text


@pytest.mark.slow
def test_report_and_calibrate_leave_out_mu_where_the_ball_stopped_sliding(xdg, clip):
    slid, rolled = _attach(clip, [("slides", SLIDES), ("rolls", ROLLS)])
    assert rolled["bounces"][0]["mu_kind"] == "lower_bound"
    rows = rig_json("report", "essay", "--json")
    assert all(r["mu"] == pytest.approx(slid["bounces"][0]["mu"]) for r in rows if r["mu_n"])
    videos, kept = sum(r["video_n"] for r in rows), sum(r["mu_n"] for r in rows)
    assert 0 < kept < videos
    text = rig("report", "essay").stdout
    assert f"{videos - kept} left out" in " ".join(text.split())
    held = rig_json("calibrate", "essay", "--video-bounce", "--json")
    assert held["fit"] == ["launch_vy_per_hz2"]
    assert (
        f"from the {kept} whose ball slid" in held["video_bounce"]
        and f"{videos - kept} left out" in held["video_bounce"]
    )


@pytest.mark.slow
def test_calibrate_fits_mu_when_no_video_shows_a_sliding_bounce(xdg, clip):
    _attach(clip, [("rolls", ROLLS)])
    assert all(r["mu"] is None and r["mu_n"] == 0 for r in rig_json("report", "essay", "--json"))
    result = rig("calibrate", "essay", "--video-bounce")
    assert result.exit_code == 0, result.stderr
    assert "mu not held" in result.stdout and "mu" in rig_json("calibrate", "essay", "--video-bounce", "--json")["fit"]


def test_report_without_videos_keeps_its_columns(xdg):
    rig_json("--json", "session", "import", "--essay", "essay")
    rows = rig_json("report", "essay", "--json")
    assert "e_y" not in rows[0] and "mu" not in rows[0]


@pytest.mark.slow
def test_calibrate_can_hold_e_y_and_mu_at_the_videos_values(essay_with_videos):
    held = rig_json("calibrate", "essay", "--video-bounce", "--json")
    assert held["fit"] == ["launch_vy_per_hz2"]  # mu is the videos', no longer fitted
    free = rig_json("calibrate", "essay", "--json")
    assert "mu" in free["fit"] and held["rms_m"] != free["rms_m"]


def test_calibrate_video_bounce_without_videos_exits_2(xdg):
    rig_json("--json", "session", "import", "--essay", "essay")
    assert "no shot measured from video" in one_line_error(rig("calibrate", "essay", "--video-bounce"), 2)


def test_camera_numbers_in_file_names_are_no_shot_numbers(xdg):
    from pathlib import Path

    from spinrig.host.experiment.video.shots import match

    _fired_session("cam", list(range(-9, 1)), [3.0] * 10)  # ten shots
    shots = logged_shots("cam")
    camera = [Path(f"C{n:04d}.MP4") for n in range(3, 11)]  # a camera's own numbering, unique and in range
    pairs, how = match(camera, shots)
    assert how.startswith("in order") and [s.position + 1 for _, s in pairs] == list(range(1, 9))
    for names, numbers in (
        (["shot7.mp4", "shot3.mp4"], [7, 3]),
        (["shot_07.mp4", "shot_03.mp4"], [7, 3]),
        (["s07.mp4", "s03.mp4"], [7, 3]),
        (["take #7.mp4", "take #3.mp4"], [7, 3]),
        (["C0009_shot7.mp4", "C0005_shot3.mp4"], [7, 3]),  # the shot's number, not the camera's
    ):
        pairs, how = match([Path(n) for n in names], shots)
        assert "shot number" in how, names
        assert {v.name: s.position + 1 for v, s in pairs} == dict(zip(names, numbers))


BALL_SCALE = "warning: no --video-ruler: scale from the ball's size"
FIX = "--video-ruler X1,Y1,X2,Y2 --video-ruler-m 1m"


@pytest.mark.slow
def test_session_measure_without_a_ruler_warns_once_and_stores_the_scale_source(xdg, clip, tmp_path):
    back = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    _fired_session("unruled", [-9, 12], [None, None])
    folder = tmp_path / "clips"
    folder.mkdir()
    for n in (1, 2):
        shutil.copy(back["file"], folder / f"shot{n}.mp4")
    result = rig("session", "measure", "unruled", folder, "--yes", "--json")
    assert result.exit_code == 0, result.stderr
    (line,) = [w for w in result.stderr.splitlines() if "warning" in w]  # once, for both videos
    assert line.startswith(BALL_SCALE) and line.endswith(FIX)
    assert [s.video()["scale_source"] for s in logged_shots("unruled")] == ["ball", "ball"]

    _fired_session("ruled", [-9], [None])
    ruled = rig("session", "measure", "ruled", folder, *video_args(back), "--yes", "--json")
    assert ruled.exit_code == 0 and "warning" not in ruled.stderr
    assert logged_shots("ruled")[0].video()["scale_source"] == "ruler"


@pytest.mark.slow
def test_session_run_without_a_ruler_warns_once_at_the_first_video(xdg, firmware_elf, clip):
    from pty_operator import PtyOperator
    from test_session_run import fire

    if not default_binary().exists():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")
    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    rig_json("--json", "session", "new", "unruled-run", "--spins", "-9", "--trials", "1")
    op = PtyOperator("--port", "emu://", "session", "run", "unruled-run")
    try:
        fire(op)
        op.send("video:/no/such/clip.mp4\r")
        op.expect(BALL_SCALE + r".*" + FIX + "\r?\n")
        op.expect(r"refused: .*type the distance instead")
        op.send(f"video:{truth['file']}\r")
        op.expect(r"2nd bounce\s+\d\.\d{4} m", timeout=120)
        op.expect(r"use the video's .*: $")
        op.send("\r")
        op.expect(r"logged -9 Hz trial 1")
        assert op.wait() == 0
    finally:
        op.close()
    assert op.text.count(BALL_SCALE) == 1
    assert logged_shots("unruled-run")[0].video()["scale_source"] == "ball"
