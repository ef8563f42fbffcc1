"""pyserial URL handler `emu://`: the emulated rig running the built firmware, as a serial port.

    spinrig.host.emulator.harness.register()
    port = serial.serial_for_url("emu://?ppr=0&speed=1", baudrate=115200)
    port.emulator.inject("stall", motor="a")
    port.close()                    # stops the emulator

Opening the port starts the emulator and resets the AVR, as a real Uno's DTR auto-reset does
(what the AVR sent before is discarded); closing it stops the emulator. Without `eeprom=` the
EEPROM persists in the user cache dir, one file per encoder fitting (default_eeprom_path(ppr));
`eeprom=none` gives a blank chip every time.

A rig leaves its builder configured for its hardware, so a NEW EEPROM (a file that does not
exist yet, or `eeprom=none`) is factory-configured before the port is handed out: enc_ppr set
to the emulated encoders and saved, over the protocol, then the usual reset. An existing file
is the user's config and is never touched. `factory=0` leaves a new EEPROM blank (the
firmware's compiled-in defaults; needed for an image that is not the rig firmware).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from urllib.parse import parse_qsl, urlsplit

from serial.serialposix import Serial as PosixSerial
from serial.serialutil import SerialException

from spinrig.host.emulator.harness import (
    DEFAULT_PPR,
    WIRING_FAULTS,
    Emulator,
    EmulatorError,
    check_wiring,
    default_bootloader,
    default_eeprom_path,
)

FACTORY_HELLO_TIMEOUT_S = 10.0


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


def _within(parse, low, high):
    """`parse`, refusing values outside low..high (those the harness or the firmware refuses)."""

    def checked(text):
        value = parse(text)
        if not low <= value <= high:
            raise ValueError(text)
        return value

    return checked


# option -> (parser, description); the ranges are enc_ppr's (protocol spec) and the harness's
OPTIONS = {
    "ppr": (_within(int, 0, 64), "encoder pulses per revolution 0..64, 0 = no encoders"),
    "encoders": (_flag, f"1 = encoders fitted ({DEFAULT_PPR} ppr), 0 = none"),
    "eeprom": (str, "EEPROM file, or 'none'"),
    "speed": (_within(float, 0, 1000), "simulated / real time 0..1000, 0 = as fast as possible"),
    "elf": (str, "firmware image"),
    "seed": (int, "line-noise seed"),
    "no_load_hz": (_pair, "no-load speed A[,B]"),
    "tau": (_pair, "time constant s A[,B]"),
    "deadband": (_pair, "deadband A[,B]"),
    "coast_tau": (_pair, "coast time constant A[,B]"),
    "brake_tau": (_pair, "brake time constant A[,B]"),
    "ball": (_within(float, 0, 1000), "ball coupling rate 0..1000 1/s"),
    "factory": (_flag, "1 = configure a new EEPROM for the emulated encoders, 0 = leave it blank"),
    "bootloader": (_flag, "1 = boot through the Uno's optiboot (about 1.4 s after each open, as a board)"),
    "wiring": (
        lambda text: check_wiring(text.split(",") if text else ()),
        f"comma-separated wiring faults: {', '.join(WIRING_FAULTS)}",
    ),
}


def parse_url(url: str) -> dict:
    """emu://?opt=value&... -> Emulator keyword arguments plus `factory` (ValueError naming the
    valid options). The default EEPROM file is the one of the emulated encoder fitting."""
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
            kwargs["ppr"] = DEFAULT_PPR if value else 0
        elif key == "eeprom":
            kwargs["eeprom"] = None if text.lower() == "none" else text
        elif key == "bootloader":
            kwargs["bootloader"] = default_bootloader() if value else None
        else:
            kwargs[key] = value
    kwargs.setdefault("eeprom", default_eeprom_path(kwargs.get("ppr", DEFAULT_PPR), kwargs.get("wiring", ())))
    kwargs.setdefault("factory", True)
    return kwargs


def is_blank(eeprom: str | Path | None) -> bool:
    """A chip that nobody configured yet: no file (the harness creates it), or none kept."""
    return eeprom is None or not Path(eeprom).exists()


def factory_configure(emu: Emulator) -> None:
    """Configure the blank EEPROM of a running rig for its emulated hardware, as the rig's
    builder does once: enc_ppr = the emulated encoders, saved (CFG_SAVE). Over the protocol on
    the rig's pty, from a fresh boot; the caller resets the AVR afterwards, so whoever opens the
    port next meets a clean boot from the saved config. EmulatorError when the image does not
    answer as the rig firmware (`factory=0` leaves the EEPROM blank): the emulator is then
    stopped and its EEPROM file removed, so that the next start tries again."""
    import serial

    from spinrig.host.device.client import Client, DeviceError
    from spinrig.protocol import BAUD

    try:
        with serial.Serial(emu.port, BAUD, timeout=0.05) as port:
            emu.reset(flush=True)
            with Client(port) as client, warnings.catch_warnings():
                warnings.simplefilter("ignore")  # version warnings are for the user's session
                client.connect(timeout=FACTORY_HELLO_TIMEOUT_S)
                client.config_set("enc_ppr", emu.ppr)
                client.config_save()
    except (DeviceError, EmulatorError, ValueError, SerialException, OSError) as exc:
        emu.stop()
        if emu.eeprom is not None:
            emu.eeprom.unlink(missing_ok=True)
        raise EmulatorError(
            f"could not factory-configure the new emulated EEPROM for {emu.ppr} ppr "
            f"({' '.join(str(exc).split())}): is {emu.elf} the rig firmware? "
            "(emu://?factory=0 or `rig emulator --no-factory` leave it blank)"
        ) from exc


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
        options = self.from_url(url)
        configure = options.pop("factory") and is_blank(options["eeprom"])
        emu = Emulator(**options)
        emu.start()
        try:
            if configure:
                factory_configure(emu)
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
