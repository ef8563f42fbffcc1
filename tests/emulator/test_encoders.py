"""Encoder square waves on PD2/PD3 (INT0/INT1): exact counts, rate, unplugging, none fitted."""

import math

import pytest
from emulator_support import DEFAULT_NO_LOAD_HZ, IN1, IN3, PB1, PB2, PIND, PORTB, Probe

pytestmark = pytest.mark.emulator


def rising_edges_for(turns: float, ppr: int) -> int:
    """Level changes at every 1/(2 ppr) turn, rising on the odd ones: the count for `turns`."""
    k = math.floor(turns * 2 * ppr)
    return (k + 1) // 2


def spin(probe, a=True, b=False):
    probe.enable_outputs()
    probe.write(PORTB, (PB1 if a else 0) | (PB2 if b else 0))
    probe.directions((IN1 if a else 0) | (IN3 if b else 0))


@pytest.mark.parametrize("ppr", [20, 7])
def test_pulse_count_follows_the_shaft_angle_exactly(make_rig, ppr):
    rig = make_rig(ppr=ppr)
    probe = Probe(rig.port)
    spin(probe, a=True, b=True)
    for _ in range(4):
        rig.wait_sim(0.37)
        for m in rig.status()["motors"].values():
            assert m["pulses"] == rising_edges_for(m["turns"], ppr)
    probe.close()


def test_rate_at_a_known_steady_speed(probe, rig):
    spin(probe)
    rig.wait_sim(3.0)  # 12 time constants: within 1e-5 of 25 Hz
    first = rig.status()
    rig.wait_sim(2.0)
    second = rig.status()
    hz = second["motors"]["a"]["hz"]
    assert hz == pytest.approx(DEFAULT_NO_LOAD_HZ[0], rel=1e-5)
    pulses = second["motors"]["a"]["pulses"] - first["motors"]["a"]["pulses"]
    expected = 20 * hz * (second["t"] - first["t"])
    assert abs(pulses - expected) <= 1
    assert second["motors"]["b"]["pulses"] == 0


@pytest.mark.parametrize("sleepy", [False, True])
def test_the_firmware_counts_every_emitted_edge(probe, rig, sleepy):
    """The probe rewrites PORTD (pull-ups included) all the time when busy: levels must hold."""
    probe.cmd("z 1" if sleepy else "z 0")
    spin(probe, a=True, b=True)
    rig.wait_sim(1.5)
    rig.inject("stall")  # both shafts locked: no edge in flight while we compare
    rig.wait_sim(0.01)
    counted_a, counted_b = probe.edges()
    motors = rig.status()["motors"]
    assert (counted_a, counted_b) == (motors["a"]["pulses"], motors["b"]["pulses"])
    assert counted_a > 400 and counted_b > 400


def test_unplugged_encoder_stops_pulsing_and_the_pin_floats_high(probe, rig):
    spin(probe)
    rig.wait_sim(1.0)
    rig.inject("encoder", motor="a")
    before = rig.status()["motors"]["a"]
    counted = probe.edges()[0]
    rig.wait_sim(0.5)
    after = rig.status()["motors"]["a"]
    assert after["hz"] > 15 and after["encoder"] == "unplugged" and after["faults"] == ["encoder"]
    assert after["pulses"] == before["pulses"]
    assert probe.edges()[0] == counted
    assert probe.read(PIND) & 0x04  # INPUT_PULLUP with nothing attached reads high
    rig.clear("encoder", motor="a")
    rig.wait_sim(0.2)
    assert rig.status()["motors"]["a"]["pulses"] > after["pulses"] + 50


def test_without_encoders_nothing_pulses(make_rig):
    rig = make_rig(ppr=0)
    probe = Probe(rig.port)
    spin(probe, a=True, b=True)
    rig.wait_sim(1.0)
    motors = rig.status()["motors"]
    assert motors["a"]["hz"] > 15
    assert motors["a"]["pulses"] == motors["b"]["pulses"] == 0
    assert motors["a"]["encoder"] == "none"
    assert probe.edges() == (0, 0)
    assert probe.read(PIND) & 0x0C == 0x0C  # just the pull-ups
    probe.close()


def test_a_shaft_turned_by_hand_pulses_as_when_driven(make_rig):
    rig = make_rig(ppr=20)
    rig.hand("b", 2.5, 1.0)
    for _ in range(3):
        rig.wait_sim(0.4)
        b = rig.status()["motors"]["b"]
        assert b["pulses"] == rising_edges_for(b["turns"], 20)
    assert b["pulses"] == pytest.approx(2.5 * 20, abs=1)
