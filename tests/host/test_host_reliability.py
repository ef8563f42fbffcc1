"""The rig against a faulty environment: files emu:// must not overwrite, a second host's E-stop,
tune's edges, states said as they are (the real firmware in the emulated rig where a device is)."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from host_support import held_spin, motor_duties, rig_command, rig_environment, spawn_rig

from spinrig.host.emulator.harness import EEPROM_MAGIC
from spinrig.protocol import ESTOP_BYTE

pytestmark = pytest.mark.emulator


def one_line(result, code):
    assert result.exit_code == code, (result.exit_code, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


# ---------------------------------------------------------------- emu://?eeprom=FILE


def test_emu_refuses_a_file_that_is_not_an_eeprom_image_and_leaves_it_untouched(rig, cache_dir, tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("x" * 420)
    line = one_line(rig("--port", f"emu://?eeprom={notes}", "status"), 2)
    assert "not an emulated EEPROM image" in line and str(notes) in line
    assert notes.read_text() == "x" * 420


def test_emu_never_replaces_a_symlink(rig, cache_dir, tmp_path):
    target = tmp_path / "real.bin"
    link = tmp_path / "link.bin"
    link.symlink_to(target)
    assert "symbolic link" in one_line(rig("--port", f"emu://?eeprom={link}", "status"), 2)
    assert link.is_symlink() and not target.exists()


def test_emu_creates_no_folders_and_refuses_a_folder(rig, cache_dir, tmp_path):
    missing = tmp_path / "no" / "such" / "ee.bin"
    assert "does not exist" in one_line(rig("--port", f"emu://?eeprom={missing}", "status"), 2)
    assert not (tmp_path / "no").exists()
    assert "is a folder" in one_line(rig("--port", f"emu://?eeprom={tmp_path}", "status"), 2)


def test_emu_writes_a_recognisable_image_and_reads_it_back(rig, cache_dir, tmp_path):
    image = tmp_path / "ee.bin"
    assert rig("--port", f"emu://?eeprom={image}", "config", "set", "valve_ms", 77, "--save").exit_code == 0
    data = image.read_bytes()
    assert data.startswith(EEPROM_MAGIC) and len(data) == len(EEPROM_MAGIC) + 1024
    shown = rig("--json", "--port", f"emu://?eeprom={image}", "config", "get", "valve_ms")
    assert shown.exit_code == 0 and "77" in shown.stdout


def test_the_harness_itself_refuses_a_foreign_file_and_a_symlink(firmware_elf, tmp_path):
    from spinrig.host.emulator.harness import default_binary

    foreign = tmp_path / "foreign.bin"
    foreign.write_bytes(b"\0" * 1024)
    link = tmp_path / "link.bin"
    link.symlink_to(tmp_path / "elsewhere.bin")
    for path, reason in ((foreign, "not an emulated EEPROM image"), (link, "a symbolic link")):
        done = subprocess.run(
            [default_binary(), "--elf", firmware_elf, "--eeprom", path], capture_output=True, text=True, timeout=20
        )
        assert done.returncode == 2 and reason in done.stderr, done.stderr
    assert foreign.read_bytes() == b"\0" * 1024 and link.is_symlink()


def test_rig_emulator_refuses_an_image_that_is_not_avr_firmware(rig, tmp_path):
    line = one_line(rig("emulator", "--elf", "/etc/passwd", "--eeprom", tmp_path / "ee.bin"), 2)
    assert "/etc/passwd is not an ELF file" in line
    assert not (tmp_path / "ee.bin").exists()
    line = one_line(rig("emulator", "--elf", sys.executable, "--eeprom", tmp_path / "ee.bin"), 2)
    assert "ELF file for another processor" in line


# ---------------------------------------------------------------- the E-stop from anywhere


def first_zero_duty(events, after):
    """The emulator time by which both motors' duties were 0 (trace `duty` events after `after`)."""
    zero = {}
    for event in sorted((e for e in events if e.get("ev") == "duty" and e["t"] >= after), key=lambda e: e["t"]):
        if event["duty"] == 0:
            zero.setdefault(event["motor"], event["t"])
    assert set(zero) == {"a", "b"}, events[-5:]
    return max(zero.values())


def estop_byte_arrival(events):
    for event in sorted((e for e in events if e.get("ev") == "rx"), key=lambda e: e["t"]):
        if ESTOP_BYTE in bytes.fromhex(event["hex"]):
            return event["t"]
    raise AssertionError("the E-stop byte never reached the AVR")


def emergency_stop_from_elsewhere(emu, tmp_path):
    """`rig --json stop --emergency` as another process (another terminal) runs it."""
    return subprocess.run(
        rig_command("--json", "--port", emu.port, "stop", "--emergency"),
        env=rig_environment(tmp_path),
        capture_output=True,
        text=True,
        timeout=30,
    )


