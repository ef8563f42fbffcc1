"""Launcher for the emulated rig: runs the firmware image in build/emulator/rig-emulator.

The harness (firmware/emulator/, `make emulator`) simulates the Uno with simavr, the two motor
plants, encoders, a GPIO probe and EEPROM, and bridges UART0 to a pty (:attr:`Emulator.port`).
It is driven over its stdin/stdout control channel: one command line, one JSON reply line;
trace events are JSON lines with an ``"ev"`` key (see firmware/emulator/README.md).

    with Emulator(ppr=20, speed=1.0) as emu:
        port = serial.Serial(emu.port, 115200)
        emu.inject("stall", motor="a")
        emu.wait_sim(0.5)
        print(emu.status()["motors"]["a"]["hz"])
"""

from __future__ import annotations

import collections
import json
import os
import queue
import subprocess
import threading
import time
import weakref
from pathlib import Path
from typing import Any, Iterator

import serial

from spinrig.host.base.errors import EmulatorError, EmulatorNotBuilt, EmulatorRefused

ROOT = Path(__file__).resolve().parents[2]
ELF_RELATIVE = Path(".pio/build/uno/firmware.elf")
BIN_RELATIVE = Path("build/emulator/rig-emulator")
BOOTLOADER_RELATIVE = Path("build/emulator/optiboot_atmega328.hex")
HANDLER_PACKAGE = "spinrig.host.emulator"

# keyword -> harness option; a (a, b) pair sets the two motors separately
PLANT_OPTIONS = {
    "no_load_hz": "--no-load-hz",
    "tau": "--tau",
    "deadband": "--deadband",
    "coast_tau": "--coast-tau",
    "brake_tau": "--brake-tau",
    "ball": "--ball",
}
MOTORS = ("a", "b", "both")
# --wiring: the builder's mistakes the emulated hardware can have (firmware/emulator/wiring.c)
WIRING_FAULTS = (
    "enable_jumper_a",
    "enable_jumper_b",
    "reversed_a",
    "reversed_b",
    "dead_encoder_a",
    "dead_encoder_b",
    "noisy_encoder_a",
    "noisy_encoder_b",
    "encoders_swapped",
    "no_supply",
    "valve_unheard",
)
DEFAULT_PPR = 20  # the harness's encoders, and the firmware's enc_ppr default


EEPROM_MAGIC = b"spinrig eeprom1\n"  # firmware/emulator/rig_defaults.h RIG_EEPROM_MAGIC
EEPROM_SIZE = 1024
ELF_MAGIC = b"\x7fELF"
EM_AVR = 83  # e_machine of an AVR image


def check_eeprom_file(path: Path) -> None:
    """Refuse an EEPROM file the harness must not overwrite: a symbolic link, a folder, a missing
    folder (none is created) or a file that is not an emulated EEPROM image. A missing file is a
    new, blank chip."""
    if path.is_symlink():
        raise EmulatorRefused(f"EEPROM file {path} is a symbolic link (never replaced): give the file itself")
    if path.is_dir():
        raise EmulatorRefused(f"EEPROM file {path} is a folder: give a file in it, e.g. {path / 'eeprom.bin'}")
    if not path.exists():
        if not path.parent.is_dir():
            raise EmulatorRefused(f"EEPROM file {path}: the folder {path.parent} does not exist (none is created)")
        return
    if not path.is_file():
        raise EmulatorRefused(f"EEPROM file {path} is not a regular file")
    with open(path, "rb") as handle:
        head = handle.read(len(EEPROM_MAGIC))
    if head != EEPROM_MAGIC or path.stat().st_size > len(EEPROM_MAGIC) + EEPROM_SIZE:
        raise EmulatorRefused(
            f"{path} is not an emulated EEPROM image (it was left untouched): choose another file for eeprom="
        )


