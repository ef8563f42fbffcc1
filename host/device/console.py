"""The operator console of `rig spin`: f/Enter fire (confirmed), s stop, r spin up again, q quit, e E-stop."""

import time

from spinrig.host.base.clock import local_clock
from spinrig.host.base.errors import NakError
from spinrig.host.device.keys import ENTER, EOF
from spinrig.host.device.spinning import fire_shot, latched_problem, stopped_by_itself

KEYS_HELP = "keys: f or Enter = fire (asks first), s = stop, r = spin up again, q = quit (stops), e = emergency stop"
KEY_LEGEND = "[f]ire [s]top [r]espin [q]uit"  # on the live line, after the status
CONFIRM_TIMEOUT_S = 15.0
MANUAL_VALVE_TIMEOUT_S = 60.0
SHOT_STATES = {"ARMED", "FIRE"}  # passed through by every shot: not worth a line each


def live_line(status, legend=KEY_LEGEND):
    a, b = status.measured_hz
    return f"{status.state:<7} A {a:+7.2f} Hz  B {b:+7.2f} Hz  (target {status.target_hz:+.2f})   {legend}"


def shot_line(shot):
    a, b = shot.measured_hz
    when = local_clock(shot.fired_at)
    valve = f"valve {shot.valve_ms} ms" if shot.valve_ms else "manual valve"
    text = f"shot #{shot.shot} at {when}: A {a:+.3f} Hz, B {b:+.3f} Hz (target {shot.target_hz:+.2f}), {valve}"
    if shot.opened_at is not None:
        oa, ob = shot.opened_hz
        text += (
            f"; opened by hand {shot.opened_at - shot.fired_at:.2f} s after FIRE "
            f"(A {oa:+.3f} Hz, B {ob:+.3f} Hz at that moment)"
        )
    return text


class OperatorConsole:
    """Key loop over a READY rig; raises DeviceFault (exit 5) or Unreachable (exit 4) when the rig does.

    `screen` shows what happens: live(text) redraws the status line, say(text) prints a line that
    stays, ask(text) a question (the command line's Screen, host/cli/output.py).

    respin() is called for `r` and must spin up again and report READY (it is `rig spin`'s own
    spin-up, so the console shows exactly what the command shows). `keys` has read_key(timeout)
    and flush(); `legend` is the key legend on the live line (a caller with its own keys, such
    as a campaign, shows those).
    """

    def __init__(
        self,
        rig,
        keys,
        target_hz,
        screen,
        respin,
        legend=KEY_LEGEND,
        wait_pulse=True,
        before_fire=None,
        not_fired=None,
    ):
        """wait_pulse=False: fire() returns as soon as the SHOT event is in, while a fitted valve
        may still be open; the caller then waits for the pulse itself (before any STOP).

        before_fire(status) runs after the confirmation and before anything goes on the wire (a
        shot log commits its firing record there); when it raises, nothing is fired. Its result
        is handed to not_fired(record, why) when the shot then did not happen after all."""
        self.rig = rig
        self.wait_pulse = wait_pulse
        self.before_fire = before_fire
        self.not_fired = not_fired
        self.keys = keys
        self.target_hz = target_hz
        self.screen = screen
        self.respin = respin
        self.legend = legend
        self.shots = []
        self.status = rig.status()

    def run(self):
        self.screen.ask(KEYS_HELP)
        while True:
            key = self.keys.read_key(timeout=0.1)
            self.refresh()
            if key is None:
                continue
            if key in ("f", ENTER):
                self.fire()
            elif key == "s":
                self.rig.stop()
                self.screen.say("motors stopped: r spins up again, q quits")
            elif key == "r":
                self.respin()
            elif key == "e":
                self.rig.estop()
                self.screen.say("EMERGENCY STOP sent: motors off at once")
            elif key in ("q", EOF):
                self.rig.stop()
                self.screen.say("motors stopped")
                return self.shots
            elif key in ("?", "h"):
                self.screen.ask(KEYS_HELP)
            else:
                self.screen.ask(f"key {key!r} does nothing here; {KEYS_HELP}")

    def refresh(self):
        """Take in what the rig reported; stop on a fault, E-stop or lost link; redraw the live line."""
        self.rig.check_link()
        before = self.status.state
        self.status = self.rig.events.next_reading(self.status, timeout=0.0)
        problem = latched_problem(self.status)
        if problem:
            raise problem
        if self.status.state != before:
            reason = self.rig.events.last_reason
            problem = stopped_by_itself(self.status, reason)
            if problem:
                raise problem
            if not {before, self.status.state} & SHOT_STATES:
                self.screen.say(f"{before} -> {self.status.state}" + (f" ({reason})" if reason else ""))
        self.screen.live(live_line(self.status, self.legend))

    def _question(self, text, timeout_s):
        """Ask, then wait up to `timeout_s` for the answer key (None if none came).

        Keys typed ahead are forgotten BEFORE the question shows (an old Enter must not
        confirm a new question); one typed the instant it shows is the answer.
        """
        self.keys.flush()
        self.screen.ask(text)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            key = self.keys.read_key(timeout=0.1)
            self.refresh()
            if key is not None:
                return key
        return None

    def fire(self):
        if self.status.state != "READY":
            self.screen.say(f"not READY ({self.status.state}): wait for READY, or r to spin up again")
            return
        if (
            self._question(
                f"fire at {self.target_hz:+.2f} Hz? press y to fire, any other key cancels", CONFIRM_TIMEOUT_S
            )
            != "y"
        ):
            self.screen.say("not fired")
            return
        record = self.before_fire(self.status) if self.before_fire else None
        try:
            shot = fire_shot(
                self.rig, self.target_hz, wait_for_manual_valve=self._manual_valve, wait_pulse=self.wait_pulse
            )
        except NakError as exc:
            self._did_not_fire(record, f"the rig refused {exc.request} ({exc.name})")
            if exc.name in ("FAULT_LATCHED", "ESTOP_LATCHED"):
                raise
            self.screen.say(f"not fired: the rig refused {exc.request}: {exc.name} ({exc.description.rstrip('.')})")
            return
        if shot is None:
            self._did_not_fire(record, "the operator did not open the valve")
            self.screen.say("valve not opened: no shot recorded")
            self.status = self.rig.status()
            return
        self.shots.append(shot)
        self.screen.say(shot_line(shot))
        self.status = self.rig.status()  # the shot consumed the telemetry meanwhile

    def _did_not_fire(self, record, why):
        if record is not None and self.not_fired is not None:
            self.not_fired(record, why)

    def _manual_valve(self):
        """True once the operator presses Enter to say the valve is open. Any other key, or no
        answer within MANUAL_VALVE_TIMEOUT_S, means it was not opened: a shot that never left
        must not be recorded with an opening moment that never happened."""
        return (
            self._question(
                ">>> no valve fitted: OPEN THE VALVE NOW, then press Enter (any other key: not opened) <<<",
                MANUAL_VALVE_TIMEOUT_S,
            )
            == ENTER
        )
