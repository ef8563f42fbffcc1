"""What a class sees on an 80-column terminal: tables and prose broken between words, an error on a
line of its own after a live status line, the global options also after the command."""

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios
from pathlib import Path

from spinrig.host.base.errors import DeviceFault
from spinrig.host.base.text import table, wrap
from spinrig.host.cli.exitcodes import report
from spinrig.host.cli.output import Progress

RIG = Path(sys.executable).with_name("rig")


def _terminal(columns):
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    return master, slave


def _rig_on_terminal(args, columns, env):
    """`rig ARGS` with stdout and stderr on a pty `columns` wide; everything it printed."""
    master, slave = _terminal(columns)
    try:
        proc = subprocess.run([str(RIG), *args], stdout=slave, stderr=slave, env=env, timeout=120)
        os.close(slave)
        out = b""
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            out += chunk
    finally:
        os.close(master)
    return proc.returncode, out.decode("utf-8").replace("\r\n", "\n")


def _words(text):
    return text.split()


def test_a_wide_table_wraps_its_text_column_between_words_to_fit():
    meaning = "Encoder pulses per revolution on D2 (A) and D3 (B); 0 = no encoders (open loop)."
    rows = [["enc_ppr", 20, "pulses/rev", "0..64", 20, meaning], ["invert_a", 0, "bool", "0..1", 0, "Motor A turns."]]
    text = table(rows, ["key", "value", "unit", "range", "default", "meaning"], align=list("<><>><"), width=80)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert len(lines) > 4, "the long meaning should have gone onto continuation lines"
    column = lines[0].index("meaning")
    continued = " ".join(line[column:].strip() for line in lines[2:] if not line.startswith("invert_a"))
    assert continued.startswith(meaning), "every word of the meaning kept, in order, none cut"


def test_a_table_that_fits_is_unchanged_by_the_width():
    rows = [["a", 1], ["bb", 22]]
    assert table(rows, ["k", "v"], width=80) == table(rows, ["k", "v"], width=None)


def test_optional_columns_go_first_and_are_named_when_nothing_else_fits():
    rows = [[1, "-12", "1", "ok", "-12.00", "3.509", "-9.99/-10.01", "3.579", "12:00:00"]]
    headers = ["#", "set Hz", "trial", "status", "spin Hz", "dist m", "motors A/B Hz", "pred m", "time"]
    text = table(rows, headers, align=list(">>><>>>><"), width=50, optional=(6, 7))
    assert max(len(line) for line in text.splitlines()) <= 50
    note = " ".join(text.split("(left out to fit the terminal:")[1].split())
    assert note.startswith("motors A/B Hz, pred m;") and "-9.99/-10.01" not in text


def test_prose_is_broken_between_words_with_an_indented_continuation():
    line = "predicted: 2nd bounce at 3.48 m ± 0.05 m (minmax 3.44..3.53 m), 1st bounce at 2.43 m"
    wrapped = wrap(line, width=60).splitlines()
    assert len(wrapped) == 2 and wrapped[1].startswith("  ")
    assert _words(" ".join(wrapped)) == _words(line), "no word cut ('2.' / '03 m')"


def test_session_show_and_report_fit_an_80_column_terminal(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("RIG_", "COLUMNS"))}
    env["XDG_DATA_HOME"] = str(tmp_path)
    subprocess.run([str(RIG), "session", "import", "--essay", "essay"], env=env, check=True, capture_output=True)
    for args in (["session", "show", "essay"], ["report", "essay"], ["calibrate", "essay"]):
        code, shown = _rig_on_terminal(args, 80, env)
        assert code == 0, shown
        assert max(len(line) for line in shown.splitlines()) <= 80, (args, shown)
        assert "\n" in shown
    code, shown = _rig_on_terminal(["session", "show", "essay"], 80, env)
    assert "left out to fit the terminal: motors A/B Hz, pred m" in " ".join(shown.split())


def test_on_a_pipe_nothing_is_wrapped(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("RIG_", "COLUMNS"))}
    env["XDG_DATA_HOME"] = str(tmp_path)
    subprocess.run([str(RIG), "session", "import", "--essay", "essay"], env=env, check=True, capture_output=True)
    out = subprocess.run([str(RIG), "session", "show", "essay"], env=env, capture_output=True, text=True).stdout
    assert "motors A/B Hz" in out and "left out" not in out


def test_an_error_after_a_live_line_starts_a_line_of_its_own():
    master, slave = _terminal(120)
    stream = os.fdopen(slave, "w", encoding="utf-8")
    try:
        progress = Progress(stream=stream)
        progress.update("READY   A -10.00 Hz  B -10.01 Hz  (target -10.00)   [f]ire [s]top [r]espin [q]uit", force=True)
        code = report(DeviceFault("fault latched: STALL_A: motor driven but it never got turning"), stream=stream)
        shown = ""
        while not shown.endswith("\n"):  # the pty hands it over in pieces
            shown += os.read(master, 65536).decode("utf-8")
    finally:
        stream.close()
        os.close(master)
    assert code == 5
    last = shown.rstrip("\r\n").split("\r")[-1]
    assert last.startswith("rig: fault latched: STALL_A"), repr(shown)
    assert "[q]uitrig" not in shown


def test_global_options_are_accepted_after_the_command_too(rig):
    before = rig("--port", "/dev/ttyNOSUCH", "status")
    after = rig("status", "--port", "/dev/ttyNOSUCH")
    assert after.exit_code == before.exit_code == 4, after.stderr
    assert "/dev/ttyNOSUCH" in after.stderr and "No such option" not in after.stderr
    nested = rig("config", "list", "--port", "/dev/ttyNOSUCH", "--baud", "9600")
    assert nested.exit_code == 4 and "/dev/ttyNOSUCH" in nested.stderr
    bad = rig("status", "--port", "nosuch://x")
    assert bad.exit_code == 2 and "unknown URL scheme" in bad.stderr


def test_a_command_with_its_own_option_of_that_name_keeps_it(rig):
    from spinrig.host.cli.main import COMMANDS, cli

    flash = cli.get_command(None, "flash")
    ports = [p for p in flash.params if "--port" in getattr(p, "opts", ())]
    assert len(ports) == 1 and not ports[0].hidden
    assert "flash" in COMMANDS


def test_a_column_empty_in_every_row_fits_a_narrow_terminal():
    rows = [["", "/dev/ttyS0", "n/a " * 12, "PNP0501"], ["", "/dev/ttyS1", "n/a", "PNP0501"]]
    lines = table(rows, ["", "device", "what", "hardware id"], align=["<"] * 4, width=40).splitlines()
    assert max(len(line) for line in lines) <= 40 and "/dev/ttyS1" in lines[-1]


def test_control_characters_in_a_cell_are_shown_escaped():
    text = table([["a\x1b[2Jb", "\u202eevil"]], ["name", "note"], align=["<", "<"])
    assert "\x1b" not in text and "\u202e" not in text and "a\\x1b[2Jb" in text and "\\u202eevil" in text