def test_emergency_stop_from_another_process_reaches_the_rig_that_holds_the_port(emulated_rig, tmp_path):
    """Latency = the relay (from `rig stop --emergency` asking until the holder said it wrote the
    byte, on the asking process's clock) + the rig's part (the byte's arrival at the AVR until both
    duties are 0, on the emulator's clock)."""
    emu = emulated_rig(trace=True)
    holder = held_spin(emu, tmp_path, 10)
    try:
        emu.drain_events()
        asked_after = emu.ping()
        stop = emergency_stop_from_elsewhere(emu, tmp_path)
        events = emu.drain_events()
        _, err = holder.communicate(timeout=20)
    finally:
        holder.kill()
    assert stop.returncode == 0, stop.stderr
    reply = json.loads(stop.stdout)
    assert reply["state"] == "ESTOP" and reply["sent_by_pid"] == holder.pid
    arrived = estop_byte_arrival(events)
    stopped = first_zero_duty(events, after=asked_after)
    latency_ms = reply["relay_ms"] + 1000 * (stopped - arrived)
    print(
        f"E-stop from another process: {latency_ms:.1f} ms to both duties 0 (relay to the holder "
        f"{reply['relay_ms']:.1f} ms, then {1000 * (stopped - arrived):.2f} ms emulator time from the byte)"
    )
    assert asked_after <= arrived <= stopped
    assert latency_ms < 50
    assert holder.returncode == 5 and "emergency stop latched" in err
    assert motor_duties(emu) == (0, 0)
    status = subprocess.run(
        rig_command("--json", "--port", emu.port, "status"), env=rig_environment(tmp_path), capture_output=True
    )
    assert status.returncode == 5 and json.loads(status.stdout)["state"] == "ESTOP"


def test_emergency_stop_on_a_free_port_sends_the_byte_before_any_handshake(rig, emulated_rig, tmp_path):
    emu = emulated_rig(trace=True)
    holder = held_spin(emu, tmp_path, 8)
    holder.kill()  # kill -9: its lock file names a process that no longer answers
    holder.wait()
    emu.drain_events()
    stop = emergency_stop_from_elsewhere(emu, tmp_path)
    assert stop.returncode == 0, stop.stderr
    assert json.loads(stop.stdout) == {**json.loads(stop.stdout), "state": "ESTOP", "sent_by_pid": None}
    first = min((e for e in emu.drain_events() if e.get("ev") == "rx"), key=lambda e: e["t"])
    assert bytes.fromhex(first["hex"])[0] == ESTOP_BYTE, "something went out before the E-stop byte"
    assert motor_duties(emu) == (0, 0)


# ---------------------------------------------------------------- device-side smalls


@pytest.mark.parametrize("levels", ["500,300", "100,100"])
def test_tune_refuses_bad_levels_before_driving_the_motors(rig, emulated_rig, levels):
    emu = emulated_rig()
    line = one_line(rig("--port", emu.port, "tune", "--levels", levels), 2)
    assert "--levels" in line and ("rising" in line or "twice" in line)
    motors = emu.status()["motors"]
    assert motors["a"]["pulses"] == motors["b"]["pulses"] == 0, "the motors were driven"


def test_tune_end_of_input_at_its_question_writes_nothing_and_is_no_interrupt(rig, emulated_rig):
    emu = emulated_rig()
    before = rig("--json", "--port", emu.port, "config", "get", "kp").stdout
    result = rig("--port", emu.port, "tune", "--levels", "250,450", "--settle", "0.6", input="")
    assert result.exit_code == 0, result.stderr
    assert "no answer (end of input): nothing written" in result.stderr and "interrupted" not in result.stderr
    assert rig("--json", "--port", emu.port, "config", "get", "kp").stdout == before


def wait_for_tune_motion(emu, timeout=30.0):
    deadline = time.monotonic() + timeout
    while abs(emu.status()["motors"]["a"]["duty"]) < 0.1:
        assert time.monotonic() < deadline, "tune never drove the motors"
        time.sleep(0.05)


def test_ctrl_c_in_tune_says_the_motors_were_stopped(emulated_rig, tmp_path):
    emu = emulated_rig()
    proc = spawn_rig(tmp_path, "--port", emu.port, "tune", "--levels", "250,450")
    try:
        wait_for_tune_motion(emu)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert err.strip().splitlines()[-1] == "rig: interrupted: motors stopped"
    emu.wait_sim(0.3)
    assert motor_duties(emu) == (0, 0)


def tel_ms_around_a_killed_tune(emu, port, tmp_path):
    """tel_ms (`rig --json config get`) before a `rig tune` on `port` killed -9 mid-run, and the
    next `rig config get tel_ms` run (its CompletedProcess) after it."""
    env = rig_environment(tmp_path)
    get = rig_command("--json", "--port", port, "config", "get", "tel_ms")
    before = json.loads(subprocess.run(get, env=env, capture_output=True, text=True, check=True).stdout)
    proc = spawn_rig(tmp_path, "--port", port, "tune", "--levels", "250,450")
    try:
        wait_for_tune_motion(emu)
        proc.kill()
        proc.wait()
    finally:
        proc.kill()
    return before, subprocess.run(get, env=env, capture_output=True, text=True)


