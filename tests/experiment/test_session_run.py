"""`rig session run` end to end: the real firmware in the emulated rig, an operator on a real pty.

The emulated rig has no valve fitted (the firmware's default valve_pin = 0), so every shot goes
through the manual-valve prompt, as on the essay's rig with its hand-operated valve.
"""

import json
import sqlite3

import pytest
from experiment_support import rig, rig_json, xdg  # noqa: F401  (fixture)
from pty_operator import PtyOperator

from spinrig.host.emulator.harness import default_binary
from spinrig.host.experiment.shotlog import ShotLog, default_db_path

pytestmark = pytest.mark.emulator


@pytest.fixture
def campaign(xdg, firmware_elf):
    if not default_binary().exists():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")
    rig_json("--json", "session", "new", "court", "--spins", "-10,10", "--trials", "2")
    return "court"


def run_session(*extra):
    return PtyOperator("--port", "emu://", "session", "run", "court", *extra)


def fire(op):
    """From the load prompt to the first result prompt: spin up, READY, fire, manual valve."""
    op.expect(r"Enter = spin up")
    op.send("\r")
    op.expect(r"READY at [+-]\d+ Hz: f or Enter = fire")
    op.send("f")
    op.expect(r"press y to fire")
    op.send("y")
    op.expect(r"OPEN THE VALVE NOW")
    op.send("\r")
    op.expect(r"logged as shot record (\d+)")
    op.expect(r"distance to the 2nd bounce .*: $")


def confirm_a_shot(op):
    """From the load prompt to the `y` that confirms the shot (a fitted valve fires by itself)."""
    op.expect(r"Enter = spin up")
    op.send("\r")
    op.expect(r"f or Enter = fire")
    op.send("f")
    op.expect(r"press y to fire")
    op.send("y")


def answer(op, prompt, text):
    op.expect(prompt + r".*: $")
    op.send(text + "\r")


def results(op, distance, first="", spin=""):
    op.send(distance + "\r")
    answer(op, r"1st bounce", first)
    answer(op, r"measured spin", spin)
    return op.expect(r"logged ([+-]\d+) Hz trial (\d): ([\d.]+) m at ([+-][\d.]+) Hz \((\w+)\)")


def shots(status=None):
    with ShotLog() as log:
        return [s for s in log.shots(log.session("court")) if status is None or s.status == status]


