"""`rig flash` (build + upload with PlatformIO, then check HELLO) and `rig emulator` (the emulated rig)."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import click

import spinrig.host.device.ports as portlib
from spinrig.host.base.errors import BadInput, Unreachable
from spinrig.host.cli.main import json_option, pass_options
from spinrig.host.cli.output import emit_json
from spinrig.host.cli.params import PORT, FiniteRange
from spinrig.protocol import CONFIG

UPLOAD_ENV = "uno"
FAILURE_TAIL_LINES = 3

ENC_PPR = CONFIG["enc_ppr"]  # `rig emulator --ppr`: the config key's range and default


def find_project(given=None):
    """The checkout holding platformio.ini: --project-dir, this package's checkout, or the cwd."""
    candidates = [Path(given)] if given else [Path(__file__).resolve().parents[2], Path.cwd()]
    for candidate in candidates:
        if (candidate / "platformio.ini").is_file():
            return candidate
    where = given or "this installation or the current directory"
    raise BadInput(f"no platformio.ini in {where}: run `rig flash` inside a spinrig checkout, or give --project-dir")


def pio_command():
    """PlatformIO next to this Python (the project's .venv) or on PATH."""
    beside = Path(sys.executable).with_name("pio")
    if beside.exists():
        return str(beside)
    found = shutil.which("pio") or shutil.which("platformio")
    if not found:
        raise BadInput("PlatformIO not found: `make setup` installs it into .venv")
    return found


def pio_environment(project):
    """The Makefile's PlatformIO settings: project-local core dir, no upgrade check, no telemetry."""
    env = dict(os.environ)
    core = project / ".pio-core"
    if core.is_dir():
        env.setdefault("PLATFORMIO_CORE_DIR", str(core))
    env.setdefault("PLATFORMIO_DISABLE_UPGRADE_CHECK", "true")
    env.setdefault("PLATFORMIO_SETTING_ENABLE_TELEMETRY", "No")
    return env


def upload_port(given):
    """A real serial device to upload to; URLs and missing devices fail before anything is built."""
    port = portlib.resolve(given)
    if port.startswith("emu://"):
        raise BadInput("emu:// runs the built image directly: `make firmware` rebuilds it, nothing to flash")
    if "://" in port:
        raise BadInput(f"{port}: avrdude uploads over a serial device (e.g. /dev/ttyACM0), not a URL")
    if not os.path.exists(port):
        raise Unreachable(f"no device at {port}: plug the Uno in, or choose another port (`rig ports`)")
    return port


# avrdude's lines that say why an upload failed; its complaints about the modem lines of a pty
# (which has none) are noise
AVRDUDE_PROBLEM = re.compile(r"avrdude.*(error|not in sync|not responding|can't|cannot|failed|mismatch)", re.IGNORECASE)
AVRDUDE_NOISE = re.compile(r'ioctl\("TIOCM')
NO_BOOTLOADER = re.compile(r"not in sync|not responding", re.IGNORECASE)


def upload_problem(output):
    """The line of PlatformIO's output that says why the upload failed, and what to do."""
    lines = [line.strip() for line in output.splitlines() if line.strip()]
    problems = [line for line in lines if AVRDUDE_PROBLEM.search(line) and not AVRDUDE_NOISE.search(line)]
    if not problems:  # not avrdude's: the build, or PlatformIO itself
        return " | ".join(lines[-FAILURE_TAIL_LINES:]), "check the build (`make firmware`), the port and the cable"
    unsynced = [line for line in problems if NO_BOOTLOADER.search(line)]
    if unsynced:  # avrdude then also says it could not open the programmer: the cause is this
        return unsynced[-1], (
            "no bootloader answered after the reset: flash an Uno that has its bootloader, "
            "or start the emulated rig with `rig emulator --bootloader`"
        )
    return problems[-1], "check the port and cable"


