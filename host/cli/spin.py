"""`rig spin HZ`: predict the landing point, spin up to READY, then fire from the operator console."""

import time

import click

import spinrig.host.experiment.forecast as fc
from spinrig.host.base.errors import BadInput, DeviceFault, NotReadyInTime
from spinrig.host.cli.main import json_option, pass_options
from spinrig.host.cli.output import Progress, emit_json, wrap
from spinrig.host.cli.params import Seconds, SignedArgsCommand
from spinrig.host.cli.sim_options import SPIN_HZ, model_options, with_spin_range
from spinrig.host.cli.view import live_view, view_option
from spinrig.host.device.spinning import OPEN_LOOP_NOTE, latched_problem, mean_spin_hz, spin_up, stopped_by_itself

BAR_WIDTH = 12


def _bar(measured, target):
    filled = 0 if target == 0 else max(0, min(BAR_WIDTH, round(BAR_WIDTH * measured / target)))
    return "█" * filled + "░" * (BAR_WIDTH - filled)


def progress_line(status, target_hz, elapsed_s):
    a, b = status.measured_hz
    return (
        f"spin-up {elapsed_s:4.1f} s  target {target_hz:+6.2f} Hz  "
        f"A {a:+6.2f} Hz {_bar(a, target_hz)}  B {b:+6.2f} Hz {_bar(b, target_hz)}  {status.state}"
    )


def ready_line(result):
    a, b = result.measured_hz
    target = result.target_hz
    worst = max(abs(a - target), abs(b - target)) / abs(target) * 100 if target else 0.0
    checked = OPEN_LOOP_NOTE if result.reading.open_loop else f"within {worst:.1f} % of target"
    return (
        f"READY after {result.time_to_ready_s:.2f} s: motor A {a:+.3f} Hz, motor B {b:+.3f} Hz "
        f"(target {target:+.2f} Hz, {checked})"
    )


def ready_json(result, after):
    """The object `--until-ready --json` prints (documented in the README). Without encoders
    (OPEN_LOOP) `measured_hz` are the firmware's feed-forward estimates: open_loop true,
    verified false."""
    open_loop = result.reading.open_loop
    return {
        "ready": result.ready,
        "time_to_ready_s": None if result.time_to_ready_s is None else round(result.time_to_ready_s, 3),
        "target_hz": result.target_hz,
        "measured_hz": [round(v, 3) for v in result.measured_hz],
        "predicted_distance_m": round(after.distance_m, 4),
        "predicted_first_bounce_m": round(after.first_bounce_m, 4),
        "open_loop": open_loop,
        "verified": not open_loop,
    }


class SpinRun:
    """One `rig spin` on a connected rig: spin-up with progress, READY report, re-prediction."""

    def __init__(self, rig, options, target_hz, sim_options, timeout_s):
        self.rig, self.options = rig, options
        self.target_hz, self.sim_options, self.timeout_s = target_hz, sim_options, timeout_s
        self.progress = Progress(enabled=not options.json)

    def say(self, text):
        if not self.options.json:
            self.progress.done()
            click.echo(wrap(text))

    def spin_up(self):
        """(SpinUp, Forecast at the measured spin); NotReadyInTime (exit 3) after the timeout."""

        def show(status, elapsed):
            self.progress.update(progress_line(status, self.target_hz, elapsed))

        result = spin_up(self.rig, self.target_hz, self.timeout_s, show)
        self.progress.done()
        if not result.ready:
            return result, None
        after = fc.forecast(mean_spin_hz(result.reading), self.sim_options)
        self.rig.observer.prediction("measured", after)
        self.say(ready_line(result))
        measured = "estimated" if result.reading.open_loop else "measured"  # open loop: feed-forward
        self.say(f"predicted at the {measured} {mean_spin_hz(result.reading):+.3f} Hz: {after.line()}")
        return result, after

    def not_ready(self, result):
        a, b = result.measured_hz
        return NotReadyInTime(
            f"not READY within {self.timeout_s:g} s (state {result.reading.state}, "
            f"A {a:+.2f} Hz, B {b:+.2f} Hz, target {self.target_hz:+.2f} Hz): "
            "give more --timeout, or check the motors and `rig tune`"
        )

    def hold(self, seconds):
        """Keep the motors at speed for `seconds` (the keepalive holds the lease); stop on a fault."""
        deadline = time.monotonic() + seconds
        status = self.rig.status()
        while (remaining := deadline - time.monotonic()) > 0:
            self.rig.check_link()
            status = self.rig.events.next_reading(status, timeout=min(0.2, remaining))
            reason = self.rig.events.last_reason
            problem = latched_problem(status) or stopped_by_itself(status, reason)
            if problem is None and status.state in ("IDLE", "BOOT"):  # nothing of ours stops it while holding
                problem = DeviceFault(
                    f"the motors stopped while holding ({status.state}, {reason or 'no reason seen'}): "
                    "another host stopped or cleared the rig? see `rig status`"
                )
            if problem:
                raise problem
            a, b = status.measured_hz
            self.progress.update(f"holding {remaining:4.1f} s  {status.state}  A {a:+6.2f} Hz  B {b:+6.2f} Hz")
        self.progress.done()


