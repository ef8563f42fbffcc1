"""`rig flash` end to end: PlatformIO and avrdude upload the firmware through the Uno's
bootloader (optiboot in the emulated rig, self-programming its flash), then `rig` checks HELLO."""

import shutil
import subprocess

import pytest
import serial

import spinrig.host.cli.exitcodes as errors
from spinrig import protocol as P
from spinrig.host.cli.flash import upload_problem
from spinrig.host.emulator.harness import Emulator, default_bootloader

pytestmark = pytest.mark.emulator

SILENT_SKETCH = "int main(void) { for (;;) {} }\n"


@pytest.fixture
def silent_board(tmp_path):
    """An emulated Uno with its bootloader and an application that never answers."""
    if not default_bootloader().is_file():
        pytest.fail(f"{default_bootloader()} is missing: run `make emulator`")
    source, elf = tmp_path / "silent.c", tmp_path / "silent.elf"
    source.write_text(SILENT_SKETCH)
    subprocess.run(
        [shutil.which("avr-gcc") or "avr-gcc", "-mmcu=atmega328p", "-Os", "-o", str(elf), str(source)], check=True
    )
    with Emulator(elf, eeprom=None, speed=1.0, bootloader=default_bootloader()) as emu:
        yield emu


def answers_hello(port_path):
    with serial.Serial(port_path, P.BAUD, timeout=0.5) as port:
        port.write(P.encode(P.request("HELLO", 1)))
        return port.read(64) != b""


def test_rig_flash_uploads_through_the_bootloader_and_the_new_image_answers(rig, silent_board):
    emu = silent_board
    assert not answers_hello(emu.port), "the silent sketch is what runs before the upload"
    result = rig("flash", "--port", emu.port)
    assert result.exit_code == 0, result.stderr
    assert result.stdout.startswith(f"flashed {emu.port}: firmware ")
    assert f"protocol {P.PROTOCOL_VERSION[0]}.{P.PROTOCOL_VERSION[1]}" in result.stdout
    assert "matches this host" in result.stdout
    status = emu.status()
    # avrdude's GET_SYNC stood in for the DTR pulse a pty cannot carry: one reset into optiboot,
    # which ended by its watchdog in the uploaded firmware
    assert status["uart"]["autoresets"] == 1
    assert status["resets"]["external"] == 1 and status["resets"]["watchdog"] >= 1
    after = rig("--port", emu.port, "status")
    assert after.exit_code == 0 and "firmware 1.0.0" in after.stdout
    assert "last reset: unknown (the bootloader hides it)" in after.stdout, "optiboot 4.4 cleared MCUSR"


def test_without_a_bootloader_the_upload_fails_in_one_line_that_says_so(rig, emulated_rig):
    emu = emulated_rig()  # the firmware answers '$' frames where optiboot would sync
    result = rig("flash", "--port", emu.port)
    assert result.exit_code == errors.UNREACHABLE
    (line,) = result.stderr.strip().splitlines()[-1:]
    assert "not in sync" in line and "`rig emulator --bootloader`" in line and "TIOCM" not in line
    assert rig("--port", emu.port, "status").exit_code == 0, "the firmware still runs"


@pytest.mark.parametrize(
    "output, problem, fix",
    [
        (
            'avrdude OS error: ioctl("TIOCMGET"): Inappropriate ioctl for device\n'
            "avrdude warning: attempt 10 of 10: not in sync: resp=0x00\n"
            "avrdude error: unable to open programmer arduino on port /dev/ttyACM0\n*** [upload] Error 1\n",
            "not in sync: resp=0x00",
            "no bootloader answered",
        ),
        (
            "avrdude error: cannot open port /dev/ttyACM0: Permission denied\n*** [upload] Error 1\n",
            "Permission denied",
            "check the port and cable",
        ),
        (
            "src/main.cpp:3:1: error: expected ';'\n*** [.pio/build/uno/src/main.o] Error 1\n[FAILED] Took 1.2 s\n",
            "expected ';'",
            "check the build (`make firmware`)",
        ),
    ],
)
def test_the_upload_failure_line_names_avrdudes_reason(output, problem, fix):
    said, advice = upload_problem(output)
    assert problem in said and fix in advice and "TIOCM" not in said
