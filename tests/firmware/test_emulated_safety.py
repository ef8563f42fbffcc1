"""Safety of the real firmware in the emulated rig: FIRE interlock, valve pulse, lease, faults, E-stop."""

import pytest

from spinrig import protocol as P
from spinrig.host.device.client import NakError

pytestmark = pytest.mark.emulator

VALVE_PIN = 12
LEASE_SLACK_S = 0.003  # the firmware checks the lease on every main-loop pass (< 1 ms apart)


def refused(call, error):
    with pytest.raises(NakError) as caught:
        call()
    return caught.value.name == error


def test_fire_and_arm_are_refused_out_of_turn(rig):
    assert refused(rig.client.fire, "NOT_READY")
    assert refused(rig.client.arm, "NOT_READY")
    rig.client.config_set("arm_ms", 500)
    rig.client.spin(10.0)
    assert refused(rig.client.arm, "NOT_READY")  # still spinning up
    assert rig.wait_state("READY", 3.0) is not None
    assert refused(rig.client.fire, "NOT_ARMED")
    assert rig.client.arm() == pytest.approx(0.5)
    expired = rig.wait_state("READY", 1.0)
    assert expired is not None and expired["reason"] == P.REASONS.value("ARM_EXPIRED")
    assert refused(rig.client.fire, "NOT_ARMED")


def test_fire_pulses_the_valve_for_valve_ms(rig):
    rig.client.config_set("valve_pin", VALVE_PIN)
    rig.client.config_set("valve_ms", 150)
    assert "VALVE" in rig.client.hello().caps
    assert rig.spin_ready(10.0) is not None
    rig.client.arm()
    shot = rig.client.fire()
    assert shot.valve_s == pytest.approx(0.150)
    event = rig.wait_event("SHOT", 0.5)
    assert event is not None and event["shot"] == shot.shot
    assert event["meas_a_mhz"] == pytest.approx(10000, abs=200)
    assert event["meas_b_mhz"] == pytest.approx(10000, abs=200)
    done = rig.wait_state("READY", 1.0)
    assert done is not None and done["reason"] == P.REASONS.value("SHOT_DONE")
    probe = rig.emu.status()["gpio"][str(VALVE_PIN)]
    assert probe["pulses"] == 1 and probe["level"] == 0
    assert probe["last_high_s"] == pytest.approx(0.150, abs=0.002)


# long enough that the interrupt, sent after_s into it, lands inside it however slowly a loaded
# host gets its bytes out (the rig runs in real time)
VALVE_PULSE_S = 1.0


def fire_interrupted(rig, interrupt, after_s=0.05):
    """FIRE with a VALVE_PULSE_S pulse on the valve probe, `interrupt()` after_s into it; returns
    the valve's (rise, fall) and the traced events, all in sim time."""
    rig.client.config_set("valve_pin", VALVE_PIN)
    rig.client.config_set("valve_ms", round(VALVE_PULSE_S * 1000))
    assert rig.spin_ready(10.0) is not None
    rig.client.arm()
    rig.emu.trace(True)
    rig.client.fire()
    rig.emu.wait_sim(after_s)
    interrupt()
    rig.emu.wait_sim(VALVE_PULSE_S + 0.2)
    rig.emu.trace(False)
    events = rig.emu.drain_events()
    edges = [(e["t"], e["level"]) for e in events if e["ev"] == "gpio" and e["pin"] == VALVE_PIN]
    assert [level for _, level in edges] == [1, 0], "one valve pulse"
    return edges[0][0], edges[1][0], events


def received_at(events, data: bytes) -> float:
    """Sim time of the end of the first burst into the AVR that holds data."""
    return next(e["t_end"] for e in events if e["ev"] == "rx" and data in bytes.fromhex(e["hex"]))


def test_stop_during_fire_lets_the_valve_pulse_end_on_time(rig):
    rise, fall, events = fire_interrupted(rig, rig.client.stop)
    stop_at = received_at(events, b",STOP*")
    assert rise < stop_at < fall
    assert fall - rise == pytest.approx(VALVE_PULSE_S, abs=0.002)
    ramp = [e["duty"] for e in events if e["ev"] == "duty" and e["motor"] == "a" and e["t"] > stop_at]
    assert ramp[-1] == 0 and len(ramp) >= 5 and ramp == sorted(ramp, reverse=True), "ramped down, not cut"
    assert rig.client.status().state == "IDLE"


def test_estop_during_fire_cuts_the_valve_pulse_at_once(rig):
    rise, fall, events = fire_interrupted(rig, rig.client.estop)
    estop_at = received_at(events, P.ESTOP)
    assert rise < estop_at <= fall < estop_at + 0.002
    cuts = {e["motor"]: e["t"] for e in events if e["ev"] == "duty" and e["duty"] == 0 and e["t"] >= estop_at}
    assert set(cuts) == {"a", "b"} and all(t - estop_at < 0.002 for t in cuts.values())
    assert rig.client.status().state == "ESTOP"


