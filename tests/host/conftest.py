"""Fixtures for the `rig` CLI tests: an isolated environment, a CliRunner, fake USB port listings, a terminal."""

import os
import pty

import pytest
from click.testing import CliRunner

from spinrig.host.cli.main import cli


@pytest.fixture(autouse=True)
def clean_rig_environment(monkeypatch, tmp_path):
    """No RIG_* settings from the developer's shell; caches and configs in a temp dir."""
    for name in ("RIG_PORT", "RIG_BAUD", "RIG_JSON", "RIG_VERBOSE"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))


@pytest.fixture
def rig():
    """rig(*args) -> click Result with separate .stdout / .stderr and .exit_code."""
    runner = CliRunner()

    def invoke(*args, env=None, input=None):
        return runner.invoke(cli, [str(a) for a in args], env=env, input=input, catch_exceptions=False)

    return invoke


@pytest.fixture
def fake_ports(mocker):
    """Replace the OS port listing (the one truly external part) with the given entries."""

    def install(*entries):
        return mocker.patch("serial.tools.list_ports.comports", return_value=list(entries))

    return install


@pytest.fixture
def emulated_rig(firmware_elf, tmp_path):
    """A running emulated rig (real firmware, own EEPROM file) whose pty `rig` connects to.

    Tests use it where they must see the motors after `rig` has gone (the emulator outlives it).
    """
    from spinrig.host.emulator.harness import Emulator

    def start(**options):
        emu = Emulator(firmware_elf, eeprom=tmp_path / "eeprom.bin", **options).start()
        started.append(emu)
        return emu

    started = []
    yield start
    for emu in started:
        emu.stop()


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """The user cache dir (emu://'s persistent EEPROM) for this test only, in-process and for children."""
    path = tmp_path / "cache"
    monkeypatch.setenv("XDG_CACHE_HOME", str(path))
    return path


@pytest.fixture
def terminal():
    """A pseudo-terminal: (master fd to type on, the slave as a binary stream for KeyReader)."""
    master, slave = pty.openpty()
    stream = os.fdopen(slave, "rb", buffering=0)
    yield master, stream
    stream.close()
    os.close(master)
