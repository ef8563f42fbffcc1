"""Fixtures for the harness tests: the probe sketch (built once with avr-gcc) in a running rig."""

from __future__ import annotations

from pathlib import Path

import pytest
from emulator_support import Probe, build_probe

from spinrig.host.emulator.harness import Emulator, default_binary


@pytest.fixture(scope="session")
def harness() -> Path:
    binary = default_binary()
    if not binary.is_file():
        pytest.fail(f"{binary} is missing: run `make emulator`")
    return binary


@pytest.fixture(scope="session")
def probe_elf(tmp_path_factory) -> Path:
    return build_probe(tmp_path_factory.mktemp("probe"))


@pytest.fixture
def make_rig(harness, probe_elf):
    """Start rigs running the probe (unpaced unless told); all are stopped after the test."""
    started: list[Emulator] = []

    def start(**kwargs) -> Emulator:
        kwargs.setdefault("speed", 0)
        emu = Emulator(kwargs.pop("elf", probe_elf), binary=harness, **kwargs).start()
        started.append(emu)
        return emu

    yield start
    for emu in started:
        emu.stop()


@pytest.fixture
def rig(make_rig) -> Emulator:
    return make_rig()


@pytest.fixture
def probe(rig):
    p = Probe(rig.port)
    yield p
    p.close()
