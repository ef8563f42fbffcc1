"""The real firmware's serial link and EEPROM in the emulated rig: config persistence, CRC
fallback, line noise, reset cause and boot counter."""

import contextlib

import pytest
import serial

from spinrig import protocol as P
from spinrig.host.device.client import Client
from spinrig.host.emulator.harness import EEPROM_MAGIC, Emulator

pytestmark = pytest.mark.emulator

CONFIG_IMAGE = 16  # EEPROM address of the config image (firmware/include/fw_defaults.h)


def kp_address():
    """Where kp's two bytes sit: after 'S', 'R', version, count; keys in spec order."""
    index = [key.id for key in P.CONFIG.values()].index(P.config_key("kp").id)
    return CONFIG_IMAGE + 4 + 2 * index


def reboot(rig):
    rig.drain()
    boots = rig.client.boots
    rig.emu.reset()
    assert rig.wait_event("BOOT", 1.0) is not None
    assert rig.client.boots == boots + 1
    return rig.client.hello()


def test_config_saved_survives_a_reset(rig):
    rig.client.config_set("kp", 95)
    rig.client.config_set("lease_ms", 1500)
    assert rig.client.config_save() > 0
    hello = reboot(rig)
    assert hello.reset_cause == ["EXTERNAL"]
    assert rig.client.config_get("kp") == 95
    assert rig.client.config_get("lease_ms") == 1500
    assert "CONFIG_DEFAULTS" not in rig.client.status().flags
    rig.client.config_reset()
    rig.client.config_save()


@contextlib.contextmanager
def powered_on(eeprom):
    """A rig switched on with the EEPROM kept in a file (saved when it is switched off)."""
    with Emulator(eeprom=eeprom, ppr=20, speed=1.0) as emu:
        with serial.Serial(emu.port, P.BAUD, timeout=0.05) as port, Client(port) as client:
            yield client, client.connect()


def test_config_with_a_bad_crc_in_the_eeprom_file_is_replaced_by_defaults(tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    with powered_on(eeprom) as (client, _):
        client.config_set("kp", 95)
        client.config_save()
    image = bytearray(eeprom.read_bytes())
    image[len(EEPROM_MAGIC) + kp_address()] ^= 0x01  # the file is the image header, then the chip
    eeprom.write_bytes(bytes(image))
    with powered_on(eeprom) as (client, hello):
        assert "CONFIG_DEFAULTS" in client.status().flags
        assert client.config_get("kp") == P.config_key("kp").default
        assert hello.config_status == "BAD_CRC"


def test_line_noise_never_breaks_the_next_exchange(rig):
    before = rig.client.counters()
    rig.emu.inject("noise", count=3000, exclude=[P.ESTOP_BYTE])
    rig.emu.wait_sim(0.4)  # 3000 bytes take 0.26 s on the wire
    assert rig.client.hello().protocol == P.PROTOCOL_VERSION
    rig.client.spin(4.0)
    assert rig.client.status().state == "SPINUP"
    after = rig.client.counters()
    assert after["frames_ok"] > before["frames_ok"]


def test_the_firmware_reads_a_saturated_line_in_time_while_it_saves_spins_and_reports(rig):
    """Every byte read before the next one is complete on the wire (rx_late 0): on the chip's
    two-byte receive buffer nothing could overrun, even with an EEPROM save, a spin-up and
    telemetry at its fastest rate running."""
    late = rig.emu.status()["uart"]["rx_late"]
    rig.client.tel_rate(0.02)
    rig.emu.inject("noise", count=2000, exclude=[P.ESTOP_BYTE])
    rig.client.config_set("kp", 95)
    assert rig.client.config_save() > 0
    rig.emu.wait_sim(0.2)
    rig.client.spin(10.0)
    rig.emu.inject("noise", count=2000, exclude=[P.ESTOP_BYTE])
    rig.emu.wait_sim(0.4)
    uart = rig.emu.status()["uart"]
    assert uart["noise_pending"] == 0 and uart["rx_late"] == late
    assert rig.client.counters()["rx_dropped"] == 0
    rig.client.stop()
    rig.emu.wait_sim(0.5)  # STOP ramps the duty down through the slew limit
    rig.client.config_reset()
    rig.client.config_save()


def test_reset_cause_and_boot_counter(rig, tmp_path):
    first = rig.client.hello().boot_count
    hello = reboot(rig)
    assert hello.boot_count == first + 1 and hello.reset_cause == ["EXTERNAL"]
    eeprom = tmp_path / "eeprom.bin"
    for expected in (1, 2):  # power-on resets of a rig whose EEPROM persists in a file
        with powered_on(eeprom) as (_, hello):
            assert hello.boot_count == expected
            assert hello.reset_cause == ["POWER_ON"]
