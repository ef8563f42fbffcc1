"""Helpers shared by the `rig` CLI tests."""
from serial.tools.list_ports_common import ListPortInfo


def usb_port(device, vid=None, pid=None, description="n/a", serial_number=None):
    """A list_ports entry as pyserial reports it for a USB serial adapter."""
    info = ListPortInfo(device, skip_link_detection=True)
    info.vid, info.pid = vid, pid
    info.description = description
    info.serial_number = serial_number
    info.hwid = f"USB VID:PID={vid:04X}:{pid:04X}" if vid is not None else "n/a"
    return info


class ScriptedRig:
    """A pretend rig on a real pty pair: answers requests from a script, speaks the real codec.

    `replies` maps a request name to a function(message) -> Message (ACK/NAK) or None (no
    answer). Unscripted requests are answered with a plausible idle rig's ACK. `port` is the
    path to open with pyserial, like a USB serial device.
    """

    def __init__(self, replies=None, *, proto_major=None, status=None):
        import os
        import threading
        from spinrig import protocol
        self.protocol = protocol
        self.replies = dict(replies or {})
        self.proto_major = protocol.PROTOCOL_VERSION[0] if proto_major is None else proto_major
        # the STATUS/TEL record it reports: an idle rig with encoders unless told otherwise
        self.status = {**dict(state=1, flags=4, faults=0, spin_mhz=0, meas_a_mhz=0, meas_b_mhz=0,
                              duty_a_pm=0, duty_b_pm=0), **(status or {})}
        self.master, self.slave = os.openpty()
        import tty
        tty.setraw(self.slave)
        self.port = os.ttyname(self.slave)
        self.received = []
        self._running = True
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def hello(self, seq, kind="ack"):
        known = dict(proto_major=self.proto_major, proto_minor=0, schema_hash=self.protocol.SCHEMA_HASH,
                     fw_major=1, fw_minor=0, fw_patch=0, caps=1, motors=2, boot_count=7, reset_cause=2)
        # every field of the spec's hello record, so the peer follows the spec as it grows
        fields = {f.name: known.get(f.name, 0) for f in self.protocol.REQUESTS["HELLO"].reply}
        if kind == "event":
            return self.protocol.event("BOOT", seq, **fields)
        return self.protocol.ack("HELLO", seq, **fields)

    def idle_reply(self, message):
        p = self.protocol
        if message.name == "HELLO":
            return self.hello(message.seq)
        if message.name == "STATUS":
            return p.ack("STATUS", message.seq, **self.status)
        if message.name == "SPIN":
            return p.ack("SPIN", message.seq, spin_mhz=message["spin_mhz"], state=2)
        if message.name == "STOP":
            return p.ack("STOP", message.seq, state=1)
        if message.name == "COUNTERS":
            return p.ack("COUNTERS", message.seq, **{f.name: 0 for f in p.REQUESTS["COUNTERS"].reply})
        if message.name == "PING":
            return p.ack("PING", message.seq, uptime_ms=1000)
        if message.name == "CFG_GET":
            key = p.CONFIG_BY_ID[message["key"]]
            return p.ack("CFG_GET", message.seq, key=key.id, value=key.default)
        return p.nak(message.name, message.seq, "UNKNOWN_MESSAGE")

    def _serve(self):
        """Answer requests; send TEL every 0.1 s like the firmware (a host waits for a first frame)."""
        import os
        import select
        import time
        decoder = self.protocol.FrameDecoder()
        next_tel, event_seq = 0.0, 0
        while self._running:
            if time.monotonic() >= next_tel:
                next_tel = time.monotonic() + 0.1
                event_seq = (event_seq + 1) % (self.protocol.SEQ_MAX + 1)
                os.write(self.master, self.protocol.encode(self.protocol.event("TEL", event_seq, **self.status)))
            ready, _, _ = select.select([self.master], [], [], 0.02)
            if not ready:
                continue
            try:
                data = os.read(self.master, 1024)
            except OSError:
                return
            for message in decoder.feed(data):
                if message.kind != "request":
                    continue
                self.received.append(message.name)
                handler = self.replies.get(message.name, self.idle_reply)
                reply = handler(message)
                if reply is not None:
                    os.write(self.master, self.protocol.encode(reply))

    def close(self):
        import os
        self._running = False
        self._thread.join(timeout=1)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


ANSI = __import__("re").compile(r"\x1b\[[0-9;?]*[A-Za-z]")


def rig_environment(cache_dir):
    """The environment of a `rig` child process: no RIG_* from outside, emu:// EEPROM in cache_dir."""
    import os
    env = {k: v for k, v in os.environ.items() if not k.startswith("RIG_")}
    env["XDG_CACHE_HOME"] = str(cache_dir)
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
        if self.pid == 0:                                   # the child: become `rig`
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
            except OSError:             # the child closed the terminal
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