def test_lease_expiry_stops_the_motors(rig):
    rig.client.stop_keepalive()
    try:
        rig.emu.trace(True)
        rig.client.spin(10.0)
        stopped = rig.wait_state("IDLE", 2.0)
        rig.emu.trace(False)
        assert stopped is not None and stopped["reason"] == P.REASONS.value("LEASE_EXPIRED")
        events = rig.emu.drain_events()
        last_rx = max(e["t_end"] for e in events if e["ev"] == "rx")
        cut = [e["t"] for e in events if e["ev"] == "duty" and e["duty"] == 0 and e["t"] > last_rx]
        assert cut, "the duty never went to 0"
        lease_s = P.config_key("lease_ms").default / 1000
        # Never before lease_ms after the frame's last byte, and at most a main-loop pass later.
        assert lease_s <= min(cut) - last_rx <= lease_s + LEASE_SLACK_S
        assert all(rig.motor(m)["duty"] == 0 for m in ("a", "b"))
    finally:
        rig.client.start_keepalive()
    assert rig.client.counters()["lease_expiries"] >= 1


def latched_then_cleared(rig, fault):
    event = rig.wait_event("FAULT", 2.0)
    assert event is not None, f"no FAULT event ({fault} expected)"
    assert P.FAULTS.names(event["fault"]) == [fault]
    status = rig.client.status()
    assert status.state == "FAULT" and status.faults == [fault]
    assert all(rig.motor(m)["duty"] == 0 for m in ("a", "b"))
    assert refused(lambda: rig.client.spin(4.0), "FAULT_LATCHED")
    rig.emu.wait_sim(0.5)
    assert rig.client.status().state == "FAULT"  # latched: nothing releases it but CLEAR
    rig.emu.clear("all")
    cleared = rig.client.clear()
    assert cleared.was == "FAULT" and cleared.faults == [fault]
    assert rig.client.status().state == "IDLE"
    return event


def test_unplugged_encoder_latches_and_clear_recovers(rig):
    assert rig.spin_ready(10.0) is not None
    rig.emu.inject("encoder", motor="a")
    latched_then_cleared(rig, "ENCODER_A")
    assert rig.spin_ready(10.0) is not None


def test_stalled_shaft_latches_and_clear_recovers(rig):
    rig.emu.inject("stall", motor="b")
    rig.client.spin(10.0)
    event = latched_then_cleared(rig, "STALL_B")
    assert event["motor"] == 1
    assert rig.spin_ready(10.0) is not None


def test_spin_up_timeout_latches_and_clear_recovers(rig):
    rig.client.config_set("spinup_timeout_ms", 1500)
    rig.emu.inject("sag", factor=0.4)
    start = rig.now()
    rig.client.spin(16.0)
    event = latched_then_cleared(rig, "SPINUP_TIMEOUT")
    assert event["motor"] == -1
    assert rig.now() - start >= 1.5


def test_overspeed_latches_and_clear_recovers(rig):
    rig.client.config_set("max_mhz", 5000)
    assert refused(lambda: rig.client.spin(6.0), "OUT_OF_RANGE")
    rig.client.motor("A", 400)  # about 10 Hz: above max_mhz
    event = latched_then_cleared(rig, "OVERSPEED_A")
    assert 5000 < event["value"] < 6000


def test_estop_byte_mid_frame_stops_at_once_and_latches(rig):
    assert rig.spin_ready(10.0) is not None
    frame = P.encode(P.request("SPIN", 99, spin_mhz=12000, lease=rig.client.lease_token))
    decoder = P.FrameDecoder()
    with rig.raw_port() as port:
        rig.emu.trace(True)
        port.write(frame[:6] + P.ESTOP)
        rig.emu.wait_sim(0.05)
        port.write(frame[6:])
        rig.emu.wait_sim(0.05)
        rig.emu.trace(False)
        replies = [m for m in decoder.feed(port.read(4096)) if m.kind in ("ack", "nak")]
    events = rig.emu.drain_events()
    estop_at = next(
        e["t_end"]
        for e in events
        if e["ev"] == "rx" and "18" in [e["hex"][i : i + 2] for i in range(0, len(e["hex"]), 2)]
    )
    cuts = {e["motor"]: e["t"] for e in events if e["ev"] == "duty" and e["duty"] == 0}
    assert set(cuts) == {"a", "b"}
    assert all(0 <= t - estop_at < 0.002 for t in cuts.values()), "not acted on at once"
    assert [(m.request, m.error.name) for m in replies] == [("SPIN", "ESTOP_LATCHED")]
    assert rig.client.status().state == "ESTOP"
    assert refused(lambda: rig.client.spin(4.0), "ESTOP_LATCHED")
    assert rig.client.clear().was == "ESTOP"
    assert rig.client.status().state == "IDLE"