def run_pio(project, args, quiet):
    """Run PlatformIO; its output goes to stderr (or nowhere with --json); one line on failure."""
    process = subprocess.run(
        [pio_command(), "run", "-d", str(project), "-e", UPLOAD_ENV, *args],
        env=pio_environment(project),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    if not quiet:
        sys.stderr.write(process.stdout)
    if process.returncode != 0:
        problem, fix = upload_problem(process.stdout)
        raise Unreachable(
            f"`pio run {' '.join(args)}` failed ({problem or f'exit {process.returncode}'}): "
            f"{fix}; -v shows PlatformIO's output"
        )


@click.command()
@click.option(
    "--port",
    "flash_port",
    type=PORT,
    help="Upload to this device (default: the global --port, else the single Uno found).",
)
@click.option("--project-dir", type=click.Path(file_okay=False), help="The spinrig checkout (platformio.ini).")
@json_option
@pass_options
def flash(options, flash_port, project_dir):
    """Build the firmware if needed, upload it with PlatformIO, then check HELLO's versions.

    \b
    Examples:
      rig flash
      rig flash --port /dev/ttyACM0
      RIG_PORT=/dev/ttyUSB0 rig flash
    """
    port = upload_port(flash_port or options.port)
    project = find_project(project_dir)
    quiet = options.json or not options.verbose
    if not options.json:
        click.echo(f"building and uploading to {port} ...", err=True)
    run_pio(project, ["-t", "upload", "--upload-port", port], quiet)
    from spinrig.host.cli.main import rig_connection
    from spinrig.host.cli.versions import compatibility

    with rig_connection(port, baud=options.baud, verbose=options.verbose) as rig:
        hello = rig.hello
    if options.json:
        emit_json(
            {
                "port": port,
                "firmware": hello.firmware_text,
                "protocol": hello.protocol_text,
                "schema_hash": hello.schema_hash,
                "compatibility": compatibility(hello),
            }
        )
    else:
        click.echo(
            f"flashed {port}: firmware {hello.firmware_text}, protocol {hello.protocol_text} "
            f"(schema 0x{hello.schema_hash:04X}): {compatibility(hello)}"
        )


@click.command()
@click.option(
    "--ppr",
    type=click.IntRange(ENC_PPR.min, ENC_PPR.max),
    default=ENC_PPR.default,
    show_default=True,
    help="Encoder pulses per revolution; 0 = no encoders (open loop).",
)
@click.option(
    "--eeprom",
    type=click.Path(dir_okay=False),
    help="EEPROM file (default: the one `--port emu://` uses for this --ppr; 'none' = blank, not kept).",
)
@click.option(
    "--speed",
    type=FiniteRange(0, 1000),
    default=1.0,
    show_default=True,
    help="Simulated time per real second; 0 = as fast as possible.",
)
@click.option("--elf", type=click.Path(dir_okay=False, exists=True), help="Firmware image (default: the built one).")
@click.option(
    "--bootloader",
    is_flag=True,
    help="Boot through the Uno's bootloader (optiboot): `rig flash --port PTY` then uploads to it.",
)
@click.option(
    "--factory/--no-factory",
    default=True,
    show_default=True,
    help="Configure a new EEPROM for the emulated encoders (enc_ppr), as the rig's builder would.",
)
@click.option(
    "--wiring",
    metavar="FAULT[,FAULT...]",
    help="Wiring mistakes of the emulated hardware for `rig check` to find, e.g. enable_jumper_a,reversed_b "
    "(firmware/emulator/README.md lists them).",
)
@json_option
@pass_options
def emulator(options, ppr, eeprom, speed, elf, bootloader, factory, wiring):
    """Run the emulated rig (the real firmware in simavr) in the foreground; print its pty.

    Another terminal then talks to it like to a real Uno. Ctrl-C (or typing quit) stops it
    (its EEPROM is kept). The EEPROM is the one `--port emu://` uses for this --ppr (one file
    per encoder fitting); a new one is first configured for the emulated encoders (enc_ppr =
    --ppr, saved). Lines typed here are emulator commands (firmware/emulator/README.md), each
    answered with one JSON line: provoke a fault and watch the other terminal meet it.

    \b
    Examples:
      rig emulator                      then: rig --port /dev/pts/N spin -10
      rig emulator --ppr 0              no encoders: open-loop spin
      rig --json emulator               {"pty": ...} on the first line
      rig emulator --bootloader         then: rig flash --port /dev/pts/N
      rig emulator --wiring reversed_a  then: rig --port /dev/pts/N check
    \b
    Commands to type while it runs:
      inject stall a                    lock motor A's shaft (also: inject encoder b)
      inject unplug                     pull the USB cable; `clear unplug` plugs it back
      inject sag 0.7                    the motor supply drops to 70 %
      clear all                         undo every injected fault
      status                            the emulated rig's state (JSON)
      help                              every command
    """
    from spinrig.host.device.connection import SignalGuard
    from spinrig.host.emulator.harness import (
        Emulator,
        EmulatorError,
        EmulatorRefused,
        check_wiring,
        default_bootloader,
        default_eeprom_path,
    )
    from spinrig.host.emulator.protocol_emu import factory_configure, is_blank

    try:
        faults = check_wiring(wiring.split(",") if wiring else ())
    except ValueError as exc:
        raise BadInput(f"rig emulator --wiring: {exc}") from exc
    if eeprom is None:
        eeprom = default_eeprom_path(ppr, faults)
    elif eeprom.lower() == "none":
        eeprom = None
    blank = is_blank(eeprom)
    try:
        emu = Emulator(
            elf,
            eeprom=eeprom,
            ppr=ppr,
            speed=speed,
            bootloader=default_bootloader() if bootloader else None,
            wiring=faults,
        ).start()
    except EmulatorRefused:
        raise  # bad input (exit 2), not an unreachable rig
    except EmulatorError as exc:
        raise Unreachable(" ".join(str(exc).split())) from exc
    if blank and factory:
        try:
            factory_configure(emu)
        except EmulatorError as exc:
            raise Unreachable(" ".join(str(exc).split())) from exc
        emu.reset(flush=True)  # the first host to open the pty meets a clean boot
    from spinrig.host.emulator.console import HINT, ControlConsole

    kept = str(eeprom) if eeprom else "not kept" + (f", configured for {ppr} ppr" if blank and factory else "")
    try:
        with SignalGuard():
            if options.json:
                emit_json(
                    {
                        "pty": emu.port,
                        "elf": str(emu.elf),
                        "eeprom": str(eeprom) if eeprom else None,
                        "ppr": ppr,
                        "speed": speed,
                        "bootloader": bootloader,
                    }
                )
            else:
                booting = ", through optiboot: `rig flash --port` uploads to it" if bootloader else ""
                click.echo(f"emulated rig on {emu.port} (firmware {emu.elf}, {ppr} ppr, EEPROM {kept}{booting})")
                click.echo(f"  try: rig --port {emu.port} status      Ctrl-C stops it", err=True)
                click.echo(f"  {HINT}", err=True)
            sys.stdout.flush()
            console = ControlConsole(emu, sys.stdin, as_json=options.json)
            while emu.running:
                if not console.poll(0.2):
                    raise KeyboardInterrupt  # `quit` typed: the same way out as Ctrl-C
            raise Unreachable(f"the emulator exited on its own (code {emu.returncode})")
    except KeyboardInterrupt:
        pass
    finally:
        emu.stop()
    if not options.json:
        click.echo("emulator stopped", err=True)
