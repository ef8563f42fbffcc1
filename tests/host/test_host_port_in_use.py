"""A port another process holds: named with the holder's pid on Linux (flock) and on Windows
(access denied, the pid from the holder file), and the E-stop byte still goes out past a lock
whose holder does not answer."""

import errno
import json
import os
import select
import tty

import pytest
import serial

import spinrig.host.cli.exitcodes as errors
from spinrig import protocol as P
from spinrig.host.device.holder import holder_file

# pyserial's serialwin32 on a COM port another process has open: WinError 5 wrapped, no errno
WINDOWS_IN_USE = "could not open port 'COM3': PermissionError(13, 'Access is denied.', None, 5)"


@pytest.fixture(autouse=True)
def own_runtime_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path / "runtime"))


def write_holder_file(device, pid, port=9):
    """The lock file a `rig` holding `device` leaves (here: one that listens nowhere)."""
    path = holder_file(device)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"pid": pid, "port": port, "token": "0" * 32, "device": device}))


def one_line(text):
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    return lines[0]


def test_a_com_port_open_elsewhere_on_windows_names_the_rig_holding_it(rig, mocker):
    write_holder_file("COM3", 4242)
    mocker.patch("serial.serial_for_url", side_effect=serial.SerialException(WINDOWS_IN_USE))
    result = rig("--port", "COM3", "status")
    assert result.exit_code == errors.UNREACHABLE
    assert one_line(result.stderr) == (
        "rig: COM3 is in use (by pid 4242): another program holds the rig; end it, or use another port"
    )


def test_a_com_port_open_in_another_program_on_windows_is_in_use_without_a_pid(rig, mocker):
    mocker.patch("serial.serial_for_url", side_effect=serial.SerialException(WINDOWS_IN_USE))
    result = rig("--port", "COM3", "status")
    assert result.exit_code == errors.UNREACHABLE
    assert one_line(result.stderr).startswith("rig: COM3 is in use: another program holds the rig")


def test_a_posix_permission_problem_is_not_taken_for_a_port_in_use(rig, mocker):
    denied = serial.SerialException(errno.EACCES, "could not open port /dev/ttyACM0: [Errno 13] Permission denied")
    mocker.patch("serial.serial_for_url", side_effect=denied)
    result = rig("--port", "/dev/ttyACM0", "status")
    assert result.exit_code == errors.UNREACHABLE
    assert "cannot open /dev/ttyACM0: Permission denied" in one_line(result.stderr)


@pytest.fixture
def held_pty():
    """A pty whose device end another program holds with an exclusive lock; yields (path, master)."""
    master, slave = os.openpty()
    tty.setraw(master)
    path = os.ttyname(slave)
    holder = serial.Serial(path, baudrate=P.BAUD, exclusive=True)
    yield path, master
    holder.close()
    os.close(slave)
    os.close(master)


def read_master(master, timeout=2.0):
    data = b""
    while select.select([master], [], [], timeout)[0]:
        data += os.read(master, 4096)
        timeout = 0.1
    return data


def test_the_emergency_stop_goes_past_the_lock_of_a_holder_that_does_not_answer(rig, held_pty):
    path, master = held_pty
    write_holder_file(path, 4242)  # a `rig` killed -9 left its file: nobody listens there
    result = rig("--port", path, "stop", "--emergency")
    assert read_master(master) == P.ESTOP
    assert result.exit_code == errors.UNREACHABLE
    line = one_line(result.stderr)
    assert f"sent the emergency stop byte on {path} past the lock of pid {os.getpid()}" in line
    assert "cannot be confirmed" in line


def test_other_commands_still_refuse_a_held_port(rig, held_pty):
    path, master = held_pty
    result = rig("--port", path, "stop")
    assert result.exit_code == errors.UNREACHABLE
    assert one_line(result.stderr).startswith(f"rig: {path} is in use (by pid {os.getpid()})")
    assert read_master(master, timeout=0.3) == b"", "nothing was written to a port another program holds"
