"""`rig` end to end against the real firmware image running in the emulated rig (emu://, simavr)."""

import json
import os
import re
import signal
import subprocess
import time

import pytest
from host_support import PtyRig, held_spin, motor_duties, rig_command, rig_environment, spawn_rig

import spinrig.host.cli.exitcodes as errors
from spinrig import protocol as P
from spinrig import sim

pytestmark = pytest.mark.emulator

READY_KEYS = {
    "ready",
    "time_to_ready_s",
    "target_hz",
    "measured_hz",
    "predicted_distance_m",
    "predicted_first_bounce_m",
    "open_loop",
    "verified",
}


def wait_for_motion(emu, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if any(abs(d) > 0.05 for d in motor_duties(emu)):
            return
        time.sleep(0.02)
    raise AssertionError("the motors never started")


@pytest.mark.parametrize("target", [10.0, 12.0, -12.0])
def test_until_ready_json_reports_speeds_within_2_percent_and_the_prediction(rig, cache_dir, target):
    result = rig("--port", "emu://", "spin", target, "--until-ready", "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert set(doc) == READY_KEYS
    assert doc["ready"] is True and doc["target_hz"] == target and doc["time_to_ready_s"] > 0
    assert doc["open_loop"] is False and doc["verified"] is True, "encoders measured these speeds"
    for measured in doc["measured_hz"]:
        assert abs(measured - target) <= 0.02 * abs(target)
    spin = sum(doc["measured_hz"]) / 2
    expected = sim.predict(spin)
    assert doc["predicted_distance_m"] == pytest.approx(expected.distance_m, abs=2e-3)
    assert doc["predicted_first_bounce_m"] == pytest.approx(expected.first_bounce_m, abs=2e-3)
    assert result.stderr == "", "--json is quiet on stderr"


def test_spin_shows_prediction_and_picture_before_spin_up_then_ready(rig, cache_dir):
    result = rig("--port", "emu://", "spin", "-12", "--until-ready")
    assert result.exit_code == 0, result.output
    out = result.stdout
    before = sim.predict(-12.0)
    assert f"predicted: 2nd bounce at {before.distance_m:.2f} m" in out
    assert "×" in out and "✱" in out, "the picture marks both bounces"
    assert out.index("predicted:") < out.index("READY after")
    assert "spin-up" in result.stderr, "progress goes to stderr"
    ready = next(line for line in out.splitlines() if line.startswith("READY after"))
    assert "motor A -12." in ready or "motor A -11.9" in ready
    assert "predicted at the measured" in out


def test_console_on_a_terminal_fires_with_the_manual_valve_stops_and_quits(emulated_rig, tmp_path):
    emu = emulated_rig()
    session = PtyRig("--port", emu.port, "spin", "-10", env=rig_environment(tmp_path))
    try:
        session.expect("[q]uit")
        session.type("f")
        session.expect("press y to fire")
        session.type("y")
        session.expect("OPEN THE VALVE NOW")
        session.type("\r")
        session.expect("shot #1")
        session.type("s")
        session.expect("motors stopped")
        session.type("q")
        assert session.wait() == 0
    finally:
        session.close()
    screen = session.screen
    order = [
        screen.index(mark) for mark in ("predicted: 2nd bounce", "spin-up", "READY after", "shot #1", "motors stopped")
    ]
    assert order == sorted(order)
    shot = next(line for line in screen.splitlines() if line.startswith("shot #1"))
    assert "manual valve; opened by hand" in shot
    emu.wait_sim(0.3)
    assert motor_duties(emu) == (0, 0)


def test_console_cancel_fires_nothing_and_quit_stops_the_motors(emulated_rig, tmp_path):
    emu = emulated_rig()
    session = PtyRig("--port", emu.port, "spin", "8", env=rig_environment(tmp_path))
    try:
        session.expect("[q]uit")
        session.type("\r")  # Enter = fire ...
        session.expect("press y to fire")
        session.type("n")  # ... but not confirmed
        session.expect("not fired")
        assert any(abs(d) > 0.05 for d in motor_duties(emu)), "still spinning while the console runs"
        session.type("q")
        assert session.wait() == 0
    finally:
        session.close()
    assert "shot #" not in session.screen
    emu.wait_sim(0.3)
    assert motor_duties(emu) == (0, 0), "q stops the motors (well before the 1 s lease)"


@pytest.mark.parametrize("signum,code", [(signal.SIGINT, errors.INTERRUPTED), (signal.SIGTERM, 128 + 15)])
def test_interrupt_during_spin_up_stops_the_motors_at_once(emulated_rig, tmp_path, signum, code):
    emu = emulated_rig(tau=(1.5, 1.5))  # a slow plant: still spinning up when the signal comes
    proc = spawn_rig(tmp_path, "--port", emu.port, "spin", "10", "--until-ready", "--timeout", "30")
    try:
        wait_for_motion(emu)
        assert emu.status()["motors"]["a"]["hz"] < 9.0, "interrupted during spin-up, not after"
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == code, err
    assert err.strip().splitlines()[-1].endswith("motors stopped")
    emu.wait_sim(0.3)  # a STOP ramps down in ~0.1 s; the lease would take 1 s
    assert motor_duties(emu) == (0, 0)


def test_cable_pull_exits_4_and_the_firmware_lease_stops_the_motors(emulated_rig, tmp_path):
    emu = emulated_rig()
    proc = held_spin(emu, tmp_path, 10)
    try:
        emu.inject("unplug")
        pulled = time.monotonic()
        out, err = proc.communicate(timeout=20)
        print(f"rig exited {time.monotonic() - pulled:.2f} s after the cable pull")
    finally:
        proc.kill()
    assert proc.returncode == errors.UNREACHABLE
    assert "lost the rig" in err.strip().splitlines()[-1]
    assert any(abs(d) > 0.05 for d in motor_duties(emu)), "nothing could send STOP over a pulled cable"
    emu.wait_sim(1.3)  # lease_ms = 1000: the firmware stops them itself
    assert motor_duties(emu) == (0, 0)


def test_a_second_rig_on_a_held_port_is_told_who_holds_it(emulated_rig, tmp_path):
    emu = emulated_rig()
    proc = held_spin(emu, tmp_path, 6)
    try:
        second = subprocess.run(
            rig_command("--port", emu.port, "status"),
            env=rig_environment(tmp_path),
            capture_output=True,
            text=True,
            timeout=30,
        )
    finally:
        proc.kill()
        proc.wait()
    assert second.returncode == errors.UNREACHABLE
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{emu.port} is in use (by pid {proc.pid})" in lines[0]


def test_a_second_host_polling_status_does_not_keep_a_killed_hosts_motors_running(emulated_rig, tmp_path):
    lease_s = 1.0  # lease_ms default
    emu = emulated_rig()
    emu.trace(True)
    proc = held_spin(emu, tmp_path, 10)
    emu.wait_sim(0.5)  # its keepalive renews the lease meanwhile
    proc.kill()  # SIGKILL: no STOP, no goodbye; only the lease can stop the motors
    proc.wait()
    killed = emu.ping()
    polls = []
    while emu.ping() - killed < 4.0:  # `rig --port PTY status` every 0.3 s, as a second program would
        out = subprocess.run(
            rig_command("--json", "--port", emu.port, "status"),
            env=rig_environment(tmp_path),
            capture_output=True,
            text=True,
            timeout=30,
        )
        assert out.returncode in (0, errors.UNREACHABLE), out.stderr  # 4: the port still closing
        if out.returncode == 0:
            polls.append(json.loads(out.stdout))
        time.sleep(0.3)
    emu.trace(False)
    events = emu.drain_events()
    last_rx_of_the_dead = max(e["t_end"] for e in events if e["ev"] == "rx" and e["t_end"] <= killed)
    cut = [e["t"] for e in events if e["ev"] == "duty" and e["duty"] == 0 and e["t"] > last_rx_of_the_dead]
    assert cut, "the motors never stopped"
    stopped_after = max(cut) - last_rx_of_the_dead
    talked = [e for e in events if e["ev"] == "rx" and killed < e["t_end"] < max(cut)]
    renewals = {p["counters"]["lease_renewals"] for p in polls}
    print(
        f"{len(polls)} second-host polls; motors off {stopped_after:.3f} s after the dead host's last frame; "
        f"second-host lease renewals: {max(renewals) - min(renewals)}"
    )
    assert len(polls) >= 3 and talked, "the second host must have talked while the motors still ran"
    assert stopped_after <= lease_s + 0.01
    assert len(renewals) == 1, "a second host's frames renewed the lease"
    assert polls[-1]["state"] == "IDLE" and motor_duties(emu) == (0, 0)
    assert polls[-1]["counters"]["lease_expiries"] >= 1


def test_emulator_killed_exits_4_with_one_line(emulated_rig, tmp_path):
    emu = emulated_rig()
    proc = held_spin(emu, tmp_path, 6)
    try:
        os.kill(emu.pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == errors.UNREACHABLE
    assert len(err.strip().splitlines()) == 1 and "lost the rig" in err


def test_a_real_fault_exits_5_and_clear_says_which(rig, emulated_rig):
    emu = emulated_rig()
    emu.inject("encoder", motor="a")
    result = rig("--port", emu.port, "spin", "10", "--until-ready")
    assert result.exit_code == errors.DEVICE_FAULT, result.output
    # no pulses from the start: the firmware calls it ENCODER_A or STALL_A (it cannot tell which)
    found = re.search(r"fault latched: ((ENCODER|STALL)_A): motor driven but ", result.stderr.strip().splitlines()[-1])
    assert found, result.stderr
    assert rig("--port", emu.port, "status").exit_code == errors.DEVICE_FAULT
    emu.clear("encoder")
    cleared = rig("--port", emu.port, "clear")
    assert cleared.exit_code == 0
    assert cleared.stdout.startswith(f"cleared FAULT: {found.group(1)}")
    after = rig("--json", "--port", emu.port, "status")
    assert after.exit_code == 0 and json.loads(after.stdout)["state"] == "IDLE"


def _config_value(rig, port, key):
    result = rig("--json", "--port", port, "config", "get", key)
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)["value"]


def test_config_set_then_save_persists_across_an_emulator_restart(rig, emulated_rig):
    emu = emulated_rig()
    assert rig("--port", emu.port, "config", "set", "lease_ms", "1500").exit_code == 0
    assert rig("--port", emu.port, "config", "set", "arm_ms", "4000").exit_code == 0
    assert _config_value(rig, emu.port, "arm_ms") == 4000
    saved = rig("--port", emu.port, "config", "save")
    assert saved.exit_code == 0 and saved.stdout.startswith("config saved to EEPROM")
    assert rig("--port", emu.port, "config", "set", "tol_pm", "50").exit_code == 0  # set, not saved
    emu.stop()
    emu = emulated_rig()  # the same EEPROM file, a fresh AVR
    assert _config_value(rig, emu.port, "lease_ms") == 1500
    assert _config_value(rig, emu.port, "arm_ms") == 4000
    assert _config_value(rig, emu.port, "tol_pm") == 20, "unsaved changes die with the RAM"
    listed = {row["name"]: row for row in json.loads(rig("--json", "--port", emu.port, "config", "list").stdout)}
    assert listed["lease_ms"]["value"] == 1500 and listed["lease_ms"]["default"] == 1000
    assert listed["lease_ms"]["unit"] == "ms" and (listed["lease_ms"]["min"], listed["lease_ms"]["max"]) == (100, 10000)


def test_config_set_right_after_rig_stop_waits_for_the_motors_to_stop(rig, emulated_rig):
    emu = emulated_rig()
    at_rest = rig("--port", emu.port, "config", "set", "slew_pm_s", "500")  # a ramp-down of ~1 s
    assert at_rest.exit_code == 0 and "waiting" not in at_rest.stderr, "at rest: nothing to wait for"
    for command in (["config", "set", "kp", "90"], ["config", "reset"]):
        assert rig("--port", emu.port, "--json", "spin", "10", "--until-ready", "--hold", "0.5").exit_code == 0
        assert rig("--port", emu.port, "stop").exit_code == 0
        assert any(abs(d) > 0.05 for d in motor_duties(emu)), "the motors should still be ramping down"
        result = rig("--port", emu.port, *command)
        assert result.exit_code == 0, result.output
        assert result.stderr.splitlines() == ["waiting for the motors to stop…"]
        assert result.stdout.startswith("kp = 90 " if command[1] == "set" else f"{len(P.CONFIG)} keys back")
        assert motor_duties(emu) == (0, 0)


def test_emu_url_keeps_its_eeprom_in_the_user_cache(rig, cache_dir):
    assert rig("--port", "emu://", "config", "set", "hold_ms", "450", "--save").exit_code == 0
    assert (cache_dir / "spinrig" / "emu-eeprom.bin").exists()
    assert _config_value(rig, "emu://", "hold_ms") == 450, "a new emu:// run boots from the saved EEPROM"
    assert rig("--port", "emu://", "config", "reset", "--save").exit_code == 0
    assert _config_value(rig, "emu://", "hold_ms") == 300


def test_tune_fits_the_emulated_motors_and_writes_on_yes(rig, emulated_rig):
    emu = emulated_rig()
    plant = {m: emu.status()["motors"][m]["params"] for m in ("a", "b")}
    result = rig("--json", "--port", emu.port, "tune", "--levels", "200,400,600", "--yes", "--no-save")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["written"] is True and doc["saved"] is False
    for fit in doc["fits"]:
        params = plant[fit["motor"]]
        # the emulated L298N + motor: steady speed = no_load * (duty - deadband) / (1 - deadband)
        assert fit["offset_pm"] == pytest.approx(1000 * params["deadband"], abs=3)
        assert fit["slope_pm_per_hz"] == pytest.approx(
            1000 * (1 - params["deadband"]) / params["no_load_hz"], rel=0.015
        )
        assert fit["tau_s"] == pytest.approx(params["tau_s"], rel=0.1)
    written = rig("--json", "--port", emu.port, "config", "get", "ff_slope_b_rev")
    assert json.loads(written.stdout)["value"] == doc["values"]["ff_slope_b_rev"]
    # the suggested PI, for the default setpoint weight, is the firmware's tuned 80 / 500 on this plant
    assert doc["sp_weight_pm"] == 500 and doc["closed_loop_tau_s"] == 0.1
    assert doc["values"]["kp"] == pytest.approx(80, rel=0.05) and doc["values"]["ki"] == pytest.approx(500, rel=0.05)


def test_monitor_logs_telemetry_to_csv(rig, cache_dir, tmp_path):
    log = tmp_path / "tel.csv"
    result = rig("--port", "emu://", "monitor", "--duration", "1", "--rate", "0.05", "--csv", log)
    assert result.exit_code == 0, result.output
    rows = log.read_text().splitlines()
    assert rows[0].startswith("t_s,state,target_hz,meas_a_hz")
    assert len(rows) > 10 and all(",IDLE," in row for row in rows[1:])
    assert "state BOOT -> IDLE" in result.stdout


def test_make_demo_runs_spin_minus_10_with_keys_from_a_pipe(cache_dir):
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "spinrig.host.cli.demo"],
        capture_output=True,
        text=True,
        timeout=120,
        env=rig_environment(cache_dir),
    )
    assert out.returncode == 0, out.stderr
    assert "| rig --port emu:// spin -10 │" in out.stdout
    shown = [
        out.stdout.index(mark)
        for mark in ("predicted: 2nd bounce", "spin-up", "READY after", "OPEN THE VALVE NOW", "shot #1")
    ]
    assert shown == sorted(shown), "in the order it happened (stderr merged in order)"


