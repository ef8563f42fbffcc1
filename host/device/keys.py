"""Operator key input: single key presses on a terminal (cbreak, always restored), lines from a pipe.

A POSIX terminal is put in cbreak mode with termios/tty; a Windows console gives single keys as
it is (msvcrt, in host/base/lines.py). Each OS's module is imported only there.
"""

import os
import sys

from spinrig.host.base.lines import END, InputReader

ENTER = "enter"
EOF = "eof"


class KeyReader:
    """Reads one operator key at a time from `stream`.

    On a terminal the line discipline is switched to cbreak (no echo, no line buffering, but
    Ctrl-C still raises KeyboardInterrupt) and restored on every way out of the `with` block.
    From a pipe or file each line is one key: its first character, or ENTER for an empty line;
    read_line() gives a whole line (a typed answer) from the same input.
    """

    def __init__(self, stream=None):
        self.stream = stream or sys.stdin
        self.fd = self.stream.fileno()
        self.is_tty = os.isatty(self.fd)
        self.input = InputReader(self.fd)
        self._saved_mode = None

    def __enter__(self):
        if self.is_tty and sys.platform != "win32":
            import termios  # POSIX only: a terminal's line discipline
            import tty

            self._saved_mode = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd, termios.TCSANOW)
        return self

    def __exit__(self, *exc):
        self.restore()
        return False

    def restore(self):
        if self._saved_mode is not None:
            import termios

            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved_mode)
            self._saved_mode = None

    def read_key(self, timeout=None):
        """The next key ("f", "s", ENTER, ...), EOF when input ended, or None after `timeout` s."""
        if self.is_tty:
            got = self.input.read_char(timeout)
        else:
            got = self.input.read_line(timeout)
            if isinstance(got, str):
                got = got.strip()[:1]
        if got is None:
            return None
        return EOF if got is END else _key_name(got)

    def read_line(self, timeout=None):
        """The next line from a pipe, stripped; END when input ended, or None after `timeout` s."""
        got = self.input.read_line(timeout)
        return got if got is None or got is END else got.strip()

    def flush(self):
        """On a terminal, forget keys typed ahead (so an old Enter cannot confirm a new question).

        Lines from a pipe are a script written in advance: they are kept.
        """
        if not self.is_tty:
            return
        self.input.discard()
        if sys.platform == "win32":
            import msvcrt

            while msvcrt.kbhit():
                msvcrt.getwch()
        else:
            import termios

            termios.tcflush(self.fd, termios.TCIFLUSH)


def _key_name(char):
    if char in ("", "\r", "\n"):
        return ENTER
    if char == "\x04":
        return EOF
    return char.lower()