@click.command(cls=SignedArgsCommand)
@click.argument("hz", metavar="HZ", type=SPIN_HZ)
@model_options
@click.option(
    "--until-ready", is_flag=True, help="No console: exit 0 at READY (motors then stopped unless --hold), 3 on timeout."
)
@click.option("--timeout", type=Seconds(0.5, 300), default=10.0, show_default=True, help="Seconds to wait for READY.")
@click.option(
    "--hold",
    type=Seconds(0, 3600),
    default=0.0,
    help="With --until-ready: keep spinning this many seconds after READY, then stop.",
)
@view_option
@json_option
@pass_options
@with_spin_range
def spin(options, hz, sim_options, until_ready, timeout, hold, view_address):
    """Spin the ball to HZ (-{limit}..{limit}, negative = backspin), wait for READY, fire from the console.

    Shows the predicted distance to the second bounce (with its minmax spread) and a picture of
    the flight before spin-up, then live progress, then the measured speeds at READY with the
    prediction re-run at the measured spin. The console: f or Enter arms and fires (asks for
    y first), s stops, r spins up again, q quits. With no valve fitted it tells you when to open
    it by hand and records the moment. Every way out stops the motors.

    With --until-ready --json it prints one object: ready, time_to_ready_s, target_hz,
    measured_hz [A, B], predicted_distance_m, predicted_first_bounce_m, open_loop, verified.
    Without encoders (open loop) the speeds are the firmware's feed-forward estimates and READY
    only means settle_ms passed: open_loop is true, verified false, and the READY line says so.

    \b
    Examples:
      rig spin -10                              backspin 10 Hz, interactive
      rig --port emu:// spin 12                 on the emulated rig
      rig --json spin 10 --until-ready          scripted; exit 3 if not READY in 10 s
      rig spin -10 --until-ready --hold 30      keep it spinning 30 s
      rig spin 8 --profile physics --set mu=0.5 predict with other parameters
      rig spin -10 --view 0.0.0.0:8080          and show it on the projector
    """
    if hold and not until_ready:
        raise BadInput("--hold needs --until-ready (the console keeps spinning until you quit)")
    before = fc.forecast(hz, sim_options)
    if not options.json:
        click.echo(sim_options.spin_heading(hz))
        click.echo(wrap(f"predicted: {before.line()}"))
        click.echo(fc.picture(before.prediction))
    with live_view(view_address, f"rig spin {hz:+g}") as live, options.connect(observer=live.observer) as rig:
        rig.observer.prediction("set", before)
        run = SpinRun(rig, options, hz, sim_options, timeout)
        result, after = run.spin_up()
        if not result.ready:
            if options.json:
                emit_json(ready_json(result, before))
            raise run.not_ready(result)
        if until_ready:
            if options.json:
                emit_json(ready_json(result, after))
            if hold:
                run.hold(hold)
            return
        shots = _console(rig, run)
    if options.json:
        emit_json({**ready_json(result, after), "shots": [shot.as_dict() for shot in shots]})


def _console(rig, run):
    from spinrig.host.cli.output import Screen
    from spinrig.host.device.console import OperatorConsole
    from spinrig.host.device.keys import KeyReader

    def respin():
        result, _ = run.spin_up()
        if not result.ready:
            raise run.not_ready(result)

    with KeyReader() as keys:
        screen = Screen(Progress(enabled=True), results_to_stdout=not run.options.json)
        return OperatorConsole(rig, keys, run.target_hz, screen, respin).run()
