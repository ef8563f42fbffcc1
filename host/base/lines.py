"""Input from a file descriptor (stdin, a pipe, a terminal) without blocking past a timeout.

One buffer serves every reader of the descriptor: whole lines for piped input (a script of
answers or emulator commands), single characters for a terminal in cbreak mode. Bytes read
past what a caller took stay here for the next call, so no reader loses another's input.

select() waits for input on POSIX. On Windows, where select() takes only sockets, a console is
polled with msvcrt (which hands Ctrl-C over as a character: raised as KeyboardInterrupt, as a
POSIX terminal's SIGINT is) and a pipe is read by a thread of its own.
"""

import os
import sys
import time

END = object()  # returned once the input has ended and nothing is left
CHUNK = 4096
CONSOLE_POLL_S = 0.02  # how often a Windows console is asked for a key


class InputReader:
    """Lines or characters from `fd`; select() waits for input, os.read() takes what is there."""

    def __init__(self, fd):
        self.fd = fd
        self._pending = b""
        self.ended = False
        self._pipe = None  # Windows: the queue a reader thread fills from a pipe

    def _fill(self, timeout):
        """Read what arrives within `timeout` s (None: wait); False if nothing came in time."""
        chunk = self._next_chunk(timeout)
        if chunk is None:
            return False
        if not chunk:
            self.ended = True
        self._pending += chunk
        return True

    def _next_chunk(self, timeout):
        """The bytes that arrive within `timeout` s, b"" at the end of input, None if nothing came."""
        if sys.platform == "win32":
            return self._console_chunk(timeout) if os.isatty(self.fd) else self._pipe_chunk(timeout)
        import select

        ready, _, _ = select.select([self.fd], [], [], timeout)
        return os.read(self.fd, CHUNK) if ready else None

    def _console_chunk(self, timeout):
        import msvcrt

        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            while not msvcrt.kbhit():
                if deadline is not None and time.monotonic() >= deadline:
                    return None
                time.sleep(CONSOLE_POLL_S)
            char = msvcrt.getwch()
            if char == "\x03":
                raise KeyboardInterrupt
            if char in ("\x00", "\xe0"):  # a function or arrow key: its second half names it, not a key of ours
                msvcrt.getwch()
                continue
            return char.encode("utf-8")

    def _pipe_chunk(self, timeout):
        import queue
        import threading

        if self._pipe is None:
            self._pipe = queue.Queue()

            def pump():
                while chunk := os.read(self.fd, CHUNK):
                    self._pipe.put(chunk)
                self._pipe.put(b"")

            threading.Thread(target=pump, daemon=True, name="input-pipe").start()
        try:
            return self._pipe.get(timeout=timeout)
        except queue.Empty:
            return None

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
