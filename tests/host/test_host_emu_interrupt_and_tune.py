"""On `emu://` the terminal's Ctrl-C reaches `rig` alone (the emulator runs in its own session), so the
motors stop over the link and the emulator after them; `rig tune` says which level it is on and how
long it may still take."""

import re
import subprocess
from pathlib import Path

import pytest
from host_support import PtyRig, rig_command, rig_environment

import spinrig.host.cli.exitcodes as exitcodes
from spinrig.host.emulator.harness import default_binary

pytestmark = pytest.mark.emulator


@pytest.fixture
def built(firmware_elf):
    if not default_binary().exists():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")


def _harnesses_using(folder):
    """Running emulator harnesses whose command line names `folder` (their EEPROM lives there)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                words = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if words and words[0].endswith(b"rig-emulator") and any(str(folder).encode() in w for w in words):
                found.append(int(entry.name))
    return found


def test_ctrl_c_on_emu_stops_the_motors_and_then_the_emulator(built, tmp_path):
    session = PtyRig("--port", "emu://", "spin", "8", env=rig_environment(tmp_path))
    try:
        session.expect("[q]uit")
        assert _harnesses_using(tmp_path), "the emulated rig runs while the console waits"
        session.type("\x03")  # Ctrl-C typed at the terminal: SIGINT to its foreground process group
        code = session.wait()
    finally:
        session.kill()
    assert code == exitcodes.INTERRUPTED, session.screen
    last = session.screen.strip().splitlines()[-1]
    assert last == "rig: interrupted: motors stopped", session.screen
    assert _harnesses_using(tmp_path) == [], "rig ended the emulator after stopping the motors"


def test_tune_shows_the_level_and_the_time_left(built, tmp_path):
    proc = subprocess.run(
        rig_command("--port", "emu://", "tune", "--levels", "300,500", "--settle", "0.6", "--no-save"),
        env=rig_environment(tmp_path),
        input="n\n",
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    live = [line for line in proc.stderr.splitlines() if line.startswith("level ")]
    levels = [re.match(r"level (\d)/4 \((fwd|rev) ([-+]\d+) ‰\)", line).groups() for line in live]
    assert sorted(set(levels)) == [
        ("1", "fwd", "+300"),
        ("2", "fwd", "+500"),
        ("3", "rev", "-300"),
        ("4", "rev", "-500"),
    ]
    left = [int(re.search(r"at most (\d+) s left$", line).group(1)) for line in live]
    assert left[0] >= 2 and left[-1] <= 1, left
    assert left == sorted(left, reverse=True), "the time left only counts down"
    assert "nothing written" in proc.stdout
