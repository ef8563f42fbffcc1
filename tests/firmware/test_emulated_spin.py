"""Spin control of the real firmware in the emulated rig: spin-up, READY, drift, reversal."""

import pytest

from spinrig import protocol as P

pytestmark = pytest.mark.emulator

READY = P.STATES.value("READY")


def spin_frame_hz(rig):
    status = rig.emu.status()["motors"]
    return status["a"]["spin_hz"], status["b"]["spin_hz"]


@pytest.mark.parametrize("hz", [4.0, -4.0, 10.0, -10.0, 16.0, -16.0])
def test_spin_up_with_encoders_reaches_ready_on_target(rig, hz):
    ready = rig.spin_ready(hz)
    assert ready is not None, "no READY within 3 s"
    assert ready["reason"] == P.REASONS.value("IN_TOLERANCE")
    rig.emu.wait_sim(0.5)
    status = rig.client.status()
    assert status.state == "READY" and "ENCODERS" in status.flags
    tolerance = max(0.02 * abs(hz), 0.1)
    for measured, true in zip(status.measured_hz, spin_frame_hz(rig)):
        assert measured == pytest.approx(hz, abs=tolerance)
        assert true == pytest.approx(hz, abs=tolerance)
    a, b = status.duty_pm
    assert (a > 0) == (hz > 0) and (b > 0) == (hz < 0), "motor B is mounted mirrored (invert_b = 1)"


def test_ready_comes_hold_ms_after_both_motors_are_in_tolerance(rig):
    rig.client.config_set("hold_ms", 800)
    rig.client.spin(10.0)
    give_up = rig.now() + 3.0
    entered = None
    while entered is None and rig.now() < give_up:
        rig.emu.wait_sim(0.01)
        a, b = spin_frame_hz(rig)
        if abs(a - 10.0) <= 0.2 and abs(b - 10.0) <= 0.2:
            entered = rig.now()
    assert entered is not None, "the motors never got within 2 %"
    assert rig.client.status().state == "SPINUP"
    ready = rig.wait_state("READY", 2.0)
    assert ready is not None
    assert rig.now() - entered >= 0.8 - 0.03  # the 10 ms polling here makes `entered` up to 10 ms late
    assert rig.client.status().state == "READY"


def test_sagging_supply_drifts_out_of_ready_and_disarms(rig):
    assert rig.spin_ready(10.0) is not None
    rig.client.arm()
    rig.emu.inject("sag", factor=0.5)
    drift = rig.wait_state("SPINUP", 1.0)
    assert drift is not None and drift["reason"] == P.REASONS.value("DRIFT")
    status = rig.client.status()
    assert "ARMED" not in status.flags
    rig.emu.clear("sag")
    assert rig.wait_state("READY", 3.0) is not None


def test_direction_change_goes_through_zero_duty(rig):
    assert rig.spin_ready(10.0) is not None
    rig.emu.trace(True)
    rig.emu.drain_events()
    assert rig.spin_ready(-10.0) is not None
    rig.emu.trace(False)
    duties = [e for e in rig.emu.drain_events() if e["ev"] == "duty"]
    for motor in ("a", "b"):
        series = [e["duty"] for e in duties if e["motor"] == motor]
        assert series, f"no duty change of motor {motor}"
        signs = [(d > 0) - (d < 0) for d in series]
        assert 0 in signs and signs[0] == -signs[-1] != 0
        for before, after in zip(signs, signs[1:]):
            assert before * after >= 0, f"motor {motor} reversed without passing through 0"
