"""`rig tune`: measure both motors through duty steps, fit feed-forward and PI gains, write them on request."""

import time
from dataclasses import dataclass

import click

import spinrig.host.device.tuning as tuning
from spinrig.host.base.errors import BadInput, DeviceFault
from spinrig.host.base.units import mhz_to_hz, ms_to_s
from spinrig.host.cli.main import json_option, pass_options
from spinrig.host.cli.output import Progress, emit_json, table
from spinrig.host.cli.params import DutyList, Seconds
from spinrig.host.device.spinning import latched_problem
from spinrig.protocol import CONFIG

MOTORS = ("a", "b")
DIRECTIONS = (("fwd", 1), ("rev", -1))
# telemetry period while measuring (restored afterwards): the fastest tel_ms allows (20 ms)
TUNE_TEL_S = ms_to_s(CONFIG["tel_ms"].min_nonzero)
REST_HZ = 0.3  # "stopped enough" before a step from rest
REST_WAIT_S = 6.0
SPEED_MARGIN = 0.85  # stay below this fraction of max_mhz (OVERSPEED fault)
DELAY_S = 0.02  # loop delay for the PI rule: one control tick plus speed averaging
SETTLE_CHUNK_S = 0.3
SETTLED_FRACTION = 0.003
SETTLED_FLOOR_HZ = 0.01


@dataclass
class Sample:
    t: float
    duty: tuple
    hz: tuple


class Recorder:
    """Collects TEL samples (duty and speed per motor) from the rig's event feed."""

    def __init__(self, rig):
        self.rig = rig

    def record(self, seconds, progress=None, label="", after=""):
        samples = []
        deadline = time.monotonic() + seconds
        while (remaining := deadline - time.monotonic()) > 0:
            self.rig.check_link()
            message = self.rig.events.get(min(0.1, remaining))
            if message is None:
                continue
            if message.name == "FAULT":
                raise latched_problem(self.rig.status()) or DeviceFault("the rig reported a fault")
            if message.name == "TEL":
                f = message.fields
                samples.append(
                    Sample(
                        time.monotonic(),
                        (f["duty_a_pm"], f["duty_b_pm"]),
                        (mhz_to_hz(f["meas_a_mhz"]), mhz_to_hz(f["meas_b_mhz"])),
                    )
                )
                if progress:
                    a, b = samples[-1].hz
                    progress.update(f"{label}  A {a:+6.2f} Hz  B {b:+6.2f} Hz  {after}".rstrip())
        if not samples:
            raise DeviceFault("no telemetry from the rig while tuning: check `rig config get tel_ms`")
        return samples


@dataclass
class DirectionRun:
    """What one direction's measurement gave, per motor: steady points and the step response."""

    name: str
    levels: list
    steady_hz: dict  # motor -> [|speed| per level]
    step: dict  # motor -> (duty samples, speed samples) over the rises between levels


class Tuner:
    """Drives MOTOR through the levels for both motors at once, one direction after the other."""

    def __init__(self, rig, levels, settle_s, progress):
        self.rig, self.levels, self.settle_s, self.progress = rig, levels, settle_s, progress
        self.recorder = Recorder(rig)
        self.max_hz = mhz_to_hz(rig.config_get("max_mhz")) * SPEED_MARGIN
        self.total_levels = len(levels) * len(DIRECTIONS)
        self.levels_begun = 0  # over both directions, for "level 3/10" on the live line

    def drive(self, duty):
        for index in range(len(MOTORS)):
            self.rig.motor(index, duty)

    def wait_for_rest(self):
        self.drive(0)
        deadline = time.monotonic() + REST_WAIT_S
        while time.monotonic() < deadline:
            samples = self.recorder.record(0.2, self.progress, "coasting to rest")
            if max(abs(v) for v in samples[-1].hz) < REST_HZ:
                return

    def settle(self, label):
        """Record until the speeds stop changing (or `settle_s` passes); the settled tail's mean per motor.

        Settled: the means of two successive SETTLE_CHUNK_S windows differ by less than
        SETTLED_FRACTION of the speed (plus SETTLED_FLOOR_HZ for slow speeds), on both motors.
        """
        previous, recorded = None, []
        deadline = time.monotonic() + self.settle_s
        while True:
            chunk = self.recorder.record(SETTLE_CHUNK_S, self.progress, label, self._time_left(deadline))
            recorded += chunk
            means = [tuning.steady_mean([s.hz[i] for s in chunk], tail_fraction=1.0)[0] for i in range(len(MOTORS))]
            settled = previous is not None and all(
                abs(m - p) < SETTLED_FRACTION * abs(m) + SETTLED_FLOOR_HZ for m, p in zip(means, previous)
            )
            if settled or time.monotonic() >= deadline:
                return [abs(m) for m in means], recorded
            previous = means

    def _time_left(self, deadline):
        """The most the measurement can still take: this level's settling plus every level to come."""
        later = (self.total_levels - self.levels_begun) * self.settle_s
        return f"at most {max(0.0, deadline - time.monotonic()) + later:.0f} s left"

    def run_direction(self, name, sign):
        """From rest up through the levels; the rises between levels are the step responses.

        Only rising steps are used: a falling one is slowed by the L298N's coasting. The rise
        from rest is left out of the response fit: at low speed the encoder gives few edges
        per control tick, so the measured speed lags.
        """
        self.wait_for_rest()
        self.rig.events.drain()
        steady = {m: [] for m in MOTORS}
        done_levels, rises = [], []
        for level in self.levels:
            self.drive(sign * level)
            self.levels_begun += 1
            speeds, recorded = self.settle(
                f"level {self.levels_begun}/{self.total_levels} ({name} {sign * level:+d} ‰)"
            )
            if done_levels:
                rises += recorded
            for motor, speed in zip(MOTORS, speeds):
                steady[motor].append(speed)
            done_levels.append(level)
            if max(speeds) > self.max_hz:
                self.levels_begun += len(self.levels) - len(done_levels)  # the levels left out
                break
        step = {m: ([s.duty[i] for s in rises], [s.hz[i] for s in rises]) for i, m in enumerate(MOTORS)}
        return DirectionRun(name, done_levels, steady, step)


