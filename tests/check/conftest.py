"""Fixtures for the `rig check` tests: emulated rigs with wiring faults, each on its own EEPROM."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from check_support import configured_eeprom, rig_env, start_rig  # noqa: E402

from spinrig.host.emulator.harness import default_binary  # noqa: E402


@pytest.fixture
def env(tmp_path):
    """The environment of a `rig` child: no RIG_* from outside, its cache in tmp_path."""
    return rig_env(tmp_path)


@pytest.fixture(scope="session")
def eeprom_image(firmware_elf, tmp_path_factory):
    """ppr -> an EEPROM image configured for that encoder fitting, made once per session."""
    if not default_binary().is_file():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")
    made = {}

    def image(ppr):
        if ppr not in made:
            made[ppr] = configured_eeprom(tmp_path_factory.mktemp("image") / f"ppr{ppr}.bin", ppr)
        return made[ppr]

    return image


@pytest.fixture
def make_rig(eeprom_image, tmp_path):
    """Start emulated rigs (wiring faults, encoder fitting); all stopped after the test."""
    started = []

    def start(wiring=(), ppr=20, disc=None):
        """`ppr`: the configured enc_ppr; `disc`: the slots the encoder discs really have (ppr unless told)."""
        eeprom = tmp_path / f"eeprom{len(started)}.bin"
        started.append(start_rig(eeprom, eeprom_image(ppr), wiring, ppr if disc is None else disc))
        return started[-1]

    yield start
    for emu in started:
        emu.stop()
