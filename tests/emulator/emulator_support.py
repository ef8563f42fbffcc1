"""Helpers for the harness tests: the probe sketch's serial protocol and ATmega328P registers."""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import serial

PROBE_SOURCE = Path(__file__).parent / "probe" / "probe.c"

# ATmega328P data-space addresses
PIND, DDRB, PORTB, DDRC, PORTC, DDRD, PORTD = 0x29, 0x24, 0x25, 0x27, 0x28, 0x2A, 0x2B
TCCR1A, TCCR1B, ICR1, OCR1A, OCR1B = 0x80, 0x81, 0x86, 0x88, 0x8A
COM1A1, COM1A0, COM1B1, COM1B0 = 0x80, 0x40, 0x20, 0x10
CS10 = 0x01
PB1, PB2 = 0x02, 0x04  # ENA (D9), ENB (D10)
IN1, IN2, IN3, IN4 = 0x80, 0x40, 0x20, 0x10  # PD7, PD6, PD5, PD4
ENCODER_PULLUPS = 0x0C  # PD2, PD3 as INPUT_PULLUP
MCUSR_PORF, MCUSR_EXTRF, MCUSR_WDRF = 0x01, 0x02, 0x08

DEFAULT_NO_LOAD_HZ = (25.0, 25.0 * 0.97)
DEFAULT_TAU_S = 0.25
DEFAULT_DEADBAND = 0.06


def build_probe(out_dir: Path) -> Path:
    avr_gcc = shutil.which("avr-gcc")
    if avr_gcc is None:
        raise RuntimeError("avr-gcc not found: run `make setup` (Debian package gcc-avr)")
    elf = out_dir / "probe.elf"
    subprocess.run(
        [
            avr_gcc,
            "-mmcu=atmega328p",
            "-DF_CPU=16000000UL",
            "-Os",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-o",
            str(elf),
            str(PROBE_SOURCE),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    return elf


def steady_hz(duty: float, no_load_hz: float = DEFAULT_NO_LOAD_HZ[0], deadband: float = DEFAULT_DEADBAND) -> float:
    """The plant's documented steady speed for a drive fraction (0 inside the deadband)."""
    return no_load_hz * max(0.0, abs(duty) - deadband) / (1.0 - deadband) * math.copysign(1.0, duty)


class Probe:
    """The probe sketch on the emulator's pty: one command line, one reply line."""

    def __init__(self, port: str | serial.Serial, timeout: float = 10.0):
        self.port = serial.Serial(port, 115200, timeout=timeout) if isinstance(port, str) else port
        self.sync()

    def close(self) -> None:
        self.port.close()

    def sync(self) -> None:
        """Skip whatever the probe printed before (boot banner, stale replies)."""
        self.port.write(b"x sync-marker\n")
        while True:
            line = self.port.readline()
            if not line:
                raise TimeoutError("probe does not answer")
            if line == b"sync-marker\n":
                return

    def readline(self) -> str:
        line = self.port.readline()
        if not line.endswith(b"\n"):
            raise TimeoutError(f"probe reply incomplete: {line!r}")
        return line[:-1].decode("latin-1")

    def cmd(self, line: str) -> str:
        self.port.write(line.encode("latin-1") + b"\n")
        return self.readline()

    def write(self, addr: int, value: int) -> None:
        assert self.cmd(f"w {addr:x} {value:x}") == "ok"

    def write16(self, addr: int, value: int) -> None:
        assert self.cmd(f"W {addr:x} {value:x}") == "ok"

    def read(self, addr: int) -> int:
        reply = self.cmd(f"r {addr:x}")
        assert reply.startswith(f"r {addr:02x}="), reply
        return int(reply.split("=")[1], 16)

    def edges(self) -> tuple[int, int]:
        _, a, b = self.cmd("c").split()
        return int(a, 16), int(b, 16)

    def received(self) -> int:
        return int(self.cmd("n").split()[1], 16)

    def boot_mcusr(self) -> int:
        return int(self.cmd("m").split("=")[1], 16)

    # ---- motor wiring shortcuts ----

    def enable_outputs(self) -> None:
        """ENA/ENB and IN1..IN4 as outputs, encoder pins as pull-up inputs."""
        self.write(DDRB, PB1 | PB2)
        self.write(DDRD, IN1 | IN2 | IN3 | IN4)
        self.write(PORTD, ENCODER_PULLUPS)

    def directions(self, bits: int) -> None:
        self.write(PORTD, ENCODER_PULLUPS | bits)

    def timer1(self, wgm: int, com_bits: int, top: int | None = None, ocr_a: int = 0, ocr_b: int = 0) -> None:
        """Program Timer1: waveform mode, COM bits, ICR1 (when the mode uses it), OCR1A/B."""
        if top is not None:
            self.write16(ICR1, top)
        self.write16(OCR1A, ocr_a)
        self.write16(OCR1B, ocr_b)
        self.write(TCCR1A, com_bits | (wgm & 0x03))
        self.write(TCCR1B, ((wgm >> 2) & 0x03) << 3 | CS10)
