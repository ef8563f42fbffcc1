"""The user-visible output of `rig` against the transcripts in tests/cli/golden/ (see transcripts.py)."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import transcripts  # noqa: E402

GOLDEN_HELP = sorted(path.stem for path in transcripts.GOLDEN.glob("help_*.txt"))


def golden(name: str) -> str:
    return (transcripts.GOLDEN / name).read_text()


def help_command(key: str) -> list[str]:
    """help_rig -> [], help_config_set -> ["config", "set"] (no command name has an underscore)."""
    words = key.split("_")[1:]
    return [] if words == ["rig"] else words


def test_the_commands_are_those_with_a_golden_help():
    """Every command and every group's subcommand (found in the help texts) has its golden help."""
    listed = {"help_rig"}
    for name in transcripts.command_names(transcripts.rig(["--help"]).stdout):
        listed.add(f"help_{name}")
        listed.update(f"help_{name}_{sub}" for sub in transcripts.command_names(golden(f"help_{name}.txt")))
    assert listed == set(GOLDEN_HELP)


@pytest.mark.parametrize("key", GOLDEN_HELP)
def test_help_text_is_unchanged(key):
    assert transcripts.rig([*help_command(key), "--help"]).stdout == golden(f"{key}.txt")


@pytest.mark.parametrize("key", sorted(transcripts.SIM_TRANSCRIPTS))
def test_simulation_output_is_unchanged(key):
    assert transcripts.rig(transcripts.SIM_TRANSCRIPTS[key]).stdout == golden(f"{key}.txt")


def test_report_of_the_essay_session_is_unchanged(tmp_path):
    assert json.loads(transcripts.report_essay(tmp_path)) == json.loads(golden("report_essay.json"))


@pytest.mark.emulator
def test_scripted_spin_on_the_emulated_rig_gives_the_same_fields(firmware_elf, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))  # a factory-configured EEPROM of its own
    assert transcripts.spin_fields() == json.loads(golden("spin_-10_until_ready.json"))
