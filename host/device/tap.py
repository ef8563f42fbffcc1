"""A serial-port wrapper that reports every complete line read or written (for -v and `monitor --raw`)."""

import sys
import threading
import time


class PortTap:
    """Behaves like the wrapped pyserial port; calls `listener(direction, line)` per frame line.

    direction is "<" for bytes from the device and ">" for bytes to it; line is the decoded
    text without its line end. Non-printable bytes (e.g. the E-stop byte) are shown escaped.
    """

    _own = ("_port", "_listeners", "_partial", "_lock")

    def __init__(self, port):
        object.__setattr__(self, "_port", port)
        object.__setattr__(self, "_listeners", [])
        object.__setattr__(self, "_partial", {"<": b"", ">": b""})
        object.__setattr__(self, "_lock", threading.Lock())

    def add_listener(self, listener):
        self._listeners.append(listener)

    def remove_listener(self, listener):
        if listener in self._listeners:
            self._listeners.remove(listener)

    def read(self, size=1):
        data = self._port.read(size)
        self._feed("<", data)
        return data

    def readline(self, *args, **kwargs):
        data = self._port.readline(*args, **kwargs)
        self._feed("<", data)
        return data

    def write(self, data):
        self._feed(">", bytes(data))
        return self._port.write(data)

    def _feed(self, direction, data):
        if not data or not self._listeners:
            return
        with self._lock:
            buffered = self._partial[direction] + data
            *lines, self._partial[direction] = buffered.split(b"\n")
        for raw in lines:
            text = raw.rstrip(b"\r").decode("ascii", "backslashreplace")
            text = "".join(ch if ch.isprintable() else f"\\x{ord(ch):02x}" for ch in text)
            for listener in list(self._listeners):
                try:
                    listener(direction, text)
                except Exception:  # a listener's failure must never look like a dead port
                    pass

    def __getattr__(self, name):
        return getattr(self._port, name)

    def __setattr__(self, name, value):
        if name in self._own:
            object.__setattr__(self, name, value)
        else:
            setattr(self._port, name, value)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._port.close()
        return False


def stderr_frame_printer(stream=None):
    """A listener printing `12.345 > $3,PING*1A2B` lines on stderr, time since it was made."""
    start = time.monotonic()
    out = stream or sys.stderr

    def show(direction, line):
        print(f"{time.monotonic() - start:8.3f} {direction} {line}", file=out, flush=True)

    return show