@dataclass
class TuneResult:
    feed_forward: dict  # (motor, direction) -> FeedForward
    responses: dict  # (motor, direction) -> FirstOrder
    kp: float
    ki: float

    def config_values(self):
        """The config keys this result sets, in their units (ff slopes in 0.01 permille/Hz)."""
        values = {}
        for (motor, direction), ff in self.feed_forward.items():
            values[f"ff_offset_{motor}_{direction}"] = int(round(ff.offset_pm))
            values[f"ff_slope_{motor}_{direction}"] = int(round(ff.slope_pm_per_hz * 100))
        values["kp"] = int(round(self.kp))
        values["ki"] = int(round(self.ki))
        return values


def analyse(runs, closed_loop_tau_s, setpoint_weight):
    """Fit the feed-forward line and the first-order step response per motor and direction;
    PI gains for the mean plant with the firmware's setpoint weight (tuning.weighted_pi)."""
    feed_forward, responses = {}, {}
    for run in runs:
        for motor in MOTORS:
            ff = tuning.fit_feedforward(run.levels, run.steady_hz[motor])
            feed_forward[motor, run.name] = ff
            duty, hz = run.step[motor]
            if len(hz) >= 8:
                responses[motor, run.name] = tuning.fit_first_order(duty, hz, TUNE_TEL_S)
    if not responses:
        raise BadInput("no step response to fit: give at least two --levels")
    tau = sum(r.tau_s for r in responses.values()) / len(responses)
    gain = sum(1.0 / ff.slope_pm_per_hz for ff in feed_forward.values()) / len(feed_forward)
    kp, ki = tuning.weighted_pi(gain, tau, DELAY_S, closed_loop_tau_s, setpoint_weight)
    return TuneResult(feed_forward, responses, kp, ki)


