"""The package layout and the built firmware image, as a newcomer gets them."""

import subprocess
import sys
import time
from pathlib import Path

import spinrig.host
import spinrig.protocol
import spinrig.sim

ROOT = Path(__file__).resolve().parents[1]


def test_packages_map_to_top_level_directories():
    for module, folder in ((spinrig.host, "host"), (spinrig.protocol, "protocol"), (spinrig.sim, "sim")):
        assert module.__file__.startswith(str(ROOT / folder))


def test_rig_help_runs_as_a_process():
    out = subprocess.run(
        [sys.executable, "-m", "spinrig.host.cli", "--help"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert "Usage:" in out.stdout


def test_firmware_boots_in_simavr_and_announces_itself_over_its_uart(firmware_elf):
    """The built image runs in the emulated Uno and its first frame is a BOOT event."""
    import serial

    from spinrig.host.emulator.harness import Emulator
    from spinrig.protocol import PROTOCOL_VERSION, SCHEMA_HASH, FrameDecoder

    decoder = FrameDecoder()
    with Emulator(firmware_elf, eeprom=None) as emu, serial.Serial(emu.port, 115200, timeout=0.2) as port:
        emu.reset(flush=True)
        messages = []
        deadline = time.monotonic() + 20
        while not messages and time.monotonic() < deadline:
            messages = decoder.feed(port.read(256))
    assert messages, "the firmware printed no valid frame"
    boot = messages[0]
    assert (boot.kind, boot.name) == ("event", "BOOT")
    assert (boot.fields["proto_major"], boot.fields["proto_minor"]) == PROTOCOL_VERSION
    assert boot.fields["schema_hash"] == SCHEMA_HASH
    assert boot.fields["motors"] == 2


PROVISION = ROOT / "firmware" / "toolchain" / "provision.sh"
STATE = ROOT / ".provision"


def _provision(*steps, **env):
    import os

    return subprocess.run(
        [str(PROVISION), *steps], capture_output=True, text=True, timeout=600, env={**os.environ, **env}
    )


def test_provisioning_twice_skips_the_work_the_second_time():
    assert _provision("all").returncode == 0
    logs = {p: p.stat().st_mtime_ns for p in STATE.glob("*.log")}
    again = _provision("all")
    assert again.returncode == 0, again.stderr
    assert again.stdout == again.stderr == ""
    assert {p: p.stat().st_mtime_ns for p in STATE.glob("*.log")} == logs, "a step ran again"


def test_bogus_debian_package_fails_in_one_line_and_the_next_run_recovers():
    import os

    import pytest

    if os.geteuid() != 0:
        pytest.skip("apt provisioning needs root")
    bad = _provision("apt", EXTRA_APT="spinrig-no-such-package")
    assert bad.returncode != 0
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "spinrig-no-such-package" in lines[0], bad.stderr
    good = _provision("apt")
    assert good.returncode == 0, good.stderr
    assert (STATE / "apt.stamp").exists()


def test_bogus_python_package_fails_in_one_line_and_the_next_run_recovers():
    bad = _provision("venv", EXTRA_PIP="spinrig-no-such-distribution==0.0")
    assert bad.returncode != 0
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install" in lines[0] and "spinrig-no-such-distribution" in lines[0], bad.stderr
    good = _provision("venv")
    assert good.returncode == 0, good.stderr
    assert (STATE / "venv.stamp").exists()


def test_plain_install_outside_the_repository_gives_a_working_rig(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = subprocess.run(
        [str(venv / "bin" / "pip"), "install", "-q", "--disable-pip-version-check", str(ROOT)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert pip.returncode == 0, pip.stderr[-2000:]
    imports = subprocess.run(
        [
            str(venv / "bin" / "python"),
            "-c",
            "import spinrig.host, spinrig.protocol, spinrig.sim, sys; print(spinrig.sim.__file__)",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    assert imports.returncode == 0, imports.stderr
    assert str(venv) in imports.stdout and str(ROOT) not in imports.stdout
    helped = subprocess.run(
        [str(venv / "bin" / "rig"), "--help"], capture_output=True, text=True, timeout=60, cwd=tmp_path
    )
    assert helped.returncode == 0, helped.stderr
    assert "Commands:" in helped.stdout
