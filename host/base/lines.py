"""Input from a file descriptor (stdin, a pipe, a terminal) without blocking past a timeout.

One buffer serves every reader of the descriptor: whole lines for piped input (a script of
answers or emulator commands), single characters for a terminal in cbreak mode. Bytes read
past what a caller took stay here for the next call, so no reader loses another's input.
"""

import os
import select

END = object()  # returned once the input has ended and nothing is left
CHUNK = 4096


class InputReader:
    """Lines or characters from `fd`; select() waits for input, os.read() takes what is there."""

    def __init__(self, fd):
        self.fd = fd
        self._pending = b""
        self.ended = False

    def _fill(self, timeout):
        """Read what arrives within `timeout` s (None: wait); False if nothing came in time."""
        ready, _, _ = select.select([self.fd], [], [], timeout)
        if not ready:
            return False
        chunk = os.read(self.fd, CHUNK)
        if not chunk:
            self.ended = True
        self._pending += chunk
        return True

    def read_line(self, timeout=None):
        """The next line (decoded, without its newline), END once the input ended, None after `timeout` s.

        A last line without a newline counts when the input ends, unless it is blank.
        """
        while b"\n" not in self._pending:
            if self.ended:
                line, self._pending = self._pending, b""
                return line.decode("utf-8", "replace") if line.strip() else END
            if not self._fill(timeout):
                return None
        line, self._pending = self._pending.split(b"\n", 1)
        return line.decode("utf-8", "replace")

    def read_char(self, timeout=None):
        """The next character (one byte, latin-1), END once the input ended, None after `timeout` s."""
        while not self._pending:
            if self.ended:
                return END
            if not self._fill(timeout):
                return None
        byte, self._pending = self._pending[:1], self._pending[1:]
        return byte.decode("latin-1")

    def discard(self):
        """Forget what was read but not yet taken."""
        self._pending = b""
