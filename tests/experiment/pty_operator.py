"""Drive a real `rig` process through a pseudo-terminal, as an operator at the keyboard would."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

RIG = Path(sys.executable).with_name("rig")
ANSI = re.compile(rb"\x1b\[[0-9;?]*[A-Za-z]")


class PtyOperator:
    """`rig ARGS` on a pty in its own session (process group); expect() output, send() keys."""

    def __init__(self, *args, env=None, cols=120, file_size_limit=None):
        """file_size_limit: RLIMIT_FSIZE of the process in bytes (a disk that is full for it)."""
        import fcntl
        import resource
        import struct
        import termios

        def in_child():
            fcntl.ioctl(0, termios.TIOCSCTTY, 0)
            if file_size_limit is not None:
                resource.setrlimit(resource.RLIMIT_FSIZE, (file_size_limit, file_size_limit))

        self.master, slave = os.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, cols, 0, 0))
        # A session of its own with the pty as its controlling terminal: Ctrl-C typed on it
        # reaches the process as SIGINT, as in a terminal window.
        self.proc = subprocess.Popen(
            [str(RIG), *map(str, args)],
            stdin=slave,
            stdout=slave,
            stderr=slave,
            env={**os.environ, **(env or {})},
            start_new_session=True,
            close_fds=True,
            preexec_fn=in_child,
        )
        os.close(slave)
        self.screen = b""  # everything the process printed so far
        self._seen = 0  # how far into `text` expect() has matched

    def _read(self, timeout):
        import select

        ready, _, _ = select.select([self.master], [], [], timeout)
        if not ready:
            return False
        try:
            chunk = os.read(self.master, 65536)
        except OSError:  # the process exited and closed the pty
            return None
        if not chunk:
            return None
        self.screen += chunk
        return True

    def expect(self, pattern, timeout=30.0):
        """Wait until `pattern` (regex) appears after the previous match; returns the match."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout
        while True:
            match = regex.search(self.text, self._seen)
            if match:
                self._seen = match.end()
                return match
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self._read(min(remaining, 0.2)) is None:
                raise AssertionError(f"{pattern!r} not seen within {timeout} s; screen tail:\n{self.text[-3000:]}")

    def send(self, keys):
        os.write(self.master, keys.encode())

    @property
    def text(self):
        return ANSI.sub(b"", self.screen).decode("utf-8", "replace")

    def wait(self, timeout=30.0):
        """The exit code, reading the rest of the output meanwhile."""
        deadline = time.monotonic() + timeout
        while self.proc.poll() is None and time.monotonic() < deadline:
            self._read(0.1)
        while self._read(0.05):
            pass
        return self.proc.wait(timeout=max(0.1, deadline - time.monotonic()))

    def kill9(self):
        """SIGKILL the rig process itself (not its group): nothing of it runs any more."""
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def close(self):
        """Reap everything still running in the process group (e.g. an orphaned emulator)."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(timeout=10)
        os.close(self.master)
