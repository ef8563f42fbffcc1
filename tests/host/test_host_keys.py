"""Operator keys: cbreak on a real terminal (restored on every exit), line input from a pipe."""

import os
import termios
import time

import pytest

from spinrig.host.base.lines import END
from spinrig.host.device.keys import ENTER, EOF, KeyReader


def test_single_keys_without_enter_on_a_terminal(terminal):
    master, stream = terminal
    with KeyReader(stream) as keys:
        assert keys.is_tty
        assert keys.read_key(timeout=0.05) is None
        os.write(master, b"f")
        assert keys.read_key(timeout=1) == "f"
        os.write(master, b"\rS")
        assert keys.read_key(timeout=1) == ENTER
        assert keys.read_key(timeout=1) == "s"


@pytest.mark.parametrize("escape", [RuntimeError, KeyboardInterrupt])
def test_terminal_mode_is_restored_however_the_block_ends(terminal, escape):
    _, stream = terminal
    before = termios.tcgetattr(stream.fileno())
    with pytest.raises(escape):
        with KeyReader(stream):
            during = termios.tcgetattr(stream.fileno())
            assert not during[3] & termios.ICANON and not during[3] & termios.ECHO
            assert during[3] & termios.ISIG, "Ctrl-C must still interrupt (and stop the motors)"
            raise escape()
    assert termios.tcgetattr(stream.fileno()) == before


def test_flush_forgets_keys_typed_ahead(terminal):
    master, stream = terminal
    with KeyReader(stream) as keys:
        os.write(master, b"y")
        time.sleep(0.05)  # the key reaches the terminal's input queue
        keys.flush()
        assert keys.read_key(timeout=0.1) is None


def test_lines_from_a_pipe_are_keys_and_eof_quits():
    read_end, write_end = os.pipe()
    os.write(write_end, b"f\n\nyes\n")
    os.close(write_end)
    with os.fdopen(read_end, "rb", buffering=0) as stream, KeyReader(stream) as keys:
        assert not keys.is_tty
        assert [keys.read_key(timeout=1) for _ in range(4)] == ["f", ENTER, "y", EOF]


def test_keys_and_typed_lines_share_one_buffer_so_nothing_read_ahead_is_lost():
    read_end, write_end = os.pipe()
    os.write(write_end, b"f\n3.31\n  -9.6 \nq")  # arrives at once: one read takes it all
    os.close(write_end)
    with os.fdopen(read_end, "rb", buffering=0) as stream, KeyReader(stream) as keys:
        assert keys.read_key(timeout=1) == "f"
        assert keys.read_line(timeout=1) == "3.31"
        assert keys.read_line(timeout=1) == "-9.6"
        assert keys.read_key(timeout=1) == "q"  # a last line without its newline still counts
        assert keys.read_line(timeout=1) is END


def test_a_pipe_that_stays_open_gives_none_after_the_timeout():
    read_end, write_end = os.pipe()
    try:
        with os.fdopen(read_end, "rb", buffering=0) as stream, KeyReader(stream) as keys:
            os.write(write_end, b"partial")
            assert keys.read_line(timeout=0.05) is None
            os.write(write_end, b" line\n")
            assert keys.read_line(timeout=1) == "partial line"
    finally:
        os.close(write_end)