def wait_motors_off(rig, timeout_s=5.0):
    """After STOP the duty ramps down through the slew limit; config writes need it at zero."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        status = rig.status()
        if status.state == "IDLE" and status.duty_pm == (0, 0):
            return
        time.sleep(0.05)


def clip_to_ranges(values):
    from spinrig.protocol import CONFIG

    return {name: max(CONFIG[name].min, min(CONFIG[name].max, value)) for name, value in values.items()}


def result_table(result, current):
    rows = []
    for (motor, direction), ff in result.feed_forward.items():
        response = result.responses.get((motor, direction))
        rows.append(
            [
                motor.upper(),
                direction,
                f"{ff.offset_pm:.1f}",
                f"{ff.slope_pm_per_hz:.2f}",
                f"{ff.rms_pm:.2f}",
                ff.points,
                f"{response.tau_s:.3f}" if response else "-",
                current.get(f"ff_offset_{motor}_{direction}", "?"),
                f"{current.get(f'ff_slope_{motor}_{direction}', 0) / 100:.2f}",
            ]
        )
    return table(
        rows, ["motor", "dir", "offset ‰", "slope ‰/Hz", "rms ‰", "points", "tau s", "now offset", "now slope"]
    )


def _confirm(question):
    """y/N from stdin; the end of input is a "no" said as such (Ctrl-C still interrupts)."""
    import sys

    click.echo(f"{question} [y/N]: ", nl=False, err=True)
    answer = sys.stdin.readline()
    if not answer:
        click.echo("", err=True)
        click.echo("no answer (end of input): nothing written; --yes writes without asking", err=True)
        return False
    return answer.strip().lower() in ("y", "yes")


@click.command()
@click.option(
    "--levels",
    type=DutyList(),
    default="200,300,400,500,600",
    show_default=True,
    help="Duty levels (permille) to measure, both directions.",
)
@click.option(
    "--settle",
    type=Seconds(0.6, 20),
    default=3.0,
    show_default=True,
    help="At most this many seconds per level for the speed to settle.",
)
@click.option(
    "--closed-loop-tau",
    type=Seconds(0.02, 5),
    default=0.1,
    show_default=True,
    help="Closed-loop time constant for kp by SIMC (smaller = stiffer); 0.1 s gives the "
    "firmware's tuned defaults on the emulated plant.",
)
@click.option("--yes", "-y", is_flag=True, help="Write the values without asking (scripts).")
@click.option("--no-save", is_flag=True, help="Write to the running config only, not to EEPROM.")
@json_option
@pass_options
def tune(options, levels, settle, closed_loop_tau, yes, no_save):
    """Measure the motors (encoders needed) and fit feed-forward and PI gains.

    Steps both motors together through the duty levels in each direction (MOTOR), takes the
    steady speed at each level, fits duty = offset + slope * speed per motor and direction,
    fits a first-order lag (gain K, time constant tau) to the step response, and suggests PI
    gains for the firmware's loop (feed-forward, kp on sp_weight_pm * target - speed):

    \b
      kp = tau / (K * (closed-loop tau + 0.02 s))       Skogestad's SIMC rule
      ki = max(kp / min(tau, 4 * (closed-loop tau + 0.02 s)),
               kp * (1 - b) * (1 + K * kp) / tau)        b = sp_weight_pm / 1000

    The second ki term lets the integrator make up the setpoint weight's kp*(1-b)*target within
    the time constant of the loop closed by P alone: less creeps to the target, more overshoots.
    Shows the table; writes the config (and saves it) only after you confirm, or with --yes.

    \b
    Examples:
      rig tune
      rig tune --levels 150,300,450,600 --settle 1.5
      rig --json tune --yes                     scripted: measure, write, save
    """
    progress = Progress(enabled=not options.json)
    with options.connect() as rig:
        if not rig.hello.encoders:
            raise BadInput("rig tune needs encoders (enc_ppr is 0): fit them and `rig config set enc_ppr 20`")
        problem = latched_problem(rig.status())
        if problem:
            raise problem
        current = rig.config_list()
        weight_pm = current.get("sp_weight_pm", 1000)  # a firmware without setpoint weighting: b = 1
        tel_ms = rig.set_tel_rate_for_a_while(TUNE_TEL_S)
        try:
            tuner = Tuner(rig, levels, settle, progress)
            runs = [tuner.run_direction(name, sign) for name, sign in DIRECTIONS]
        finally:
            if rig.link_alive():
                rig.stop()
                rig.restore_tel_rate(tel_ms)
        wait_motors_off(rig)
        progress.done()
        try:
            result = analyse(runs, closed_loop_tau, weight_pm / 1000.0)
        except ValueError as exc:  # the measurements do not fit a motor: say why
            raise BadInput(f"tune: {exc}") from exc
        values = clip_to_ranges(result.config_values())
        if not options.json:
            click.echo(result_table(result, current))
            click.echo(
                f"PI for closed-loop tau {closed_loop_tau:g} s, setpoint weight {weight_pm} ‰: "
                f"kp {values['kp']} ‰/Hz (now {current.get('kp')}), ki {values['ki']} ‰/(Hz·s) "
                f"(now {current.get('ki')})"
            )
        write = yes or (
            not options.json
            and _confirm(f"write these {len(values)} values to the rig{'' if no_save else ' and save them'}?")
        )
        if write:
            for name, value in values.items():
                rig.config_set(name, value)
            if not no_save:
                rig.config_save()
    if options.json:
        emit_json(
            {
                "values": values,
                "previous": {k: current.get(k) for k in values},
                "written": write,
                "sp_weight_pm": weight_pm,
                "closed_loop_tau_s": closed_loop_tau,
                "saved": write and not no_save,
                "fits": [
                    {
                        "motor": m,
                        "direction": d,
                        "offset_pm": ff.offset_pm,
                        "slope_pm_per_hz": ff.slope_pm_per_hz,
                        "rms_pm": ff.rms_pm,
                        "tau_s": getattr(result.responses.get((m, d)), "tau_s", None),
                    }
                    for (m, d), ff in result.feed_forward.items()
                ],
            }
        )
    elif write:
        click.echo("written" + ("" if no_save else " and saved to EEPROM"))
    else:
        click.echo("nothing written")
