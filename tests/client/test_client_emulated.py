"""The device client against the real firmware image in the emulated rig (versions, lease, E-stop)."""

import time
import warnings

import pytest
import serial

import spinrig.host.device.client as C
import spinrig.protocol as P
from spinrig.host.device.motion import motion_guard
from spinrig.host.emulator.harness import Emulator, default_binary

pytestmark = pytest.mark.emulator


@pytest.fixture
def rig_client(firmware_elf, tmp_path):
    if not default_binary().is_file():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")
    with Emulator(firmware_elf, eeprom=tmp_path / "eeprom.bin", speed=1.0) as emu:
        port = serial.Serial(emu.port, P.BAUD, timeout=0.05)
        client = C.Client(port)
        try:
            yield client
        finally:
            client.close()
            port.close()


def test_the_firmware_speaks_this_protocol_and_the_keepalive_holds_the_lease(rig_client):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no version or schema-hash warning
        hello = rig_client.connect(timeout=10)
    assert hello.protocol == P.PROTOCOL_VERSION and hello.schema_hash == P.SCHEMA_HASH
    lease_ms = P.config_key("lease_ms").min * 3
    assert rig_client.config_set("lease_ms", lease_ms) == lease_ms
    assert rig_client.start_keepalive() == pytest.approx(C.KEEPALIVE_FRACTION * lease_ms / 1000)
    states = rig_client.event_queue()
    with motion_guard(rig_client):
        rig_client.spin(8)
        time.sleep(4 * lease_ms / 1000)  # only the keepalive talks meanwhile
        assert rig_client.status().target_hz == 8.0
    assert rig_client.status().target_hz == 0.0  # the guard sent STOP on the way out
    reasons = [P.reason_name(m["reason"]) for m in list(states.queue) if m.name == "STATE"]
    assert "LEASE_EXPIRED" not in reasons


def test_estop_byte_latches_and_clear_releases_through_the_client(rig_client):
    rig_client.connect(timeout=10)
    rig_client.spin(5)
    rig_client.estop()
    state = rig_client.wait_event("STATE", timeout=3, where=lambda m: P.state_name(m["state"]) == "ESTOP")
    assert state is not None and P.reason_name(state["reason"]) == "ESTOP"
    with pytest.raises(C.NakError) as err:
        rig_client.spin(5)
    assert err.value.name == "ESTOP_LATCHED"
    assert rig_client.clear().was == "ESTOP"
    assert rig_client.status().state == "IDLE"
