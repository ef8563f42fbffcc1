"""`rig session run`: shoot a campaign slot by slot on the rig, logging every shot as it happens.

Per slot: the prediction and its picture, load the ball (Enter), spin up as `rig spin` does,
READY, fire (confirmed; manual valve prompted and its moment recorded), the SHOT event
completes the firing record committed before FIRE went out, the motors stop (unless
--keep-spinning), then the operator types the results. s = skip, r = redo (fire this slot
again), q = quit are single keys at every prompt. A slot fired but not measured when the run
ended (quit, Ctrl-C, kill -9, power loss) is offered first on the next run: its record is
already in the log. A record still "firing" (the run ended between the confirmation and the
SHOT event) is shown first, and the operator says whether the ball flew.
"""

from __future__ import annotations

import math
import re
import sys
import time
from dataclasses import dataclass, field

import spinrig.host.experiment.campaign as campaign
from spinrig.host.base.clock import iso_utc
from spinrig.host.base.lines import END
from spinrig.host.device.keys import ENTER, EOF
from spinrig.host.experiment.measure import (
    DEFAULT_FPS,
    DEFAULT_RULER_M,
    EntryError,
    parse_distance,
    parse_spin,
    video_entry,
)
from spinrig.host.experiment.shotlog import Session, ShotLog, Slot
from spinrig.sim.params import sense

SKIP, REDO, QUIT = "s", "r", "q"
KEY_LEGEND = "[f]ire [s]kip [q]uit"  # the live line while READY: s skips here, not stops
COMMAND_KEYS = {SKIP: "skip", REDO: "redo", QUIT: "quit"}
SHOT_WINDOW_MAX_S = 6.0  # FIRE lasts valve_ms (at most 5 s) or the manual-valve window
BACKSPACE = ("\x7f", "\x08")


class Command(Exception):
    """The operator pressed s, r or q at a prompt."""

    def __init__(self, key):
        super().__init__(COMMAND_KEYS[key])
        self.key = key


def _echo(text, nl=True):
    """The operator's typing and the prompts, on stderr (stdout is the session's record or its JSON)."""
    sys.stderr.write(text + ("\n" if nl else ""))
    sys.stderr.flush()


class OperatorInput:
    """Keys and typed entries from the operator.

    On a terminal (cbreak, via device.keys.KeyReader): single keys act at once; an entry is
    edited in place (Backspace, Ctrl-U) and s/r/q as its first key are commands. From a pipe
    each line is one answer, and a line that is just s, r or q is the command.
    """

    def __init__(self, keys):
        self.keys = keys

    def flush(self):
        """Forget keys typed ahead on a terminal (an old Enter must not fire a new shot)."""
        if self.keys.is_tty:
            self.keys.flush()

    def read_key(self, timeout=None):
        """One key: "f", ENTER, EOF ... or None after `timeout` s (KeyReader's interface, so the
        operator console of `rig spin` can ask its questions through this too)."""
        return self.keys.read_key(timeout=timeout)

    def entry(self, prompt):
        """A typed answer (str, '' for just Enter); raises Command for s/r/q; end of input quits."""
        _echo(prompt, nl=False)
        if not self.keys.is_tty:
            line = self.keys.read_line(None)
            if line is END:
                _echo("")
                raise Command(QUIT)
            _echo(line)
            if line.lower() in COMMAND_KEYS:
                raise Command(line.lower())
            return line
        typed = ""
        while True:
            key = self.keys.read_key(timeout=None)
            if key == ENTER:
                _echo("")
                return typed
            if key == EOF:
                _echo("")
                raise Command(QUIT)
            if not typed and key in COMMAND_KEYS:
                _echo(COMMAND_KEYS[key])
                raise Command(key)
            if key in BACKSPACE:
                if typed:
                    typed = typed[:-1]
                    _echo("\b \b", nl=False)
            elif key == "\x15":  # Ctrl-U: clear the line
                _echo("\b \b" * len(typed), nl=False)
                typed = ""
            elif len(key) == 1 and key.isprintable():
                typed += key
                _echo(key, nl=False)


@dataclass(frozen=True)
class RunSettings:
    sim_options: object
    keep_spinning: bool = False
    spinup_timeout_s: float = 30.0
    fps: float = DEFAULT_FPS
    ruler_m: float = DEFAULT_RULER_M
    ask_first_bounce: bool = True
    include_skipped: bool = False
    video_options: dict = field(default_factory=dict)  # analyse()'s calibration for video:PATH entries