def adopt_legacy_image(path: Path) -> None:
    """A default-cache image from before the header (exactly 1 KiB, raw) gets the header."""
    if not path.is_symlink() and path.is_file() and path.stat().st_size == EEPROM_SIZE:
        image = path.read_bytes()
        temporary = path.with_name(path.name + f".tmp.{os.getpid()}")
        temporary.write_bytes(EEPROM_MAGIC + image)
        os.replace(temporary, path)


def check_avr_elf(path: Path) -> None:
    """Refuse a firmware image that is not an AVR ELF file (one line, exit 2)."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(20)
    except OSError as exc:
        raise EmulatorRefused(f"firmware image {path}: {exc.strerror}") from None
    machine = int.from_bytes(head[18:20], "little") if len(head) == 20 else None
    if head[:4] != ELF_MAGIC or machine != EM_AVR:
        kind = "an ELF file for another processor" if head[:4] == ELF_MAGIC else "not an ELF file"
        raise EmulatorRefused(f"firmware image {path} is {kind}: give the rig firmware (.pio/build/uno/firmware.elf)")


def repo_root() -> Path:
    """The checkout this package runs from (editable install), else the working directory."""
    return ROOT if (ROOT / "Makefile").is_file() else Path.cwd()


def default_elf() -> Path:
    return Path(os.environ.get("RIG_EMULATOR_ELF") or repo_root() / ELF_RELATIVE)


def default_binary() -> Path:
    return Path(os.environ.get("RIG_EMULATOR_BIN") or repo_root() / BIN_RELATIVE)


def default_bootloader() -> Path:
    """The Uno's optiboot, built by `make emulator` (firmware/emulator/emulator.mk)."""
    return repo_root() / BOOTLOADER_RELATIVE


def default_eeprom_path(ppr: int = DEFAULT_PPR, wiring: tuple[str, ...] = ()) -> Path:
    """Where `emu://` keeps the EEPROM of the emulated rig with `ppr` encoder pulses per turn
    between runs (XDG cache dir): one file per encoder fitting and wiring, since each is a rig
    of its own (emu-eeprom.bin for the default 20 ppr, emu-eeprom-ppr0.bin without encoders,
    emu-eeprom-reversed_a.bin for a rig with motor A's leads the other way round, ...)."""
    from spinrig.host.base.folders import cache_dir

    parts = ([] if ppr == DEFAULT_PPR else [f"ppr{ppr}"]) + sorted(set(wiring))
    return cache_dir() / ("-".join(["emu-eeprom", *parts]) + ".bin")


def register() -> None:
    """Make `serial.serial_for_url("emu://...")` find host/emulator/protocol_emu.py (idempotent)."""
    if HANDLER_PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(HANDLER_PACKAGE)


def check_wiring(faults) -> tuple[str, ...]:
    """The wiring faults as a tuple, ValueError naming an unknown one and the valid ones."""
    faults = tuple(faults or ())
    for fault in faults:
        if fault not in WIRING_FAULTS:
            raise ValueError(f"unknown wiring fault {fault!r}; valid: {', '.join(WIRING_FAULTS)}")
    return faults


def _format_value(value: Any) -> str:
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise ValueError(f"expected one value or an (a, b) pair, got {value!r}")
        return ",".join(_format_value(v) for v in value)
    return repr(float(value)) if isinstance(value, float) else str(value)


def _byte_ranges(values: list[int]) -> str:
    """[1, 2, 3, 7] -> "1-3,7" (the harness's exclude list syntax)."""
    runs: list[list[int]] = []
    for v in values:
        if runs and v == runs[-1][1] + 1:
            runs[-1][1] = v
        else:
            runs.append([v, v])
    return ",".join(f"{lo}-{hi}" if hi > lo else str(lo) for lo, hi in runs)


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


