"""Shared pytest fixtures: paths of the built artefacts."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE_ELF = ROOT / ".pio" / "build" / "uno" / "firmware.elf"


@pytest.fixture(scope="session")
def firmware_elf() -> Path:
    if not FIRMWARE_ELF.exists():
        pytest.fail(f"{FIRMWARE_ELF} is missing: run `make firmware`")
    return FIRMWARE_ELF