_PLAIN_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)")


def _finite(value):
    return None if value is None or not math.isfinite(value) else float(value)


class CampaignRun:
    """One `session run`: the loop over open slots with the rig held in a RigConnection."""

    def __init__(
        self, log: ShotLog, session: Session, rig, operator: OperatorInput, screen, progress, settings: RunSettings
    ):
        self.log, self.session, self.rig = log, session, rig
        self.operator, self.screen, self.progress = operator, screen, progress
        self._warned_ball_scale = False  # said once, at the first video entry
        self.settings = settings
        self.counts = {"measured": 0, "skipped": 0, "redone": 0}
        self.skipped_now = set()  # with --include-skipped, a slot skipped again is not re-offered

    # -- the loop ------------------------------------------------------------------------
    def run(self) -> dict:
        while True:
            prog = campaign.progress(self.log, self.session)
            todo = [s for s in prog.open_slots(self.settings.include_skipped) if s.position not in self.skipped_now]
            if not todo:
                self.screen.say(campaign.done_line(self.session.name, prog))
                return self._summary(prog, finished=True)
            slot = todo[0]
            try:
                firing, pending = prog.firing.get(slot.position), prog.pending.get(slot.position)
                if firing is not None:
                    self._resume_firing(prog, slot, firing)
                elif pending is not None:
                    self._resume_pending(prog, slot, pending)
                else:
                    self._shoot(prog, slot)
            except Command as command:
                if command.key == QUIT:
                    self._stop_motors()
                    prog = campaign.progress(self.log, self.session)
                    self.screen.say(
                        f"stopped: {prog.n_done} of {prog.n_planned} measured; "
                        f"`rig session run {self.session.name}` continues from here"
                    )
                    return self._summary(prog, finished=False)
                self._skipped(slot)
                self.log.record_skip(self.session, slot, note="skipped by the operator")

    def _skipped(self, slot: Slot):
        self.counts["skipped"] += 1
        self.skipped_now.add(slot.position)
        self.screen.say(f"skipped {self._slot_name(slot)}")

    def _summary(self, prog, finished):
        return {
            "session": self.session.name,
            "finished": finished,
            "planned": prog.n_planned,
            "measured": prog.n_done,
            "skipped": len(prog.skipped),
            "pending": len(prog.pending),
            "this_run": dict(self.counts),
        }

    def _slot_name(self, slot: Slot) -> str:
        return f"{slot.setting_hz:+g} Hz trial {slot.trial}"

    def _header(self, prog, slot: Slot):
        number = slot.position + 1
        self.screen.say("")
        self.screen.say(
            f"== shot {number} of {prog.n_planned} · {slot.setting_hz:+g} Hz ({sense(slot.setting_hz)}) · "
            f"trial {slot.trial} of {self.session.trials} · {prog.n_done} measured so far =="
        )

    # -- one slot --------------------------------------------------------------------------
    def _shoot(self, prog, slot: Slot):
        from spinrig.host.experiment.forecast import forecast, picture

        self._header(prog, slot)
        ahead = forecast(slot.setting_hz, self.settings.sim_options)
        self.rig.observer.prediction("set", ahead)
        self.screen.say("prediction: " + ahead.line())
        self.screen.say(picture(ahead.prediction))
        self._ask_key("load the ball, then Enter = spin up · s = skip · q = quit", accept=(ENTER, "f"))
        self._spin_up(slot)
        self._measure(slot, self._fire(slot))

    def _ask_key(self, question, accept, watch=None, commands=(SKIP, QUIT)):
        """Wait for one of `accept` (returned), or one of `commands` (raised as Command); other
        keys re-ask. `watch()` runs while waiting (it raises when the rig faults or the link dies)."""
        self.operator.flush()  # first: a key typed after the question must count
        self.screen.ask(question)
        while True:
            key = self.operator.read_key(timeout=0.2)
            if watch is not None:
                watch()
            if key is None:
                continue
            if key == EOF:
                raise Command(QUIT)
            if key in accept:
                return key
            if key in commands:
                raise Command(key)
            self.screen.ask(f"key {key!r} does nothing here: {question}")

    def _spin_up(self, slot: Slot):
        from spinrig.host.device.spinning import OPEN_LOOP_NOTE, spin_up

        target = slot.setting_hz
        self._wait_shot_done()  # with --keep-spinning the last shot's FIRE may still run
        while True:

            def show(reading, elapsed):
                a, b = reading.measured_hz
                self.progress.update(
                    f"spinning up {elapsed:4.1f} s  {reading.state:<7} A {a:+7.2f} Hz  "
                    f"B {b:+7.2f} Hz  (target {target:+.2f})"
                )

            result = spin_up(self.rig, target, self.settings.spinup_timeout_s, on_progress=show)
            self.progress.done()
            if result.ready:
                a, b = result.measured_hz
                from spinrig.host.experiment.forecast import forecast

                again = forecast((a + b) / 2, self.settings.sim_options)
                self.rig.observer.prediction("measured", again)
                open_loop = result.reading.open_loop
                unverified = f" ({OPEN_LOOP_NOTE})" if open_loop else ""
                self.screen.say(
                    f"READY after {result.time_to_ready_s:.1f} s: A {a:+.2f} Hz, B {b:+.2f} Hz"
                    f"{unverified}; at the {'estimated' if open_loop else 'measured'} spin: "
                    f"{again.line()}"
                )
                return result
            a, b = result.measured_hz
            self.screen.say(
                f"not READY within {self.settings.spinup_timeout_s:g} s "
                f"(A {a:+.2f} Hz, B {b:+.2f} Hz, target {target:+.2f})"
            )
            self._stop_motors()
            self._ask_key("Enter = try again · s = skip · q = quit", accept=(ENTER,))

    def _wait_shot_done(self):
        """Let the FIRE state run out (the valve pulse, or the manual-valve window): STOP would
        cut a valve pulse short, and SPIN is refused until it ends."""
        reading = self.rig.status()
        deadline = time.monotonic() + SHOT_WINDOW_MAX_S
        while reading.state == "FIRE" and time.monotonic() < deadline:
            reading = self.rig.events.next_reading(reading, timeout=0.1)
            self.rig.check_link()

    def _fire(self, slot: Slot):
        """Fire through `rig spin`'s own console (confirmation, manual valve, NAKs, live status)."""
        from spinrig.host.device.console import OperatorConsole

        # the firing record is committed before FIRE goes out (a failed commit fires nothing) and
        # completed the moment the SHOT event is in, while the valve may still be open: a kill -9
        # at any moment keeps the ball that flew
        intents = []

        def commit_intent(status):
            intents.append(self._record_intent(slot, status))
            return intents[-1]

        console = OperatorConsole(
            self.rig,
            self.operator,
            slot.setting_hz,
            self.screen,
            respin=lambda: None,
            legend=KEY_LEGEND,
            wait_pulse=False,
            before_fire=commit_intent,
            not_fired=lambda shot_id, why: self.log.record_not_fired(shot_id, note=f"not fired: {why}"),
        )
        while True:
            self._ask_key(
                f"READY at {slot.setting_hz:+g} Hz: f or Enter = fire · s = skip · q = quit (stops)",
                accept=(ENTER, "f"),
                watch=console.refresh,
            )
            self.progress.done()
            if console.status.state != "READY":
                self.screen.say(f"the rig left READY ({console.status.state}): spinning up again")
                self._spin_up(slot)
                console.refresh()
                continue
            console.fire()  # it forgets keys typed ahead before it asks
            self.progress.done()
            if not console.shots:
                continue  # cancelled or refused: the console said why
            shot = console.shots.pop()
            shot_id = intents[-1]
            self._record_shot(shot_id, shot)
            self.rig.observer.session_changed()
            self.screen.say(f"  [logged as shot record {shot_id}]")
            if shot.valve_ms:
                self._wait_shot_done()  # a STOP now would cut the valve pulse short
            if not self.settings.keep_spinning:
                self._stop_motors()
                self.screen.say("motors stopped while you measure")
            return shot_id

    def _predicted(self, spin_hz):
        from spinrig.host.experiment.report import model_distances

        return float(model_distances([spin_hz], self.settings.sim_options)[0]) if math.isfinite(spin_hz) else None

    def _record_intent(self, slot: Slot, status) -> int:
        """The firing record, committed before FIRE: the speeds at READY stand in until SHOT."""
        a, b = (_finite(v) for v in status.measured_hz)
        return self.log.record_intent(
            self.session,
            slot,
            target_hz=status.target_hz,
            motor_a_hz=a,
            motor_b_hz=b,
            predicted_m=self._predicted((a + b) / 2) if a is not None and b is not None else None,
        )

    def _record_shot(self, shot_id: int, shot) -> None:
        a, b = (_finite(v) for v in shot.measured_hz)
        opened = shot.opened_hz or (None, None)
        self.log.record_shot(
            shot_id,
            motor_a_hz=a,
            motor_b_hz=b,
            valve_ms=shot.valve_ms,
            device_shot=shot.shot,
            predicted_m=self._predicted(shot.spin_hz),
            valve_opened_at=iso_utc(shot.opened_at) if shot.opened_at else None,
            opened_a_hz=_finite(opened[0]),
            opened_b_hz=_finite(opened[1]),
        )

    def _stop_motors(self):
        if self.rig.motion_commanded and self.rig.link_alive():
            self.rig.stop()

    # -- results -------------------------------------------------------------------------
    def _resume_header(self, prog, slot: Slot, record) -> str:
        """The slot's header for a record left by an earlier run; returns its UTC time of day."""
        self._header(prog, slot)
        return (record.recorded_at or "")[11:19]

    def _resume_firing(self, prog, slot: Slot, firing):
        """A run ended between the confirmation and the SHOT event: only the operator knows."""
        when = self._resume_header(prog, slot, firing)
        self.screen.say(
            f"shot record {firing.id}: this slot was being fired at {when} UTC when the run ended, "
            "before the rig reported the shot"
        )
        answer = self._ask_key(
            "did the ball fly? y = yes (enter its result) · n = no (shoot this slot again) · q = quit",
            accept=("y", "n"),
            commands=(QUIT,),
        )
        if answer == "n":
            self.log.record_not_fired(firing.id, note="not fired (the operator said so after the run ended)")
            self.screen.say(f"shot record {firing.id} kept as not fired; {self._slot_name(slot)} again")
            return
        self.log.confirm_flown(firing.id, note="flew (the operator said so after the run ended)")
        self.screen.say(f"shot record {firing.id} kept as fired: enter its result")
        self._measure(slot, firing.id)

    def _resume_pending(self, prog, slot: Slot, pending):
        when = self._resume_header(prog, slot, pending)
        self.screen.say(
            f"this shot was fired at {when} UTC (shot record {pending.id}) but its result was not "
            "entered: enter it now, r = fire it again, s = skip"
        )
        self._measure(slot, pending.id)

    def _measure(self, slot: Slot, shot_id: int):
        """Ask for the results of a logged firing and commit them; s/r/q decide its fate."""
        shot = next(s for s in self.log.shots(self.session, statuses=("pending",)) if s.id == shot_id)
        motors = self._motor_spin(shot)
        self.operator.flush()  # keys pressed while firing are not results
        try:
            video = None
            while video is None:
                distance, entry = self._ask(
                    "distance to the 2nd bounce [3.31 | 331cm | px:P/ruler:R | video:PATH]",
                    self._distance_or_video,
                    echo=lambda v: f"{v:.3f} m" if isinstance(v, float) else f"the analysis of {v.path.name}",
                )
                if not hasattr(distance, "result"):
                    break
                video = distance if self._confirm_video(distance) else None
            if video is not None:
                return self._commit(slot, shot, video.measured(), entry, video)
            first = None
            if self.settings.ask_first_bounce:
                first, first_entry = self._ask(
                    "1st bounce [3.31 | 331cm | px:P/ruler:R, Enter = not measured]",
                    lambda t: self._first_bounce(t, distance),
                    optional=True,
                    echo="{:.3f} m",
                )
                entry += f"; 1st {first_entry}" if first is not None else ""
            default = f"Enter = motors {motors:+.2f}" if motors is not None else f"Enter = setting {slot.setting_hz:+g}"
            spin, spin_entry = self._ask(
                f"measured spin [Hz | frames:24 | frames:6x4 | 240/24, {default}]",
                lambda t: parse_spin(t, setting_hz=slot.setting_hz, fps=self.settings.fps),
                optional=True,
                echo="{:+.2f} Hz",
            )
        except Command as command:
            if command.key == QUIT:
                raise  # the firing stays pending: the next run offers it first
            if command.key == REDO:
                self.log.close_firing(shot_id, "redone", note="redone by the operator")
                self.counts["redone"] += 1
                self.screen.say(f"shot record {shot_id} kept as redone; {self._slot_name(slot)} again")
            else:
                self._skipped(slot)
                self.log.close_firing(shot_id, "skipped", note="skipped by the operator after firing")
            return
        if spin is not None:
            source, entry = "video", entry + f"; spin {spin_entry}"
        elif motors is not None:
            spin, source = motors, "motors"
        else:
            spin, source = slot.setting_hz, "setting"
        self._commit(
            slot, shot, {"distance_m": distance, "first_bounce_m": first, "spin_hz": spin}, entry, source=source
        )

    def _commit(self, slot: Slot, shot, measured, entry, video=None, source="video"):
        if video is not None and measured["spin_hz"] is None:
            motors = self._motor_spin(shot)
            measured["spin_hz"], source = (motors, "motors") if motors is not None else (slot.setting_hz, "setting")
        distance, spin = measured["distance_m"], measured["spin_hz"]
        self.log.record_measurement(
            shot.id,
            distance_m=distance,
            spin_hz=spin,
            spin_source=source,
            first_bounce_m=measured["first_bounce_m"],
            entry=entry,
            video_path=str(video.path) if video else None,
            video_json=video.json if video else None,
        )
        self.rig.observer.session_changed()
        self.counts["measured"] += 1
        predicted = shot.predicted_m
        versus = f", model {predicted:.3f} m, residual {distance - predicted:+.3f} m" if predicted else ""
        self.screen.say(f"logged {self._slot_name(slot)}: {distance:.3f} m at {spin:+.2f} Hz ({source}){versus}")

    def _distance_or_video(self, text):
        """A typed distance in m, or for `video:PATH` the analysed video (a VideoShot)."""
        path = video_entry(text)
        if path is None:
            return parse_distance(text, ruler_m=self.settings.ruler_m)
        from spinrig.host.base.errors import RigError
        from spinrig.host.experiment.video.shots import analyse_shot, ball_scale_warning

        warning = ball_scale_warning(self.settings.video_options)
        if warning and not self._warned_ball_scale:
            self._warned_ball_scale = True
            self.screen.say(warning)
        self.screen.say(f"  analysing {path} ...")
        try:
            return analyse_shot(path, self.settings.video_options)
        except RigError as exc:
            raise EntryError(f"{exc}; type the distance instead") from None

    def _confirm_video(self, video) -> bool:
        """Shows the video's result and plot; Enter/y takes its numbers, n goes back to typing."""
        from spinrig.host.experiment.video.export import summary

        for line in summary(video.result).splitlines():
            self.screen.say(line)
        if video.plot_path:
            self.screen.say(f"  picture     {video.plot_path}")
        while True:
            answer = self.operator.entry("use the video's 2nd bounce, 1st bounce and spin? [Enter/y = yes, n = no]: ")
            if answer.strip().lower() in ("", "y", "yes"):
                return True
            if answer.strip().lower() in ("n", "no"):
                return False

    @staticmethod
    def _motor_spin(shot):
        a = shot.opened_a_hz if shot.opened_a_hz is not None else shot.motor_a_hz
        b = shot.opened_b_hz if shot.opened_b_hz is not None else shot.motor_b_hz
        return None if a is None or b is None else (a + b) / 2

    def _first_bounce(self, text, second):
        value = parse_distance(text, ruler_m=self.settings.ruler_m, what="1st bounce")
        if value >= second:
            raise EntryError(f"the 1st bounce ({value:.3f} m) must come before the 2nd ({second:.3f} m)")
        return value

    def _ask(self, question, parse, optional=False, echo="{}"):
        """(value, the text as typed) once `parse` accepts it; refusals say why and ask again.

        An entry in another notation than the plain number (px:1490/ruler:45, 331cm, frames:24)
        is echoed back as the value it means, `echo` formatting it, so a slip shows at once.
        """
        while True:
            text = self.operator.entry(f"{question} (s skip · r redo · q quit): ")
            if optional and text.strip() == "":
                return None, ""
            try:
                value = parse(text)
            except EntryError as exc:
                self.screen.ask(f"  refused: {exc}; type it again")
                continue
            if not _PLAIN_NUMBER.fullmatch(text.strip()):
                self.screen.ask(f"  = {echo(value) if callable(echo) else echo.format(value)}")
            return value, text.strip()
