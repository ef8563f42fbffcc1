"""Fixtures for the firmware tests that run the real image in the emulated rig."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from emulated_rig import EmulatedRig  # noqa: E402

from spinrig.host.emulator.harness import default_binary  # noqa: E402


@pytest.fixture(scope="module")
def emulated(firmware_elf, tmp_path_factory):
    """Start rigs for this module (each with its own EEPROM file); all stopped at its end."""
    if not default_binary().is_file():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")
    started: list[EmulatedRig] = []

    def start(**kwargs) -> EmulatedRig:
        eeprom = tmp_path_factory.mktemp("eeprom") / "eeprom.bin"
        started.append(EmulatedRig(eeprom, **kwargs))
        return started[-1]

    yield start
    for rig in started:
        rig.close()


@pytest.fixture(scope="module")
def module_rig(emulated) -> EmulatedRig:
    """One rig with encoders (20 ppr), shared by the tests of a module."""
    return emulated(ppr=20)


@pytest.fixture
def rig(module_rig) -> EmulatedRig:
    """The module's rig, back at IDLE on the default config before each test."""
    module_rig.recover()
    return module_rig
