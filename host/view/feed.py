"""What the live view shows, made from what the command reports: the observer that turns events, predictions and shots into hub topics."""

import math
import time

from spinrig.host.base.clock import iso_utc as clock
from spinrig.host.base.units import MHZ_PER_HZ as MHZ
from spinrig.host.device.observer import RigObserver
from spinrig.host.device.replies import Status

STATE_HISTORY = 8  # the last transitions shown under the state
PATH_POINTS = 160  # a flight picture needs no more points than this


def finite(value, places=4):
    return round(float(value), places) if value is not None and math.isfinite(value) else None


def forecast_payload(forecast):
    """A Forecast as the page draws it: numbers, the terminal's own rounding as text, the flight path."""
    trajectory = forecast.prediction.trajectory
    path, first_index = [], 0
    if trajectory is not None:
        xs, ys = list(trajectory.x), list(trajectory.y)
        step = max(1, len(xs) // PATH_POINTS)
        keep = sorted(set(range(0, len(xs), step)) | {len(xs) - 1, trajectory.bounce_index})
        path = [[round(float(xs[i]), 4), round(float(ys[i]), 4)] for i in keep]
        first_index = keep.index(trajectory.bounce_index)
    return {
        "spin_hz": finite(forecast.spin_hz),
        "distance_m": finite(forecast.distance_m),
        "first_bounce_m": finite(forecast.first_bounce_m),
        "low_m": finite(forecast.low_m),
        "high_m": finite(forecast.high_m),
        # formatted as `rig` prints them (Forecast.line), so page and terminal read the same
        "text": {
            "spin": f"{forecast.spin_hz:+.3f}",
            "distance": f"{forecast.distance_m:.2f}",
            "spread": f"{forecast.half_range_m:.2f}",
            "low": f"{forecast.low_m:.2f}",
            "high": f"{forecast.high_m:.2f}",
            "first": f"{forecast.first_bounce_m:.2f}",
        },
        "path": path,
        "path_bounce": first_index,
    }


def telemetry_payload(status, t_s):
    a, b = status.measured_hz
    return {
        "t": round(t_s, 3),
        "at_ms": round(time.time() * 1000),  # when the host had it: how late a viewer is, for benchmarks
        "state": status.state,
        "target_hz": round(status.target_hz, 3),
        "a_hz": round(a, 3),
        "b_hz": round(b, 3),
        "duty": list(status.duty_pm),
        "open_loop": status.open_loop,
        "faults": list(status.faults),
    }


class ViewFeed(RigObserver):
    """The RigObserver of a command run with --view: publishes to the hub, never waits.

    `describe` is what the page's heading says the command is (e.g. "rig spin -10"); predicts:
    whether it makes predictions (`rig monitor` only watches).
    """

    def __init__(self, hub, describe, session_watcher=None, predicts=True):
        self.hub = hub
        self.start = time.monotonic()
        self.state = None
        self.history = []
        self.predictions = {"set": None, "measured": None}
        self.session_watcher = session_watcher
        hub.publish("command", {"command": describe, "live": True, "predicts": predicts})

    def connected(self, hello, url):
        self.hub.publish(
            "link",
            {
                "port": str(url),
                "firmware": hello.firmware_text,
                "protocol": hello.protocol_text,
                "encoders": hello.encoders,
                "valve": hello.valve,
            },
        )

    def device_event(self, message):
        from spinrig.protocol import fault_names, reason_name, state_name

        f = message.fields
        if message.name == "TEL":
            status = Status.from_fields(f)
            if status.state != self.state:
                self._state(status.state, None)
            self.hub.publish_telemetry(telemetry_payload(status, time.monotonic() - self.start))
        elif message.name == "STATE":
            self._state(state_name(f["state"]), reason_name(f["reason"]))
        elif message.name == "FAULT":
            self.hub.publish(
                "fault", {"faults": fault_names(f["fault"]), "motor": f["motor"], "at": clock(time.time())}
            )
        elif message.name == "SHOT":
            self.hub.publish(
                "shot",
                {
                    "shot": f["shot"],
                    "target_hz": f["spin_mhz"] / MHZ,
                    "a_hz": f["meas_a_mhz"] / MHZ,
                    "b_hz": f["meas_b_mhz"] / MHZ,
                    "valve_ms": f["valve_ms"],
                    "at": clock(time.time()),
                },
            )

    def _state(self, state, reason):
        if state == self.state and reason is None:
            return
        self.state = state
        self.history = (self.history + [{"state": state, "reason": reason, "at": clock(time.time())}])[-STATE_HISTORY:]
        self.hub.publish("state", {"state": state, "reason": reason, "history": self.history})

    def prediction(self, which, forecast):
        if which == "set":  # a new target: the prediction at the old measured spin is history
            self.predictions = {"set": None, "measured": None}
        self.predictions[which] = forecast_payload(forecast)
        self.hub.publish("prediction", dict(self.predictions))

    def shot(self, shot):
        a, b = shot.measured_hz
        self.hub.publish(
            "shot",
            {
                "shot": shot.shot,
                "target_hz": shot.target_hz,
                "a_hz": finite(a, 3),
                "b_hz": finite(b, 3),
                "valve_ms": shot.valve_ms,
                "at": clock(shot.fired_at),
                "opened_after_s": None if shot.opened_at is None else round(shot.opened_at - shot.fired_at, 2),
            },
        )

    def session_changed(self):
        if self.session_watcher is not None:
            self.session_watcher.poke()
