"""The package layout and the built firmware image, as a newcomer gets them."""
import subprocess
import sys
import time

import spinrig.host
import spinrig.protocol
import spinrig.sim

from conftest import ROOT


def test_packages_map_to_top_level_directories():
    for module, folder in ((spinrig.host, "host"), (spinrig.protocol, "protocol"), (spinrig.sim, "sim")):
        assert module.__file__.startswith(str(ROOT / folder))


def test_rig_help_runs_as_a_process():
    out = subprocess.run([sys.executable, "-m", "spinrig.host.cli", "--help"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "Usage:" in out.stdout


def test_firmware_boots_in_simavr_and_prints_its_banner(firmware_elf):
    proc = subprocess.Popen(["simavr", "-m", "atmega328p", "-f", "16000000", str(firmware_elf)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        seen = b""
        deadline = time.monotonic() + 20
        while b"spinrig" not in seen and time.monotonic() < deadline:
            seen += proc.stdout.read1(256)
    finally:
        proc.kill()
        proc.wait()
    assert b"spinrig firmware" in seen
