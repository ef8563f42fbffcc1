"""Native unit tests of the firmware's portable core: firmware/core built with gcc against
tests/firmware/native (a memory-backed board, simulated motors), one pytest case per C test."""

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CORE_TESTS = ROOT / "build" / "firmware" / "core_tests"
BUILD_FAILED = "build-of-core_tests"


def _build() -> subprocess.CompletedProcess:
    return subprocess.run(["make", "-s", "firmware-native"], cwd=ROOT, capture_output=True, text=True, timeout=300)


def pytest_generate_tests(metafunc):
    if "core_test" not in metafunc.fixturenames:
        return
    names = [BUILD_FAILED]
    if _build().returncode == 0:
        listed = subprocess.run([str(CORE_TESTS), "--list"], capture_output=True, text=True, timeout=60)
        names = sorted(listed.stdout.split()) or names
    metafunc.parametrize("core_test", names)


def test_core(core_test):
    if core_test == BUILD_FAILED:
        build = _build()
        pytest.fail(f"`make firmware-native` failed:\n{build.stdout}{build.stderr}")
    run = subprocess.run([str(CORE_TESTS), core_test], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, f"{run.stdout}{run.stderr}"
    assert run.stdout.strip() == f"PASS {core_test}"