def test_a_campaign_runs_end_to_end_refusing_bad_entries_at_every_prompt(campaign, tmp_path):
    op = run_session()
    try:
        op.expect(r"0 of 4 measured, 4 to go")
        # shot 1: a stray key at each key prompt, a cancelled confirmation, bad entries at each entry
        op.expect(r"prediction: 2nd bounce at [\d.]+ m")
        op.expect(r"Enter = spin up")
        op.send("x")
        op.expect(r"key 'x' does nothing here")
        op.send("\r")
        op.expect(r"READY after [\d.]+ s: A -\d+\.\d+ Hz, B -\d+\.\d+ Hz")
        op.expect(r"f or Enter = fire")
        op.send("x")
        op.expect(r"key 'x' does nothing here")
        op.send("f")
        op.expect(r"press y to fire")
        op.send("n")
        op.expect(r"not fired")
        op.expect(r"f or Enter = fire")
        op.send("\r")
        op.expect(r"press y to fire")
        op.send("y")
        op.expect(r"OPEN THE VALVE NOW")
        op.send("\r")
        op.expect(r"shot #\d+ at .*manual valve; opened by hand")
        op.expect(r"motors stopped while you measure")
        for bad, reason in (("abc", "not a number"), ("-3.4", "cannot be negative"), ("331", "beyond 20 m")):
            answer(op, r"distance to the 2nd bounce", bad)
            op.expect(r"refused: .*" + reason)
        answer(op, r"distance to the 2nd bounce", "px:1560/ruler:45")
        answer(op, r"1st bounce", "5")
        op.expect(r"refused: the 1st bounce \(5.000 m\) must come before the 2nd \(3.467 m\)")
        answer(op, r"1st bounce", "2.41")
        for bad, reason in (("fast", "not a number"), ("-20", "out of range"), ("9.8", "wrong sign")):
            answer(op, r"measured spin", bad)
            op.expect(r"refused: .*" + reason)
        answer(op, r"measured spin", "frames:6x4")
        logged = op.expect(r"logged -10 Hz trial 1: 3.467 m at -10.00 Hz \(video\), model [\d.]+ m")
        assert logged
        # shot 2: Enter keeps the defaults: no first bounce, spin from the motor speeds at firing
        fire(op)
        row = results(op, "3.52")
        assert row.group(5) == "motors" and abs(float(row.group(4)) + 10) < 0.2
        # shot 3: redo after firing, then fire it again
        fire(op)
        op.send("r")
        op.expect(r"shot record \d+ kept as redone; \+10 Hz trial 1 again")
        fire(op)
        results(op, "3.01", "1.95", "240/25")
        # shot 4: skip at READY, then the run ends
        op.expect(r"Enter = spin up")
        op.send("\r")
        op.expect(r"f or Enter = fire")
        op.send("s")
        op.expect(r"skipped \+10 Hz trial 2")
        op.expect(r"all 4 shots of court are done \(3 measured, 1 skipped\)")
        assert op.wait() == 0
    finally:
        op.close()
    screen = op.text
    statuses = [(s.setting_hz, s.trial, s.status) for s in shots()]
    assert statuses == [(-10, 1, "ok"), (-10, 2, "ok"), (10, 1, "redone"), (10, 1, "ok"), (10, 2, "skipped")]
    first, second, redone, third, _ = shots()
    assert (first.distance_m, first.first_bounce_m, first.spin_hz, first.spin_source) == (
        pytest.approx(1560 / 45 * 0.1),
        2.41,
        -10.0,
        "video",
    )
    assert first.entry == "px:1560/ruler:45; 1st 2.41; spin frames:6x4"
    assert first.valve_ms == 0 and first.valve_opened_at and abs(first.motor_a_hz + 10) < 0.2
    assert second.spin_source == "motors" and second.first_bounce_m is None
    assert second.spin_hz == pytest.approx((second.opened_a_hz + second.opened_b_hz) / 2)
    assert redone.distance_m is None and redone.motor_a_hz is not None
    assert (third.spin_hz, third.first_bounce_m) == (9.6, 1.95)

    # the skipped slot is offered again on request, and the run then completes the plan
    op = run_session("--include-skipped")
    try:
        op.expect(r"3 of 4 measured, 1 to go")
        fire(op)
        results(op, "2.98")
        op.expect(r"all 4 shots of court are done \(4 measured, 0 skipped\)")
        assert op.wait() == 0
    finally:
        op.close()
    assert [s.status for s in shots() if (s.setting_hz, s.trial) == (10, 2)] == ["skipped", "ok"]

    report = rig_json("report", "court", "--json")
    assert [(r["setting_hz"], r["n"]) for r in report] == [(-10, 2), (10, 2)]
    assert report[1]["distance_m"] == pytest.approx((3.01 + 2.98) / 2)
    assert report[1]["residual_m"] == pytest.approx(report[1]["distance_m"] - report[1]["predicted_m"])
    plot = tmp_path / "court.png"
    shown = rig("report", "court", "--plot", plot)
    assert shown.exit_code == 0 and "RMS residual" in shown.stdout
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and plot.stat().st_size > 20_000
    assert "spinning up" in screen and "OPEN THE VALVE NOW" in screen


