"""Helpers shared by the `rig` CLI tests."""

import sys
from pathlib import Path

from serial.tools.list_ports_common import ListPortInfo

# The pretend rig is the device-client tests' scripted device: one of it, imported by path.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "client"))
from client_support import ScriptedDevice  # noqa: E402,F401  (re-exported for the host tests)

TEL_PERIOD_S = 0.1  # the firmware's default telemetry rate: `rig` waits for a first frame


def scripted_rig(handlers=None, **options):
    """A ScriptedDevice that behaves like an idle rig on the line: it sends TEL as the firmware does."""
    return ScriptedDevice(handlers, tel_period_s=TEL_PERIOD_S, **options)


def usb_port(device, vid=None, pid=None, description="n/a", serial_number=None):
    """A list_ports entry as pyserial reports it for a USB serial adapter."""
    info = ListPortInfo(device, skip_link_detection=True)
    info.vid, info.pid = vid, pid
    info.description = description
    info.serial_number = serial_number
    info.hwid = f"USB VID:PID={vid:04X}:{pid:04X}" if vid is not None else "n/a"
    return info


ANSI = __import__("re").compile(r"\x1b\[[0-9;?]*[A-Za-z]")


def rig_environment(cache_dir):
    """The environment of a `rig` child process: no RIG_* from outside, emu:// EEPROM in cache_dir,
    the port holders' lock files in a runtime dir of its own."""
    import os

    env = {k: v for k, v in os.environ.items() if not k.startswith("RIG_")}
    env["XDG_CACHE_HOME"] = str(cache_dir)
    env["XDG_RUNTIME_DIR"] = str(Path(cache_dir) / "runtime")
    return env


def rig_command(*args):
    import sys

    return [sys.executable, "-m", "spinrig.host.cli", *[str(a) for a in args]]


class PtyRig:
    """`rig ARGS` running on a pseudo-terminal, typed at like a person would (stdlib pty only)."""

    def __init__(self, *args, env):
        import os
        import pty

        self.pid, self.fd = pty.fork()
        if self.pid == 0:  # the child: become `rig`
            command = rig_command(*args)
            os.execve(command[0], command, env)
        self.raw = b""
        self.exit_code = None

    @property
    def screen(self):
        """Everything shown so far, without terminal escapes, carriage returns as line breaks."""
        return ANSI.sub("", self.raw.decode("utf-8", "replace")).replace("\r\n", "\n").replace("\r", "\n")

    def _pump(self, seconds):
        import os
        import select

        ready, _, _ = select.select([self.fd], [], [], seconds)
        if ready:
            try:
                chunk = os.read(self.fd, 4096)
            except OSError:  # the child closed the terminal
                chunk = b""
            self.raw += chunk
            return bool(chunk)
        return True

    def expect(self, text, timeout=30.0):
        """Wait until `text` is on the screen; AssertionError with the screen if it never comes."""
        import time

        deadline = time.monotonic() + timeout
        while text not in self.screen:
            if time.monotonic() > deadline or not self._pump(0.1):
                raise AssertionError(f"{text!r} never appeared; screen:\n{self.screen}")
        return self.screen

    def type(self, keys):
        import os

        os.write(self.fd, keys.encode())

    def wait(self, timeout=30.0):
        import os
        import time

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self._pump(0.05)
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self._read_rest()
                self.exit_code = os.waitstatus_to_exitcode(status)
                return self.exit_code
        self.kill()
        raise AssertionError(f"rig did not exit; screen:\n{self.screen}")

    def _read_rest(self):
        import os
        import select

        while select.select([self.fd], [], [], 0.05)[0]:
            try:
                chunk = os.read(self.fd, 4096)
            except OSError:
                return
            if not chunk:
                return
            self.raw += chunk

    def kill(self):
        import os
        import signal

        try:
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass

    def close(self):
        import os

        if self.exit_code is None:
            self.kill()
        try:
            os.close(self.fd)
        except OSError:
            pass


def motor_duties(emu):
    motors = emu.status()["motors"]
    return motors["a"]["duty"], motors["b"]["duty"]


def spawn_rig(tmp_path, *args):
    """`rig ARGS` as a child process with pipes (no terminal), as a script would run it."""
    import subprocess

    return subprocess.Popen(
        rig_command(*args),
        env=rig_environment(tmp_path),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def held_spin(emu, tmp_path, hz):
    """`rig --json spin HZ --until-ready --hold 60` on `emu`, returned once it reported READY."""
    import json

    proc = spawn_rig(tmp_path, "--json", "--port", emu.port, "spin", hz, "--until-ready", "--hold", "60")
    assert json.loads(proc.stdout.readline())["ready"] is True
    return proc
