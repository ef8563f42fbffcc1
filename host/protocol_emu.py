"""pyserial URL handler `emu://`: the emulated rig running the built firmware, as a serial port.

    spinrig.host.emulator.register()
    port = serial.serial_for_url("emu://?ppr=0&speed=1", baudrate=115200)
    port.emulator.inject("stall", motor="a")
    port.close()                    # stops the emulator

Opening the port starts the emulator and resets the AVR, as a real Uno's DTR auto-reset does
(what the AVR sent before is discarded); closing it stops the emulator. Without `eeprom=` the
EEPROM persists in the user cache dir (default_eeprom_path()); `eeprom=none` disables that.
"""
from __future__ import annotations

from urllib.parse import parse_qsl, urlsplit

from serial.serialposix import Serial as PosixSerial
from serial.serialutil import SerialException

from spinrig.host.emulator import Emulator, EmulatorError, default_eeprom_path


def _pair(text: str) -> float | tuple[float, float]:
    parts = [float(p) for p in text.split(",")]
    if len(parts) == 1:
        return parts[0]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(text)


def _flag(text: str) -> bool:
    if text not in ("0", "1"):
        raise ValueError(text)
    return text == "1"


# option -> (parser, description)
OPTIONS = {
    "ppr": (int, "encoder pulses per revolution, 0 = no encoders"),
    "encoders": (_flag, "1 = encoders fitted (20 ppr), 0 = none"),
    "eeprom": (str, "EEPROM file, or 'none'"),
    "speed": (float, "simulated / real time, 0 = as fast as possible"),
    "elf": (str, "firmware image"),
    "seed": (int, "line-noise seed"),
    "no_load_hz": (_pair, "no-load speed A[,B]"),
    "tau": (_pair, "time constant s A[,B]"),
    "deadband": (_pair, "deadband A[,B]"),
    "coast_tau": (_pair, "coast time constant A[,B]"),
    "brake_tau": (_pair, "brake time constant A[,B]"),
    "ball": (float, "ball coupling rate 1/s"),
}


def parse_url(url: str) -> dict:
    """emu://?opt=value&... -> Emulator keyword arguments (ValueError naming the valid ones)."""
    parts = urlsplit(url)
    if parts.scheme != "emu":
        raise ValueError(f"expected an emu:// URL, got {url!r}")
    if parts.netloc or parts.path not in ("", "/"):
        raise ValueError(f"emu:// takes options only (emu://?ppr=0&speed=1), got {url!r}")
    valid = ", ".join(OPTIONS)
    kwargs: dict = {}
    for key, text in parse_qsl(parts.query, keep_blank_values=True):
        if key not in OPTIONS:
            raise ValueError(f"emu:// option {key!r} unknown; valid options: {valid}")
        parser, description = OPTIONS[key]
        try:
            value = parser(text)
        except ValueError:
            raise ValueError(f"emu:// option {key}={text!r} is invalid: {description}") from None
        if key == "encoders":
            kwargs["ppr"] = 20 if value else 0
        elif key == "eeprom":
            kwargs["eeprom"] = None if text.lower() == "none" else text
        else:
            kwargs[key] = value
    kwargs.setdefault("eeprom", default_eeprom_path())
    return kwargs


class Serial(PosixSerial):
    """A pty serial port onto an emulated rig that this object owns."""

    _emulator: Emulator | None = None

    def from_url(self, url: str) -> dict:
        return parse_url(url)

    @property
    def emulator(self) -> Emulator | None:
        return self._emulator

    def open(self) -> None:
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        if self.is_open:
            raise SerialException("Port is already open.")
        url = self._port
        emu = Emulator(**self.from_url(url))
        emu.start()
        try:
            self._port = self.portstr = emu.port
            super().open()
            # DTR auto-reset: a fresh start of the firmware, nothing stale in the input
            emu.reset(flush=True)
        except (SerialException, EmulatorError, OSError):
            emu.stop()
            if self.is_open:
                super().close()
            raise
        finally:
            self._port = self.portstr = url
        self._emulator = emu

    def close(self) -> None:
        super().close()
        emu, self._emulator = self._emulator, None
        if emu is not None:
            emu.stop()
