"""How `rig` commands print: one JSON value with --json, aligned text otherwise, progress on stderr."""

import contextlib
import io
import json
import os
import shutil
import sys
import time
import weakref
from pathlib import Path

import click

from spinrig.host.base.text import plural, table, wrap  # noqa: F401  (re-exported for the commands)


def emit_json(value):
    """The command's single machine-readable result on stdout."""
    click.echo(json.dumps(value, separators=(", ", ": "), default=_plain))


def write_output(path, data):
    """Write a command's file (bytes or text); a refused write (full disk, a device) is one line, exit 2."""
    from spinrig.host.base.errors import BadInput

    data = data.encode("utf-8") if isinstance(data, str) else data
    existed = Path(path).exists()
    try:
        with open(path, "wb") as handle:
            handle.write(data)
    except OSError as exc:
        if not existed:
            with contextlib.suppress(OSError):
                Path(path).unlink()
        raise BadInput(f"cannot write {path}: {exc.strerror or exc}") from None


def write_plot(path, draw):
    """`draw(file)` renders a matplotlib figure into memory, then it is written like any output:
    matplotlib writing the file itself would let a full disk pass unnoticed."""
    buffer = io.BytesIO()
    fmt = Path(path).suffix.lstrip(".").lower()
    try:
        import matplotlib
    except ImportError:
        draw(buffer)  # says how to install the plot extra
        return
    with matplotlib.rc_context({"savefig.format": fmt if fmt in ("png", "svg", "pdf") else "png"}):
        draw(buffer)
    write_output(path, buffer.getvalue())


def _plain(value):
    if hasattr(value, "_asdict"):
        return value._asdict()
    if hasattr(value, "__dataclass_fields__"):
        return {name: getattr(value, name) for name in value.__dataclass_fields__}
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


_LIVE = weakref.WeakSet()  # the Progress lines now drawn on a terminal


def end_live_lines():
    """End every live status line, so that what is printed next (an error) starts on a line of its own."""
    for progress in list(_LIVE):
        progress.done()


class Progress:
    """One self-updating status line on a terminal's stderr; plain lines, less often, elsewhere.

    Quiet when `enabled` is false (--json), so scripts see only their JSON on stdout. On a
    terminal the live line is cut to the terminal's width: a line that wrapped could no longer
    be redrawn in place by a carriage return, and every update would scroll the screen.
    """

    def __init__(self, enabled=True, stream=None, interval_s=0.5):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.is_tty = enabled and self.stream.isatty()
        self.interval_s = 0.0 if self.is_tty else interval_s
        self._last = 0.0
        self._width = 0

    def update(self, text, force=False):
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self._last < self.interval_s:
            return
        self._last = now
        if self.is_tty:
            columns = self._columns()
            if columns:
                text = text[: columns - 1]
            pad = max(0, self._width - len(text))
            self.stream.write("\r" + text + " " * pad)
            self._width = len(text)
            _LIVE.add(self)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def _columns(self):
        """The terminal's width, or None when it does not say (a pty nobody sized reports 0)."""
        try:
            columns = os.get_terminal_size(self.stream.fileno()).columns
        except (AttributeError, OSError, ValueError):
            columns = shutil.get_terminal_size((0, 0)).columns
        return columns if columns > 1 else None

    def done(self, text=None):
        """End the live line (optionally replacing it with `text`)."""
        if not self.enabled:
            return
        if self.is_tty and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self._width = 0
        _LIVE.discard(self)
        if text:
            self.stream.write(text + "\n")
        self.stream.flush()

    def note(self, text):
        """A line that stays, printed above the live line."""
        if not self.enabled:
            return
        self.done()
        self.stream.write(text + "\n")
        self.stream.flush()


class Screen:
    """The operator console's output: a live status line on stderr, lasting lines above it."""

    def __init__(self, progress, results_to_stdout=True):
        self.progress = progress
        self.results_to_stdout = results_to_stdout

    def live(self, text):
        self.progress.update(text)

    def say(self, text):
        """A line that stays: on stdout (the session's record) unless stdout carries JSON."""
        self.progress.done()
        click.echo(_fitted(text), err=not self.results_to_stdout)

    def ask(self, text):
        self.progress.done()
        click.echo(_fitted(text), err=True)


def _fitted(text):
    """A line of prose broken between words at the terminal's width; a picture (several lines) as drawn."""
    return text if "\n" in text else wrap(text)
