"""How `rig` prints: the live progress line on a real terminal of a given width."""

import fcntl
import os
import pty
import select
import struct
import termios

from spinrig.host.cli.output import Progress


def _terminal(columns):
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    return master, os.fdopen(slave, "w", encoding="utf-8")


def _shown(master):
    """Everything written so far: read until the terminal has been quiet for 0.2 s."""
    out = b""
    while select.select([master], [], [], 0.2)[0]:
        out += os.read(master, 65536)
    return out.decode("utf-8")


def test_the_live_line_is_cut_to_the_terminal_width_so_it_redraws_in_place():
    master, stream = _terminal(40)
    try:
        progress = Progress(stream=stream)
        assert progress.is_tty
        long_line = "spin-up  0.5 s  target -10.00 Hz  A  -9.77 Hz ████████████  B  -9.80 Hz ████████████"
        progress.update(long_line, force=True)
        progress.update(long_line.replace("0.5 s", "0.6 s"), force=True)
        shown = _shown(master)
        redraws = [part for part in shown.split("\r") if part]
        assert len(redraws) == 2, shown
        # a line as wide as the terminal would wrap (and then \r returns only to its last row)
        assert all(len(part) <= 39 for part in redraws), redraws
        assert redraws[1].startswith("spin-up  0.6 s  target -10.00 Hz")
    finally:
        stream.close()
        os.close(master)


def test_a_line_that_fits_is_shown_whole_and_lasting_lines_are_never_cut():
    master, stream = _terminal(200)
    try:
        progress = Progress(stream=stream)
        progress.update("READY   A  -10.00 Hz  B  -10.01 Hz  (target -10.00)", force=True)
        progress.note("x" * 150)
        shown = _shown(master)
        assert "READY   A  -10.00 Hz  B  -10.01 Hz  (target -10.00)" in shown
        assert "x" * 150 in shown
    finally:
        stream.close()
        os.close(master)


def test_a_terminal_that_reports_no_width_gets_the_whole_line():
    master, stream = _terminal(0)  # a pty nobody sized: 0 columns
    try:
        progress = Progress(stream=stream)
        progress.update("spin-up  0.5 s  target -10.00 Hz", force=True)
        assert "spin-up  0.5 s  target -10.00 Hz" in _shown(master)
    finally:
        stream.close()
        os.close(master)