def test_kill_9_mid_session_loses_nothing_recorded_and_resume_neither_loses_nor_duplicates(campaign):
    # run 1: shot 1 complete; shot 2 fired, its distance typed, killed at the next prompt
    op = run_session()
    try:
        fire(op)
        results(op, "3.50")
        fire(op)
        op.send("3.47\r")
        op.expect(r"1st bounce.*: $")
        op.kill9()
    finally:
        op.close()
    done, pending = shots("ok"), shots("pending")
    assert [(s.setting_hz, s.trial, s.distance_m) for s in done] == [(-10, 1, 3.5)]
    assert [(s.setting_hz, s.trial, s.distance_m) for s in pending] == [(-10, 2, None)]
    fired_id = pending[0].id
    assert pending[0].motor_a_hz is not None, "the SHOT event was committed before the prompt"

    # run 2: the fired shot comes first and only needs its results; then a kill during spin-up
    op = run_session()
    try:
        op.expect(r"1 of 4 measured, 3 to go")
        op.expect(rf"fired at .* \(shot record {fired_id}\) but its result was not entered")
        op.expect(r"distance to the 2nd bounce .*: $")
        results(op, "3.47")
        op.expect(r"Enter = spin up")
        op.send("\r")
        op.expect(r"spinning up")
        op.kill9()
    finally:
        op.close()
    assert [(s.id, s.setting_hz, s.trial, s.distance_m) for s in shots("ok")] == [
        (done[0].id, -10, 1, 3.5),
        (fired_id, -10, 2, 3.47),
    ]
    assert shots("pending") == []

    # run 3: the campaign completes from where it stopped
    op = run_session()
    try:
        op.expect(r"2 of 4 measured, 2 to go")
        fire(op)
        results(op, "3.02")
        fire(op)
        results(op, "3.04")
        op.expect(r"all 4 shots of court are done \(4 measured, 0 skipped\)")
        assert op.wait() == 0
    finally:
        op.close()
    everything = shots()
    assert [(s.setting_hz, s.trial, s.status) for s in everything] == [
        (-10, 1, "ok"),
        (-10, 2, "ok"),
        (10, 1, "ok"),
        (10, 2, "ok"),
    ], "a shot was lost or duplicated"
    assert [s.distance_m for s in everything] == [3.5, 3.47, 3.02, 3.04]
    db = sqlite3.connect(default_db_path())
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_quit_and_ctrl_c_keep_a_fired_shot_for_the_next_run(campaign):
    op = PtyOperator("--json", "--port", "emu://", "session", "run", "court")
    try:
        fire(op)
        op.send("q")
        summary = json.loads(op.expect(r"\{.*\"finished\": false.*\}").group(0))
        assert op.wait() == 0
    finally:
        op.close()
    assert summary["pending"] == 1 and summary["measured"] == 0 and summary["this_run"]["measured"] == 0
    op = run_session()
    try:
        op.expect(r"but its result was not entered")
        op.expect(r"distance to the 2nd bounce .*: $")
        op.send("3.4\x03")
        op.expect(r"rig: interrupted\r?\n")
        assert op.wait() == 130
    finally:
        op.close()
    assert "motors stopped" not in op.text, "this run never started them: nothing to claim"
    assert [s.status for s in shots()] == ["pending"]


