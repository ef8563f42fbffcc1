"""Operator key input: single key presses on a terminal (cbreak, always restored), lines from a pipe."""

import os
import select
import sys
import termios
import tty

ENTER = "enter"
EOF = "eof"


class KeyReader:
    """Reads one operator key at a time from `stream`.

    On a terminal the line discipline is switched to cbreak (no echo, no line buffering, but
    Ctrl-C still raises KeyboardInterrupt) and restored on every way out of the `with` block.
    From a pipe or file each line is one key: its first character, or ENTER for an empty line.
    """

    def __init__(self, stream=None):
        self.stream = stream or sys.stdin
        self.fd = self.stream.fileno()
        self.is_tty = os.isatty(self.fd)
        self._saved_mode = None
        self._pending = b""
        self._eof = False

    def __enter__(self):
        if self.is_tty:
            self._saved_mode = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd, termios.TCSANOW)
        return self

    def __exit__(self, *exc):
        self.restore()
        return False

    def restore(self):
        if self._saved_mode is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved_mode)
            self._saved_mode = None

    def read_key(self, timeout=None):
        """The next key ("f", "s", ENTER, ...), EOF when input ended, or None after `timeout` s."""
        while True:
            key = self._take_key()
            if key is not None:
                return key
            if self._eof:
                return EOF
            ready, _, _ = select.select([self.fd], [], [], timeout)
            if not ready:
                return None
            chunk = os.read(self.fd, 64)
            if not chunk:
                self._eof = True
            self._pending += chunk

    def flush(self):
        """On a terminal, forget keys typed ahead (so an old Enter cannot confirm a new question).

        Lines from a pipe are a script written in advance: they are kept.
        """
        if self.is_tty:
            self._pending = b""
            termios.tcflush(self.fd, termios.TCIFLUSH)

    def _take_key(self):
        if self.is_tty:
            if not self._pending:
                return None
            byte, self._pending = self._pending[:1], self._pending[1:]
            return _key_name(byte.decode("latin-1"))
        if b"\n" not in self._pending:
            if self._eof and self._pending.strip():
                line, self._pending = self._pending, b""
                return _key_name(line.decode("utf-8", "replace").strip()[:1])
            return None
        line, self._pending = self._pending.split(b"\n", 1)
        return _key_name(line.decode("utf-8", "replace").strip()[:1])


def _key_name(char):
    if char in ("", "\r", "\n"):
        return ENTER
    if char == "\x04":
        return EOF
    return char.lower()