def test_emu_through_the_bootloader_behaves_like_a_board_on_usb(rig, cache_dir):
    """Opening the port resets the Uno into optiboot, which holds it ~1.4 s (less once the
    host's first requests arrive): rig waits that out, and the reset cause is hidden."""
    url = "emu://?bootloader=1"
    result = rig("--json", "--port", url, "spin", "8", "--until-ready")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["ready"] is True and all(abs(hz - 8) < 0.16 for hz in doc["measured_hz"])
    status = rig("--port", url, "status")
    assert status.exit_code == 0 and "last reset: unknown (the bootloader hides it)" in status.stdout


def test_emu_without_encoders_is_an_open_loop_rig_out_of_the_box(rig, cache_dir):
    url = "emu://?encoders=0"
    spun = rig("--port", url, "spin", "5", "--until-ready", "--json")
    assert spun.exit_code == 0, spun.output  # not STALL faults from a config that wants encoders
    doc = json.loads(spun.stdout)
    assert set(doc) == READY_KEYS and doc["ready"] is True
    assert doc["open_loop"] is True and doc["verified"] is False, "feed-forward estimates, not measurements"
    assert [p.name for p in (cache_dir / "spinrig").iterdir()] == ["emu-eeprom-ppr0.bin"]
    result = rig("--port", url, "spin", "5", "--until-ready")
    assert result.exit_code == 0, result.output
    ready = next(line for line in result.stdout.splitlines() if line.startswith("READY after"))
    assert "open loop: speeds are feed-forward estimates, READY unverified" in ready
    assert "predicted at the estimated +5.000 Hz" in result.stdout and "at the measured" not in result.stdout
    status = rig("--port", url, "status")
    assert "state    IDLE (OPEN_LOOP)" in status.stdout
    assert "speeds   feed-forward estimates, unverified (no encoders: open loop)" in status.stdout
    assert json.loads(rig("--json", "--port", url, "status").stdout)["open_loop"] is True
    watched = rig("--port", url, "monitor", "--duration", "0.5")
    assert watched.exit_code == 0 and "open loop: estimated speeds" in watched.stdout
    watched = rig("--json", "--port", url, "monitor", "--duration", "0.5")
    events = [json.loads(line) for line in watched.stdout.splitlines()]
    assert {e["open_loop"] for e in events if e["event"] == "TEL"} == {True}
    # the default emu:// is still the rig with encoders: it has its own EEPROM
    default = json.loads(rig("--json", "--port", "emu://", "status").stdout)
    assert default["open_loop"] is False and "ENCODERS" in default["flags"]
    assert sorted(p.name for p in (cache_dir / "spinrig").iterdir()) == ["emu-eeprom-ppr0.bin", "emu-eeprom.bin"]


