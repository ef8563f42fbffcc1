"""The `rig spin` machinery: spin-up to READY and one shot — reusable by campaigns."""

import re
import time
from dataclasses import dataclass

from spinrig.host.base.errors import DeviceFault, Unreachable
from spinrig.host.base.units import mhz_to_hz, ms_to_s, s_to_ms
from spinrig.host.device.replies import Status
from spinrig.protocol import FAULTS, STATES

OPEN_LOOP_NOTE = "open loop: speeds are feed-forward estimates, READY unverified"


def mean_spin_hz(status):
    """The ball's spin as the two shafts give it: the mean of both motors' measured speeds."""
    return (status.measured_hz[0] + status.measured_hz[1]) / 2.0


def status_dict(status):
    return {
        "state": status.state,
        "flags": list(status.flags),
        "faults": list(status.faults),
        "target_hz": status.target_hz,
        "measured_hz": list(status.measured_hz),
        "duty_pm": list(status.duty_pm),
        "open_loop": status.open_loop,
    }


# The first clause of a spec doc: up to a comma, semicolon or full stop outside parentheses.
FIRST_CLAUSE = re.compile(r"(?:[^,;.(]|\.(?=\S)|\([^)]*\))*")
ONE_MOTOR = re.compile(r"\bMotor [AB]\b")


def fault_meaning(name):
    """What a fault bit means, for one line: its spec doc's first clause, with "Motor A/B" made
    "motor", so that the A and B faults of one kind read alike (their names say which)."""

    fault = FAULTS.by_name.get(name)
    if fault is None:
        return ""
    return ONE_MOTOR.sub("motor", FIRST_CLAUSE.match(fault.doc).group(0).strip())


def describe_faults(names):
    """`STALL_A, STALL_B: motor driven but it never got turning (no pulses); ...`: the faults
    grouped by meaning, each group with its meaning's first clause."""
    groups = {}
    for name in names:
        groups.setdefault(fault_meaning(name), []).append(name)
    return "; ".join(
        f"{', '.join(group)}: {meaning}" if meaning else ", ".join(group) for meaning, group in groups.items()
    )


def latched_problem(reading):
    """DeviceFault for a latched FAULT/ESTOP (exit 5), naming the faults and the fix; else None."""
    if reading.state == "ESTOP":
        return DeviceFault("emergency stop latched: make the rig safe, then `rig clear`")
    if reading.state == "FAULT":
        described = describe_faults(reading.faults) or "unknown fault"
        return DeviceFault(f"fault latched: {described}: fix the cause, then `rig clear`")
    return None


def stopped_by_itself(reading, reason):
    """Unreachable (exit 4) when the rig went IDLE on its own: the lease ran out, or it reset."""
    if reading.state not in ("IDLE", "BOOT"):
        return None
    if reason == "LEASE_EXPIRED":
        return Unreachable("the rig stopped the motors: its host lease expired (link too slow or lost?)")
    if reason == "BOOT":
        return Unreachable("the rig reset while spinning (power dip or watchdog?): see `rig status`")
    if reason == "CLEARED":  # this host never clears while it spins: another one E-stopped and cleared
        return DeviceFault(
            "the rig was stopped meanwhile (an emergency stop or fault, cleared by another host): see `rig status`"
        )
    return None


@dataclass
class SpinUp:
    """How a spin-up ended: READY (ready=True) or not within the timeout."""

    ready: bool
    target_hz: float
    time_to_ready_s: float | None
    reading: Status

    @property
    def measured_hz(self):
        return self.reading.measured_hz


def spin_up(rig, target_hz, timeout_s, on_progress=None):
    """Command SPIN and wait for READY; DeviceFault on a fault, Unreachable when the link dies.

    READY is taken from the device's STATE/TEL (it checks tolerance and hold time); the speeds
    returned are a STATUS read right after, so they belong to the READY state.
    """
    events = rig.events
    events.drain()
    problem = latched_problem(rig.status())
    if problem:
        raise problem
    rig.spin(target_hz)
    start = time.monotonic()
    reading = rig.status()
    while reading.state != "READY":
        problem = latched_problem(reading)
        if problem:
            raise problem
        elapsed = time.monotonic() - start
        if on_progress:
            on_progress(reading, elapsed)
        if elapsed >= timeout_s:
            return SpinUp(False, target_hz, None, reading)
        reading = events.next_reading(reading, timeout=min(0.1, timeout_s - elapsed))
        rig.check_link()
        problem = stopped_by_itself(reading, events.last_reason)
        if problem:
            raise problem
    elapsed = time.monotonic() - start
    reading = rig.status()
    if on_progress:
        on_progress(reading, elapsed)
    return SpinUp(reading.state in ("READY", "ARMED"), target_hz, elapsed, reading)


@dataclass
class ShotEvent:
    """One fired shot: the device's SHOT event plus what the host saw around it."""

    shot: int
    target_hz: float
    measured_hz: tuple  # at the instant the valve opened (device-measured)
    valve_ms: int  # 0 = manual valve, opened by the operator
    fired_at: float  # host wall clock (time.time()) when FIRE was acknowledged
    opened_at: float | None = None  # manual valve: when the operator said it opened
    opened_hz: tuple | None = None  # manual valve: speeds read at that moment

    @property
    def spin_hz(self):
        speeds = self.opened_hz or self.measured_hz
        return (speeds[0] + speeds[1]) / 2.0

    def as_dict(self):
        return {
            "shot": self.shot,
            "target_hz": self.target_hz,
            "measured_hz": list(self.measured_hz),
            "valve_ms": self.valve_ms,
            "fired_at": self.fired_at,
            "opened_at": self.opened_at,
            "opened_hz": list(self.opened_hz) if self.opened_hz else None,
        }


def fire_shot(rig, target_hz, wait_for_manual_valve=None, shot_timeout_s=3.0, wait_pulse=True):
    """ARM then FIRE; returns the ShotEvent once the device reports it (and, with wait_pulse, once a
    fitted valve's pulse is over: a STOP before that would cut it short).

    With no valve fitted the FIRE reply has valve_ms = 0: `wait_for_manual_valve()` is then
    called (it tells the operator to open the valve and returns True when they say they did);
    the moment and the speeds read at that moment are recorded. When it returns False (the
    operator did not open the valve) there is no shot: None.
    """
    events = rig.events
    events.drain()
    rig.arm()
    reply = rig.fire()
    fired_at = time.time()
    shot = ShotEvent(
        shot=reply.shot,
        target_hz=target_hz,
        measured_hz=(float("nan"),) * 2,
        valve_ms=s_to_ms(reply.valve_s),
        fired_at=fired_at,
    )
    if reply.manual and wait_for_manual_valve is not None:
        if not wait_for_manual_valve():
            return None
        shot.opened_at = time.time()
        shot.opened_hz = rig.status().measured_hz
    event = events.wait_for("SHOT", timeout=shot_timeout_s, where=lambda m: m["shot"] == shot.shot)
    if event is not None:
        shot.measured_hz = (mhz_to_hz(event["meas_a_mhz"]), mhz_to_hz(event["meas_b_mhz"]))
    if shot.valve_ms and wait_pulse:
        # a fitted valve's pulse is over when the device leaves FIRE
        events.wait_for(
            "STATE", timeout=shot_timeout_s + ms_to_s(shot.valve_ms), where=lambda m: m["prev"] == STATES.value("FIRE")
        )
    rig.observer.shot(shot)
    return shot