class Emulator:
    """One running harness. Use as a context manager, or call start() and stop()."""

    def __init__(
        self,
        elf: str | os.PathLike | None = None,
        *,
        eeprom: str | os.PathLike | None = None,
        ppr: int = DEFAULT_PPR,
        speed: float = 1.0,
        seed: int | None = None,
        binary: str | os.PathLike | None = None,
        trace: bool = False,
        bootloader: str | os.PathLike | None = None,
        wiring: tuple[str, ...] | list[str] = (),
        **plant: Any,
    ):
        unknown = sorted(set(plant) - set(PLANT_OPTIONS))
        if unknown:
            raise ValueError(f"unknown plant option {unknown[0]!r}; valid: {', '.join(PLANT_OPTIONS)}")
        self.elf = Path(elf) if elf is not None else default_elf()
        self.binary = Path(binary) if binary is not None else default_binary()
        self.eeprom = Path(eeprom) if eeprom is not None else None
        self.bootloader = Path(bootloader) if bootloader is not None else None
        self.ppr = int(ppr)
        self.speed = float(speed)
        self.seed = seed
        self.plant = dict(plant)
        self.wiring = check_wiring(wiring)
        self.info: dict[str, Any] = {}
        self.events: queue.Queue[dict] = queue.Queue()
        self._trace_at_start = trace
        self._proc: subprocess.Popen | None = None
        self._replies: queue.Queue[dict | None] = queue.Queue()
        self._stderr: collections.deque[str] = collections.deque(maxlen=40)
        self._lock = threading.Lock()
        self._threads: list[threading.Thread] = []
        self._finalizer = None

    # ---- lifecycle ----

    def command_line(self) -> list[str]:
        args = [str(self.binary), "--elf", str(self.elf), "--ppr", str(self.ppr), "--speed", _format_value(self.speed)]
        if self.eeprom is not None:
            args += ["--eeprom", str(self.eeprom)]
        if self.seed is not None:
            args += ["--seed", str(int(self.seed))]
        for key, value in self.plant.items():
            args += [PLANT_OPTIONS[key], _format_value(value)]
        if self._trace_at_start:
            args.append("--trace")
        if self.bootloader is not None:
            args += ["--bootloader", str(self.bootloader)]
        if self.wiring:
            args += ["--wiring", ",".join(self.wiring)]
        return args

    def start(self, timeout: float = 30.0) -> "Emulator":
        if self._proc is not None:
            raise EmulatorError("emulator already started")
        if not self.binary.is_file():
            raise EmulatorNotBuilt(f"emulator not built: run `make emulator` ({self.binary} is missing)")
        if not self.elf.is_file():
            raise EmulatorNotBuilt(f"firmware image not built: run `make firmware` ({self.elf} is missing)")
        if self.bootloader is not None and not self.bootloader.is_file():
            raise EmulatorNotBuilt(f"bootloader not built: run `make emulator` ({self.bootloader} is missing)")
        check_avr_elf(self.elf)
        if self.eeprom is not None:
            if self.eeprom.parent == default_eeprom_path().parent:  # the emulator's own cache folder
                self.eeprom.parent.mkdir(parents=True, exist_ok=True)
                adopt_legacy_image(self.eeprom)
            check_eeprom_file(self.eeprom)
        self._proc = subprocess.Popen(
            self.command_line(),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            bufsize=1,
            close_fds=True,
            # its own session: the terminal's Ctrl-C goes to `rig`, which stops the motors over
            # the link and then ends the emulator, instead of killing the rig under it
            start_new_session=os.name == "posix",
        )
        self._finalizer = weakref.finalize(self, _kill, self._proc)
        for target in (self._read_stdout, self._read_stderr):
            thread = threading.Thread(target=target, daemon=True, name=f"emulator-{target.__name__}")
            thread.start()
            self._threads.append(thread)
        try:
            banner = self._next_reply(timeout)
        except EmulatorError:
            banner = None
        if banner is None or "pty" not in banner:
            _kill(self._proc)
            self._join()
            self._finalizer.detach()
            raise EmulatorError(f"emulator did not start: {self._stderr_text() or 'no output'}")
        self.info = banner
        return self

    def stop(self, timeout: float = 5.0) -> int | None:
        """Quit (the harness saves the EEPROM), killing it if it does not exit in time."""
        proc = self._proc
        if proc is None:
            return None
        if proc.poll() is None:
            # another thread may be blocked in a long wait: then SIGTERM (which also saves)
            if self._lock.acquire(timeout=timeout):
                try:
                    proc.stdin.write("quit\n")
                    proc.stdin.flush()
                except (OSError, ValueError):
                    pass
                finally:
                    self._lock.release()
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                proc.terminate()
                try:
                    proc.wait(timeout=2)
                except subprocess.TimeoutExpired:
                    _kill(proc)
        self._join()  # the readers end at EOF once the harness is gone: close after them
        for stream in (proc.stdin, proc.stdout, proc.stderr):
            try:
                stream.close()
            except (OSError, ValueError):
                pass
        if self._finalizer is not None:
            self._finalizer.detach()
        return proc.returncode

    def __enter__(self) -> "Emulator":
        return self if self._proc is not None else self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def __repr__(self) -> str:
        return f"Emulator(elf={str(self.elf)!r}, port={self.info.get('pty')!r}, running={self.running})"

    @property
    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc else None

    @property
    def returncode(self) -> int | None:
        return self._proc.poll() if self._proc else None

    @property
    def port(self) -> str:
        """The pty the AVR's UART0 is bridged to (a new one after `clear unplug`)."""
        if not self.info:
            raise EmulatorError("emulator not started")
        return self.info["pty"]

    # ---- control channel ----

    def command(self, line: str, timeout: float | None = 30.0) -> dict:
        """Send one command line; return its JSON reply, raising EmulatorError if refused."""
        with self._lock:
            proc = self._proc
            if proc is None or proc.poll() is not None:
                raise EmulatorError(f"emulator not running: {self._stderr_text() or 'it has exited'}")
            try:
                proc.stdin.write(line.strip() + "\n")
                proc.stdin.flush()
            except (BrokenPipeError, OSError, ValueError) as exc:
                raise EmulatorError(f"emulator went away: {exc}") from exc
            reply = self._next_reply(timeout)
        if reply is None:
            raise EmulatorError(f"no reply to {line.split()[0]!r}: {self._stderr_text() or 'emulator exited'}")
        if not reply.get("ok"):
            raise EmulatorError(f"{line.split()[0]}: {reply.get('error', reply)}")
        return reply

    def status(self) -> dict:
        return self.command("status")

    def reset(self, flush: bool = False) -> dict:
        """DTR-style external reset (MCUSR gets EXTRF); flush=True also discards what the AVR
        sent that the host has not read yet, as opening a real port does."""
        return self.command("reset flush" if flush else "reset")

    def inject(self, what: str, **args: Any) -> dict:
        """Fault injection: encoder/stall (motor="a"|"b"|"both"), sag (factor=0..1),
        noise (count=N, exclude=[bytes]), unplug."""
        return self.command(" ".join(["inject", what, *self._fault_args(what, args)]))

    def clear(self, what: str, motor: str | None = None) -> dict:
        """Undo an injection: encoder/stall [motor], sag, noise, unplug (a new pty), all."""
        words = ["clear", what] + ([self._motor(motor)] if motor is not None else [])
        reply = self.command(" ".join(words))
        if reply.get("pty"):
            self.info["pty"] = reply["pty"]
        return reply

    def hand(self, motor: str, turns: float, seconds: float) -> dict:
        """The operator turns half-sphere `motor` ("a"|"b") by hand: `turns` revolutions (signed)
        in `seconds` of simulated time, then holds it still and lets go."""
        return self.command(f"hand {self._motor(motor)} {float(turns)!r} {float(seconds)!r}")

    def wait_sim(self, seconds: float) -> dict:
        """Block until `seconds` of simulated time have passed; the reply holds the time `t`."""
        return self.command(f"wait {float(seconds)!r}", timeout=self._wait_timeout(seconds))

    def wait_until(self, t: float) -> dict:
        """Block until the simulated time reaches `t` seconds (since power-on)."""
        ahead = max(0.0, t - self.status()["t"])
        return self.command(f"until {float(t)!r}", timeout=self._wait_timeout(ahead))

    def trace(self, on: bool = True) -> dict:
        """Stream trace events (duty, gpio, rx/tx bursts, reset, pty) into :attr:`events`."""
        return self.command("trace on" if on else "trace off")

    def ping(self) -> float:
        """The simulated time now; its reply also means every earlier event has been queued."""
        return self.command("ping")["t"]

    def iter_events(self, timeout: float = 0.0) -> Iterator[dict]:
        """Queued trace events, then whatever arrives until `timeout` s pass without one."""
        while True:
            try:
                yield self.events.get(timeout=timeout) if timeout > 0 else self.events.get_nowait()
            except queue.Empty:
                return

    def drain_events(self) -> list[dict]:
        """Every trace event emitted so far (events are written before later replies)."""
        self.ping()
        return list(self.iter_events())

    def eeprom_read(self, addr: int, count: int) -> bytes:
        return bytes.fromhex(self.command(f"eeprom read {int(addr)} {int(count)}")["hex"])

    def eeprom_write(self, addr: int, data: bytes) -> dict:
        return self.command(f"eeprom write {int(addr)} {bytes(data).hex()}")

    def eeprom_save(self) -> dict:
        return self.command("eeprom save")

    # ---- internals ----

    def _wait_timeout(self, sim_seconds: float) -> float:
        return 30.0 + 5.0 * float(sim_seconds) / max(self.speed, 0.2)

    @staticmethod
    def _motor(motor: str) -> str:
        if motor not in MOTORS:
            raise ValueError(f"motor must be one of {', '.join(MOTORS)}, got {motor!r}")
        return motor

    def _fault_args(self, what: str, args: dict) -> list[str]:
        def take(*allowed: str, required: tuple[str, ...] = ()) -> dict:
            extra = sorted(set(args) - set(allowed))
            if extra:
                raise ValueError(f"inject {what}: unknown argument {extra[0]!r}; valid: {', '.join(allowed) or 'none'}")
            missing = [name for name in required if name not in args]
            if missing:
                raise ValueError(f"inject {what}: {missing[0]}= is required")
            return args

        if what in ("encoder", "stall"):
            return [self._motor(take("motor").get("motor", "both"))]
        if what == "sag":
            return [repr(float(take("factor", required=("factor",))["factor"]))]
        if what == "noise":
            got = take("count", "exclude", required=("count",))
            words = [str(int(got["count"]))]
            exclude = sorted({int(b) for b in got.get("exclude") or ()})
            if exclude:
                words += ["exclude", _byte_ranges(exclude)]
            return words
        if what == "unplug":
            take()
            return []
        raise ValueError(f"unknown fault {what!r}; valid: encoder, stall, sag, noise, unplug")

    def _next_reply(self, timeout: float | None) -> dict | None:
        try:
            return self._replies.get(timeout=timeout)
        except queue.Empty:
            raise EmulatorError(f"emulator did not answer within {timeout:.0f} s") from None

    def _read_stdout(self) -> None:
        for line in self._lines(self._proc.stdout):
            try:
                message = json.loads(line)
            except json.JSONDecodeError:
                self._stderr.append(f"(stdout) {line.rstrip()}")
                continue
            (self.events if "ev" in message else self._replies).put(message)
        self._replies.put(None)

    def _read_stderr(self) -> None:
        for line in self._lines(self._proc.stderr):
            self._stderr.append(line.rstrip())

    @staticmethod
    def _lines(stream) -> Iterator[str]:
        """The stream's lines until EOF, or until stop() closed it (a harness that did not exit)."""
        try:
            yield from stream
        except (OSError, ValueError):
            return

    def _stderr_text(self) -> str:
        deadline = time.monotonic() + 0.5
        while (
            self._proc and self._proc.poll() is not None and self._threads[1].is_alive() and time.monotonic() < deadline
        ):
            time.sleep(0.01)
        return " | ".join(line for line in self._stderr if line)

    def _join(self) -> None:
        for thread in self._threads:
            thread.join(timeout=2)