def test_emu_never_reconfigures_an_existing_eeprom(rig, cache_dir):
    # the user's own config in the no-encoders rig's file: left blank by the factory, kp saved
    assert rig("--port", "emu://?encoders=0&factory=0", "config", "set", "kp", "95", "--save").exit_code == 0
    listed = json.loads(rig("--json", "--port", "emu://?encoders=0", "config", "list").stdout)
    values = {row["name"]: row["value"] for row in listed}
    assert values["kp"] == 95 and values["enc_ppr"] == 20, "an existing EEPROM is the user's: not configured again"


def test_rig_emulator_runs_in_the_foreground_until_ctrl_c(rig, tmp_path):
    proc = spawn_rig(tmp_path, "--json", "emulator", "--eeprom", "none")
    try:
        pty_path = json.loads(proc.stdout.readline())["pty"]
        status = rig("--json", "--port", pty_path, "status")
        assert status.exit_code == 0 and json.loads(status.stdout)["state"] == "IDLE"
        assert json.loads(status.stdout)["hello"]["config_status"] == "OK", "a new EEPROM is factory-configured"
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0
    assert rig("--port", pty_path, "status").exit_code == errors.UNREACHABLE, "the emulator is gone"


def test_rig_emulator_takes_fault_injections_typed_on_its_stdin(rig, tmp_path):
    proc = subprocess.Popen(
        rig_command("--json", "emulator", "--eeprom", "none"),
        env=rig_environment(tmp_path),
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        pty_path = json.loads(proc.stdout.readline())["pty"]
        proc.stdin.write("inject stall a\nnonsense\n")
        proc.stdin.flush()
        assert json.loads(proc.stdout.readline()) == {"ok": True, "cmd": "inject", "what": "stall", "motors": "a"}
        spun = rig("--port", pty_path, "spin", "8", "--until-ready", "--timeout", "5")
        assert spun.exit_code == errors.DEVICE_FAULT, spun.output
        assert "fault latched" in spun.stderr
        proc.stdin.write("clear all\nquit\n")
        proc.stdin.flush()
        out, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert json.loads(out.splitlines()[0])["what"] == "all"
    assert "emulator: nonsense: unknown command" in err


def test_console_fires_a_fitted_valve_for_its_pulse_length(rig, emulated_rig, tmp_path):
    emu = emulated_rig()
    assert rig("--port", emu.port, "config", "set", "valve_pin", "8").exit_code == 0
    session = PtyRig("--port", emu.port, "spin", "12", env=rig_environment(tmp_path))
    try:
        session.expect("[q]uit")
        session.type("f")
        session.expect("press y to fire")
        session.type("y")
        session.expect("shot #1")
        session.type("q")
        assert session.wait() == 0
    finally:
        session.close()
    shot = next(line for line in session.screen.splitlines() if line.startswith("shot #1"))
    assert "valve 150 ms" in shot and "OPEN THE VALVE" not in session.screen
    valve = emu.status()["gpio"]["8"]
    assert valve["pulses"] == 1 and valve["last_high_s"] == pytest.approx(0.150, abs=0.002)


def test_console_keys_from_a_pipe_and_json_shot_record(cache_dir):
    out = subprocess.run(
        rig_command("--json", "--port", "emu://", "spin", "8"),
        input="f\ny\n\nq\n",
        capture_output=True,
        text=True,
        timeout=60,
        env=rig_environment(cache_dir),
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["ready"] is True and [shot["shot"] for shot in doc["shots"]] == [1]
    shot = doc["shots"][0]
    assert shot["valve_ms"] == 0 and shot["opened_at"] >= shot["fired_at"]
    assert all(abs(hz - 8) <= 0.16 for hz in shot["measured_hz"])
    assert "OPEN THE VALVE NOW" in out.stderr, "the operator's prompts stay on stderr with --json"


def test_rig_reset_while_holding_speed_exits_4(emulated_rig, tmp_path):
    emu = emulated_rig()
    proc = held_spin(emu, tmp_path, 10)
    try:
        emu.reset()  # the Uno resets (brown-out, watchdog, DTR)
        out, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == errors.UNREACHABLE
    assert "the rig reset while spinning" in err.strip().splitlines()[-1]


def test_not_ready_in_time_exits_3_with_ready_false(rig, cache_dir):
    result = rig("--port", "emu://", "spin", "10", "--until-ready", "--timeout", "0.5", "--json")
    assert result.exit_code == errors.NOT_READY
    doc = json.loads(result.stdout)
    assert set(doc) == READY_KEYS and doc["ready"] is False and doc["time_to_ready_s"] is None
    assert doc["predicted_distance_m"] == pytest.approx(sim.predict(10.0).distance_m, abs=1e-3)
    line = result.stderr.strip()
    assert "\n" not in line and "not READY within 0.5 s" in line and "--timeout" in line
