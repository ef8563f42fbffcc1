"""The real firmware behind the Uno's bootloader (optiboot 4.4, built from arduino-core-avr's
source by `make emulator`), as it runs on a board flashed over USB: the reset cause the
bootloader hides, the LED it blinks, and the time it holds the board after a reset."""

import pytest
import serial

from spinrig import protocol as P
from spinrig.host.device.client import Client
from spinrig.host.emulator.harness import Emulator, default_bootloader

pytestmark = pytest.mark.emulator

LED_START_FLASHES = 3  # optiboot's build flag (firmware/emulator/emulator.mk)


@pytest.fixture(scope="module")
def booted():
    if not default_bootloader().is_file():
        pytest.fail(f"{default_bootloader()} is missing: run `make emulator`")
    with Emulator(ppr=20, speed=1.0, bootloader=default_bootloader()) as emu:
        with serial.Serial(emu.port, P.BAUD, timeout=0.05) as port, Client(port) as client:
            yield emu, client, client.connect()


def test_behind_the_stock_bootloader_the_reset_cause_is_unknown_not_guessed(booted):
    emu, client, hello = booted
    assert emu.status()["resets"]["power_on"] == 1
    assert hello.reset_cause == [], "optiboot 4.4 cleared MCUSR and hands nothing over in r2"
    boots = hello.boot_count
    emu.reset()
    emu.wait_sim(2.0)
    again = client.hello()
    assert again.boot_count == boots + 1
    assert again.reset_cause == []


def test_after_an_external_reset_the_bootloader_blinks_d13_then_starts_the_firmware(booted):
    emu, client, _ = booted
    led_pulses = emu.status()["gpio"]["13"]["pulses"]
    emu.trace(True)
    try:
        emu.drain_events()
        emu.reset()
        emu.wait_sim(2.0)
        resets = [e for e in emu.drain_events() if e.get("ev") == "reset"]
    finally:
        emu.trace(False)
    assert [e["cause"] for e in resets] == ["external", "watchdog"]
    t_reset, t_firmware = resets[0]["t"], resets[1]["t"]
    # optiboot blinks (3 x 125 ms), then waits for avrdude until its 1 s watchdog fires: a real
    # Uno answers about 1.4 s after every DTR reset, i.e. after every open of its port
    assert 1.0 < t_firmware - t_reset <= 1.5
    after = emu.status()
    led = after["gpio"]["13"]
    assert led["pulses"] == led_pulses + LED_START_FLASHES, "why the valve is never on D13"
    assert all(t_reset <= t <= t_firmware for t, _ in led["edges"][-2 * LED_START_FLASHES :])
    assert client.hello().protocol == P.PROTOCOL_VERSION
    assert after["uart"]["autoresets"] == 0, "protocol frames never look like avrdude's GET_SYNC"


def test_a_host_that_opens_the_port_right_after_the_reset_gets_its_hello(booted):
    """As on a real Uno, where opening the port is the reset: the host's first requests reach
    the bootloader (which gives up on them and starts the firmware), the client retries."""
    emu, client, _ = booted
    boots = client.boots
    emu.reset()
    hello = client.connect(timeout=6.0)
    assert hello.protocol == P.PROTOCOL_VERSION and client.boots == boots + 1
    assert emu.status()["uart"]["autoresets"] == 0
