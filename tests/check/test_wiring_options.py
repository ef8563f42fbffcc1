"""The wiring faults as options: the harness's --wiring, Emulator(wiring=), emu://?wiring=; unknown names refused in one line."""

import subprocess
import sys

import pytest
from check_support import rig_env

from spinrig.host.emulator.harness import WIRING_FAULTS, Emulator, default_binary, default_eeprom_path
from spinrig.host.emulator.protocol_emu import parse_url


def test_the_harness_refuses_an_unknown_fault_in_one_line_naming_the_valid_ones(firmware_elf):
    if not default_binary().is_file():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")
    done = subprocess.run(
        [default_binary(), "--elf", firmware_elf, "--wiring", "reversed_a,jumper"], capture_output=True, text=True
    )
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1
    assert "unknown fault 'jumper'" in done.stderr and all(name in done.stderr for name in WIRING_FAULTS)


@pytest.mark.emulator
def test_the_harness_reports_its_wiring_in_the_banner_and_in_status(firmware_elf):
    with Emulator(firmware_elf, wiring=("reversed_b", "valve_unheard"), speed=0) as emu:
        assert emu.info["wiring"] == ["reversed_b", "valve_unheard"]
        status = emu.status()
        emu.clear("all")  # wiring is hardware: clearing the injected faults leaves it
        assert emu.status()["wiring"] == status["wiring"] == ["reversed_b", "valve_unheard"]
        assert status["valve"]["listening"] is False


def test_an_unknown_fault_is_a_value_error_in_python_and_in_the_url():
    with pytest.raises(ValueError, match="unknown wiring fault 'nope'"):
        Emulator(wiring=("nope",))
    with pytest.raises(ValueError, match="comma-separated wiring faults: enable_jumper_a"):
        parse_url("emu://?wiring=enable_jumper_a,nope")


def test_each_wiring_keeps_its_own_emulated_eeprom():
    options = parse_url("emu://?wiring=reversed_a,enable_jumper_b")
    assert options["wiring"] == ("reversed_a", "enable_jumper_b")
    assert options["eeprom"] == default_eeprom_path(20, ("reversed_a", "enable_jumper_b"))
    assert options["eeprom"].name == "emu-eeprom-enable_jumper_b-reversed_a.bin"
    assert parse_url("emu://")["eeprom"].name == "emu-eeprom.bin"


def test_rig_refuses_an_unknown_fault_in_the_port_url_with_exit_2(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "spinrig.host.cli", "--port", "emu://?wiring=reversed_c", "check"],
        capture_output=True,
        text=True,
        env=rig_env(tmp_path),
    )
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and "wiring='reversed_c' is invalid" in lines[0] and "Traceback" not in done.stderr