def test_px_entries_scale_by_a_ruler_m_given_in_the_distance_notation(campaign):
    import subprocess

    from pty_operator import RIG

    answers = "\n".join(["", "f", "y", "", "px:1490/ruler:90", "", "", "q"]) + "\n"
    done = subprocess.run(
        [RIG, "--port", "emu://", "session", "run", "court", "--ruler-m", "20cm"],
        input=answers,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "= 3.311 m" in done.stderr
    assert [(s.distance_m, s.entry) for s in shots("ok")] == [(pytest.approx(3.3111, abs=1e-4), "px:1490/ruler:90")]
    refused = subprocess.run(
        [RIG, "--port", "emu://", "session", "run", "court", "--ruler-m", "3 furlongs"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1, refused.stderr
    assert "--ruler-m" in refused.stderr and "1 cm to 20 m" in refused.stderr
    assert len(shots()) == 1, "a refused option fires nothing"


def test_piped_answers_work_without_a_terminal_and_keep_spinning_leaves_the_motors_on(campaign):
    import subprocess

    from pty_operator import RIG

    answers = (
        "\n".join(
            [
                "",
                "f",
                "y",
                "",
                "3.45",
                "",
                "",  # shot 1: defaults
                "",
                "f",
                "y",
                "",
                "-2",
                "3.5",
                "2.4",
                "frames:24",  # shot 2: one refusal
                "q",
            ]
        )
        + "\n"
    )
    done = subprocess.run(
        [RIG, "--port", "emu://", "session", "run", "court", "--keep-spinning"],
        input=answers,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "motors stopped while you measure" not in done.stdout + done.stderr
    assert "refused: distance cannot be negative" in done.stderr
    assert [(s.setting_hz, s.trial, s.distance_m, s.spin_source) for s in shots()] == [
        (-10, 1, 3.45, "motors"),
        (-10, 2, 3.5, "video"),
    ]
    assert "stopped: 2 of 4 measured" in done.stdout


def test_a_calibrated_profile_predicts_for_rig_spin(xdg, firmware_elf, tmp_path):
    path = tmp_path / "court.csv"
    path.write_text(
        "setting_hz,trial,distance_m\n"
        + "".join(f"{hz},{t},{d}\n" for hz, d in ((-10, 3.9), (0, 3.6), (10, 3.3)) for t in (1, 2))
    )
    assert rig("session", "import", path).exit_code == 0
    assert rig("calibrate", "court", "--save-profile", "court-fit").exit_code == 0
    spun = rig_json("--json", "--port", "emu://", "spin", "4", "--until-ready", "--profile", "court-fit")
    from spinrig import sim

    measured = sum(spun["measured_hz"]) / 2
    assert spun["ready"] is True
    assert spun["predicted_distance_m"] == pytest.approx(
        sim.predict(measured, profile="court-fit").distance_m, abs=0.01
    )
    assert abs(spun["predicted_distance_m"] - sim.predict(measured).distance_m) > 0.1, "the profile was not used"


def test_with_a_fitted_valve_the_firing_is_logged_while_the_valve_is_still_open(xdg, firmware_elf, tmp_path):
    """A kill -9 during the valve pulse must not lose the ball that flew; the pulse itself is
    never cut short by the STOP that follows the shot."""
    from spinrig.host.emulator.harness import Emulator

    pulse_ms = 2000
    with Emulator(firmware_elf, eeprom=tmp_path / "eeprom.bin", ppr=20, speed=1.0) as emu:
        for key, value in (("valve_pin", 8), ("valve_ms", pulse_ms)):
            assert rig("--port", emu.port, "config", "set", key, value).exit_code == 0
        rig_json("--json", "session", "new", "valve", "--spins", "8", "--trials", "2")
        op = PtyOperator("--port", emu.port, "session", "run", "valve")
        try:
            confirm_a_shot(op)
            op.expect(r"logged as shot record (\d+)")
            assert emu.status()["gpio"]["8"]["level"] == 1, "logged before the pulse ended"
            op.expect(r"motors stopped while you measure")
            valve = emu.status()["gpio"]["8"]
            assert valve["pulses"] == 1 and valve["last_high_s"] == pytest.approx(pulse_ms / 1000, abs=0.01)
            op.expect(r"distance to the 2nd bounce .*: $")
            op.kill9()
        finally:
            op.close()
    with ShotLog() as log:
        (pending,) = log.shots(log.session("valve"), statuses=("pending",))
    assert pending.valve_ms == pulse_ms and pending.motor_a_hz == pytest.approx(8, abs=0.2)


def test_entries_in_another_notation_are_echoed_as_the_value_they_mean(campaign):
    op = run_session("--no-first-bounce")
    try:
        fire(op)
        op.send("px:1490/ruler:45\r")
        op.expect(r"= 3\.311 m")
        answer(op, r"measured spin", "frames:24")
        op.expect(r"= -10\.00 Hz")
        logged = op.expect(r"logged ([+-]\d+) Hz trial (\d): ([\d.]+) m at ([+-][\d.]+) Hz \((\w+)\)")
        op.expect(r"Enter = spin up")
        op.send("q")
        assert op.wait() == 0
    finally:
        op.close()
    assert logged.group(3) == "3.311" and logged.group(4) == "-10.00" and logged.group(5) == "video"
    assert "= 3.311" not in op.text.split("measured spin")[-1], "a plain number is not echoed"


def test_a_firing_record_that_cannot_be_written_fires_nothing(xdg, firmware_elf, tmp_path):
    """The log's disk is full for the run (RLIMIT_FSIZE): the firing record cannot be committed,
    so FIRE never goes out, and the operator is told why in one line (exit 2)."""
    from spinrig.host.emulator.harness import Emulator

    with Emulator(firmware_elf, eeprom=tmp_path / "eeprom.bin", ppr=20, speed=1.0) as emu:
        assert rig("--port", emu.port, "config", "set", "valve_pin", 8).exit_code == 0
        rig_json("--json", "session", "new", "full", "--spins", "8", "--trials", "2")
        # an open reader keeps the log's -wal and -shm files in place, so only new writes need room
        reader = sqlite3.connect(default_db_path())
        assert reader.execute("SELECT COUNT(*) FROM shots").fetchone() == (0,)
        op = PtyOperator("--port", emu.port, "session", "run", "full", file_size_limit=16)
        try:
            confirm_a_shot(op)
            line = op.expect(r"rig: (cannot write to the shot log .*)\r?\n").group(1)
            assert op.wait() == 2
        finally:
            op.close()
        print(line)
        assert "nothing was fired" in line and ("full" in line or "I/O" in line), line
        valve = emu.status()["gpio"]["8"]
        assert valve["rises"] == 0, "FIRE went out without its record"
    assert reader.execute("SELECT COUNT(*) FROM shots").fetchone() == (0,)
    assert "Traceback" not in op.text and "internal error" not in op.text


def test_ctrl_c_while_the_motors_run_stops_them_and_keeps_every_fired_shot(campaign):
    op = run_session("--keep-spinning")  # the motors run on while the results are typed
    try:
        fire(op)
        results(op, "3.41")
        fire(op)
        op.send("3.3\x03")  # Ctrl-C typed at the terminal, a fired shot not yet measured
        code = op.wait()
    finally:
        op.close()
    assert code == 130, op.text
    assert op.text.strip().splitlines()[-1] == "rig: interrupted: motors stopped", op.text
    assert op.text.count("interrupted") == 1, op.text
    assert [(s.setting_hz, s.trial, s.status, s.distance_m) for s in shots()] == [
        (-10, 1, "ok", 3.41),
        (-10, 2, "pending", None),
    ], "every ball that flew is in the log"


def test_ctrl_c_at_the_manual_valve_prompt_leaves_the_firing_for_the_next_run(campaign):
    """FIRE is out and the valve window open: only the operator knows whether the ball flew, so the
    firing record stays `firing` and the next run asks, as after a kill -9 in the fire window."""
    op = run_session()
    try:
        op.expect(r"Enter = spin up")
        op.send("\r")
        op.expect(r"READY at [+-]\d+ Hz: f or Enter = fire")
        op.send("f")
        op.expect(r"press y to fire")
        op.send("y")
        op.expect(r"OPEN THE VALVE NOW")
        op.send("\x03")
        code = op.wait()
    finally:
        op.close()
    assert code == 130, op.text
    assert op.text.strip().splitlines()[-1] == "rig: interrupted: motors stopped", op.text
    assert [(s.setting_hz, s.trial, s.status) for s in shots()] == [(-10, 1, "firing")]
    op = run_session()
    try:
        op.expect(r"this slot was being fired at .* when the run ended")
        op.expect(r"did the ball fly\?")
        op.send("n")
        op.expect(r"kept as not fired; -10 Hz trial 1 again")
        fire(op)
        results(op, "3.44")
        op.expect(r"Enter = spin up")
        op.send("q")
        assert op.wait() == 0
    finally:
        op.close()
    assert [(s.setting_hz, s.trial, s.status, s.distance_m) for s in shots()] == [
        (-10, 1, "not_fired", None),
        (-10, 1, "ok", 3.44),
    ]