def test_kill_9_during_tune_leaves_the_telemetry_rate_to_be_restored_by_the_next_rig(rig, emulated_rig, tmp_path):
    emu = emulated_rig()
    before, after = tel_ms_around_a_killed_tune(emu, emu.port, tmp_path)
    assert after.returncode == 0, after.stderr
    assert json.loads(after.stdout) == before, "tune's telemetry rate stayed in the running config"
    assert "restored tel_ms" in after.stderr


class NetworkSerialPort:
    """The emulated rig's pty served on a loopback TCP port, as ser2net serves a board: one
    connection at a time, the board not reset when a client connects (socket://127.0.0.1:PORT)."""

    def __init__(self, pty_path):
        import socket
        import threading

        self.pty_path = pty_path
        self.server = socket.create_server(("127.0.0.1", 0))
        self.url = f"socket://127.0.0.1:{self.server.getsockname()[1]}"
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        import select
        import tty

        while True:
            try:
                connection, _ = self.server.accept()
            except OSError:  # closed: the test is over
                return
            line = os.open(self.pty_path, os.O_RDWR | os.O_NOCTTY)
            tty.setraw(line)
            try:
                while True:
                    ready, _, _ = select.select([connection, line], [], [])
                    if connection in ready:
                        data = connection.recv(4096)
                        if not data:
                            break  # the client went (or was killed)
                        os.write(line, data)
                    if line in ready:
                        connection.sendall(os.read(line, 4096))
            except OSError:
                pass
            finally:
                connection.close()
                os.close(line)

    def close(self):
        self.server.close()


def test_kill_9_during_tune_on_a_network_port_leaves_the_telemetry_rate_to_be_restored(emulated_rig, tmp_path):
    emu = emulated_rig()
    network = NetworkSerialPort(emu.port)
    try:
        before, after = tel_ms_around_a_killed_tune(emu, network.url, tmp_path)
    finally:
        network.close()
    assert after.returncode == 0, after.stderr
    assert json.loads(after.stdout) == before, "tune's telemetry rate stayed in the running config"
    assert f"rig: restored tel_ms = {before['value']}" in after.stderr


def test_hold_notices_another_host_e_stopped_and_cleared_the_rig(emulated_rig, tmp_path):
    from spinrig.protocol import encode, request

    emu = emulated_rig()
    proc = held_spin(emu, tmp_path, 10)
    try:
        line = os.open(emu.port, os.O_WRONLY | os.O_NOCTTY)  # another host that only writes
        try:
            os.write(line, bytes([ESTOP_BYTE]))
            emu.wait_sim(0.02)
            os.write(line, encode(request("CLEAR", 200)))
        finally:
            os.close(line)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 5, err
    assert "stopped meanwhile" in err or "emergency stop latched" in err or "another host" in err


def test_clear_says_the_real_state_of_a_spinning_rig(rig, emulated_rig):
    import serial

    from spinrig.host.device.client import Client

    emu = emulated_rig()
    assert rig("--port", emu.port, "config", "set", "lease_ms", 10000).exit_code == 0
    with serial.Serial(emu.port, 115200, timeout=0.05) as port, Client(port) as client:
        client.connect()
        client.spin(8)
        deadline = time.monotonic() + 10
        while client.status().state != "READY":
            assert time.monotonic() < deadline
            time.sleep(0.05)
    result = rig("--port", emu.port, "clear")
    assert result.exit_code == 0, result.stderr
    assert result.stdout.startswith("nothing was latched: the rig is READY, motors at A +8.")


def test_emulator_speed_nan_is_bad_input(rig):
    assert "finite" in one_line(rig("emulator", "--speed", "nan"), 2)


def test_a_url_port_names_the_same_holder_file_from_any_folder(tmp_path, monkeypatch):
    from spinrig.host.device.holder import holder_file, keeps_running_config

    url = "socket://127.0.0.1:7000"
    here = holder_file(url)
    monkeypatch.chdir(tmp_path)
    assert holder_file(url) == here, "a URL is not a path relative to the current folder"
    assert keeps_running_config(url) and keeps_running_config("rfc2217://rig.lab:4000")
    assert not keeps_running_config("emu://?speed=1"), "each emu:// opening starts a new emulated rig"
    assert not keeps_running_config("loop://")


def test_kill_9_during_tune_on_emu_leaves_nothing_to_restore(tmp_path):
    env = rig_environment(tmp_path)
    get = rig_command("--json", "--port", "emu://", "config", "get", "tel_ms")
    before = json.loads(subprocess.run(get, env=env, capture_output=True, text=True, check=True).stdout)
    proc = spawn_rig(tmp_path, "--port", "emu://", "tune", "--levels", "250,450")
    try:
        seen = ""
        while "level 1/4" not in seen:  # tune's own telemetry rate is in force
            char = proc.stderr.read(1)
            assert char, f"tune ended before it drove the motors: {seen}"
            seen += char
        proc.kill()
        proc.wait()
    finally:
        proc.kill()
    after = subprocess.run(get, env=env, capture_output=True, text=True)
    assert after.returncode == 0, after.stderr
    assert json.loads(after.stdout) == before, "a new emulated rig starts from its EEPROM"
    assert "restored" not in after.stderr
