"""spinrig.host.emulator.harness (Emulator launcher) and host/emulator/protocol_emu.py (the emu:// URL handler)."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial
from emulator_support import Probe

import spinrig.host.emulator.harness as launcher
from spinrig.host.emulator.harness import Emulator, EmulatorError, EmulatorNotBuilt

pytestmark = pytest.mark.emulator


def process_gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")


def test_missing_binary_names_the_make_target(tmp_path, probe_elf):
    with pytest.raises(EmulatorNotBuilt, match=r"emulator not built: run `make emulator`"):
        Emulator(probe_elf, binary=tmp_path / "rig-emulator").start()


def test_missing_firmware_names_the_make_target(tmp_path, harness):
    with pytest.raises(EmulatorNotBuilt, match=r"firmware image not built: run `make firmware`"):
        Emulator(tmp_path / "firmware.elf", binary=harness).start()
    assert issubclass(EmulatorNotBuilt, RuntimeError) and issubclass(EmulatorNotBuilt, EmulatorError)


def test_environment_overrides_the_default_paths(monkeypatch, tmp_path):
    monkeypatch.setenv("RIG_EMULATOR_BIN", str(tmp_path / "bin"))
    monkeypatch.setenv("RIG_EMULATOR_ELF", str(tmp_path / "fw.elf"))
    emu = Emulator()
    assert emu.binary == tmp_path / "bin" and emu.elf == tmp_path / "fw.elf"
    with pytest.raises(EmulatorNotBuilt, match="make emulator"):
        emu.start()


def test_defaults_resolve_inside_the_repository(monkeypatch):
    monkeypatch.delenv("RIG_EMULATOR_BIN", raising=False)
    monkeypatch.delenv("RIG_EMULATOR_ELF", raising=False)
    root = Path(launcher.__file__).resolve().parents[2]
    assert launcher.default_binary() == root / "build" / "emulator" / "rig-emulator"
    assert launcher.default_elf() == root / ".pio" / "build" / "uno" / "firmware.elf"


def test_default_eeprom_lives_in_the_user_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert launcher.default_eeprom_path() == tmp_path / "spinrig" / "emu-eeprom.bin"
    # one file per encoder fitting: each is a rig of its own, configured for its encoders
    assert launcher.default_eeprom_path(20) == tmp_path / "spinrig" / "emu-eeprom.bin"
    assert launcher.default_eeprom_path(0) == tmp_path / "spinrig" / "emu-eeprom-ppr0.bin"
    assert launcher.default_eeprom_path(12) == tmp_path / "spinrig" / "emu-eeprom-ppr12.bin"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert launcher.default_eeprom_path() == Path.home() / ".cache" / "spinrig" / "emu-eeprom.bin"


def test_arguments_are_checked_before_anything_runs(probe_elf, harness):
    with pytest.raises(ValueError, match="unknown plant option 'torque'"):
        Emulator(probe_elf, torque=3)
    emu = Emulator(probe_elf, binary=harness, speed=0)
    with pytest.raises(ValueError, match="motor must be one of"):
        emu.inject("stall", motor="c")
    with pytest.raises(ValueError, match="factor= is required"):
        emu.inject("sag")
    with pytest.raises(ValueError, match="unknown fault 'fire'"):
        emu.inject("fire")


def test_command_line_carries_every_option(probe_elf, harness, tmp_path):
    emu = Emulator(
        probe_elf,
        binary=harness,
        eeprom=tmp_path / "e.bin",
        ppr=0,
        speed=2.5,
        seed=7,
        no_load_hz=(20, 19),
        tau=0.3,
        deadband=0.05,
        ball=2.0,
        trace=True,
    )
    args = emu.command_line()
    for option, value in [
        ("--ppr", "0"),
        ("--speed", "2.5"),
        ("--seed", "7"),
        ("--no-load-hz", "20,19"),
        ("--tau", "0.3"),
        ("--deadband", "0.05"),
        ("--ball", "2.0"),
        ("--eeprom", str(tmp_path / "e.bin")),
    ]:
        assert args[args.index(option) + 1] == value
    assert "--trace" in args


def test_a_harness_refusal_becomes_an_emulator_error(probe_elf, harness):
    with pytest.raises(EmulatorError, match=r"--tau: expected a number above 0"):
        Emulator(probe_elf, binary=harness, tau=-1).start()


def test_context_manager_stops_the_harness(probe_elf, harness):
    with Emulator(probe_elf, binary=harness, speed=0) as emu:
        assert emu.running and emu.port.startswith("/dev/pts/")
        pid = emu.pid
    assert emu.returncode == 0 and process_gone(pid)
    assert emu.stop() == 0  # idempotent
    with pytest.raises(EmulatorError, match="not running"):
        emu.status()


def test_a_killed_parent_leaves_no_harness_behind(probe_elf, harness):
    script = (
        "import sys, time\n"
        "from spinrig.host.emulator.harness import Emulator\n"
        f"emu = Emulator({str(probe_elf)!r}, binary={str(harness)!r}, speed=1).start()\n"
        "print(emu.pid, flush=True)\n"
        "time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        child = int(parent.stdout.readline())
        assert not process_gone(child)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while not process_gone(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert process_gone(child)
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()


def test_register_is_idempotent():
    launcher.register()
    launcher.register()
    assert serial.protocol_handler_packages.count("spinrig.host.emulator") == 1


@pytest.fixture
def emu_url(probe_elf, harness, monkeypatch, tmp_path):
    monkeypatch.setenv("RIG_EMULATOR_BIN", str(harness))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    launcher.register()
    return f"emu://?elf={probe_elf}&speed=0&factory=0"  # the probe is not the rig firmware


def test_emu_url_opens_a_port_that_owns_its_emulator(emu_url, tmp_path):
    port = serial.serial_for_url(emu_url, baudrate=115200, timeout=5)
    try:
        emu = port.emulator
        assert emu.running and port.is_open
        # opening the port reset the AVR like the Uno's DTR auto-reset, without stale bytes
        assert port.readline() == b"probe boot mcusr=02\n"
        assert emu.status()["resets"]["external"] == 1
        port.write(b"x over emu\n")
        assert port.readline() == b"over emu\n"
    finally:
        port.close()
    assert not emu.running and emu.returncode == 0 and port.emulator is None
    image = (tmp_path / "cache" / "spinrig" / "emu-eeprom.bin").read_bytes()
    assert image.startswith(launcher.EEPROM_MAGIC) and len(image) == len(launcher.EEPROM_MAGIC) + 1024


def test_emu_url_default_eeprom_persists_between_ports(emu_url):
    first = Probe(serial.serial_for_url(emu_url, timeout=5))
    assert first.cmd("E 40 77") == "ok"
    first.close()
    second = Probe(serial.serial_for_url(emu_url, timeout=5))
    assert second.cmd("R 40") == "R 040=77"
    second.close()


def test_emu_url_options_reach_the_emulator(emu_url, tmp_path):
    image = tmp_path / "own.bin"
    port = serial.serial_for_url(f"{emu_url}&encoders=0&tau=0.5,0.6&eeprom={image}&ball=1.5", timeout=5)
    try:
        status = port.emulator.status()
        assert status["ppr"] == 0 and status["ball_k"] == 1.5 and status["eeprom"] == str(image)
        assert status["motors"]["b"]["params"]["tau_s"] == 0.6
    finally:
        port.close()
    assert image.stat().st_size == len(launcher.EEPROM_MAGIC) + 1024


def test_emu_url_default_eeprom_is_per_encoder_fitting():
    from spinrig.host.emulator.protocol_emu import parse_url

    assert parse_url("emu://")["eeprom"] == launcher.default_eeprom_path(20)
    assert parse_url("emu://?encoders=0")["eeprom"] == launcher.default_eeprom_path(0)
    assert parse_url("emu://?ppr=12&speed=2")["eeprom"] == launcher.default_eeprom_path(12)
    assert parse_url("emu://?encoders=0&eeprom=/tmp/mine.bin")["eeprom"] == "/tmp/mine.bin"
    assert parse_url("emu://")["factory"] is True and parse_url("emu://?factory=0")["factory"] is False


def test_emu_url_factory_step_on_an_image_that_is_no_rig_fails_cleanly(probe_elf, harness, monkeypatch, tmp_path):
    import spinrig.host.emulator.protocol_emu as protocol_emu

    monkeypatch.setenv("RIG_EMULATOR_BIN", str(harness))
    monkeypatch.setattr(protocol_emu, "FACTORY_HELLO_TIMEOUT_S", 0.5)
    launcher.register()
    image = tmp_path / "new.bin"
    with pytest.raises(EmulatorError, match="could not factory-configure the new emulated EEPROM for 20 ppr") as info:
        serial.serial_for_url(f"emu://?elf={probe_elf}&speed=0&eeprom={image}")
    assert "factory=0" in str(info.value) and "\n" not in str(info.value)
    assert not image.exists(), "still blank: no file, so the next open configures it"


@pytest.mark.parametrize(
    "url, fragment",
    [
        ("emu://?torque=3", "option 'torque' unknown; valid options: ppr, encoders, eeprom, speed"),
        ("emu://?ppr=many", "ppr='many' is invalid"),
        ("emu://?encoders=yes", "encoders='yes' is invalid"),
        ("emu://somewhere", "takes options only"),
    ],
)
def test_emu_url_errors_are_one_line_value_errors(emu_url, url, fragment):
    with pytest.raises(ValueError) as info:
        serial.serial_for_url(url)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_emu_url_without_a_build_names_the_make_target(monkeypatch, tmp_path):
    monkeypatch.setenv("RIG_EMULATOR_BIN", str(tmp_path / "none"))
    launcher.register()
    with pytest.raises(EmulatorNotBuilt, match="make emulator"):
        serial.serial_for_url("emu://?speed=0")


def test_events_arrive_on_the_queue(probe, rig):
    rig.trace(True)
    probe.cmd("x hi")
    rig.wait_sim(0.01)
    kinds = {e["ev"] for e in rig.drain_events()}
    assert {"rx", "tx"} <= kinds
    rig.trace(False)
    probe.cmd("x quiet")
    rig.wait_sim(0.01)
    assert rig.drain_events() == []
