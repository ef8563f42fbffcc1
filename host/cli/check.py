"""`rig check`: the guided first bring-up — finds wiring mistakes, names the fix, saves the right config."""

import sys

import click

import spinrig.host.device.bringup as bringup
from spinrig.host.cli.exitcodes import CHECK_FAILED, OK
from spinrig.host.cli.main import json_option, pass_options
from spinrig.host.cli.output import Progress, emit_json, table

YES, NO = ("y", "yes"), ("n", "no")
ASK_TRIES = 3


class Operator:
    """The person at the rig, as `ask` for the checks: a question on stderr, one answer per stdin line.

    Permissions (fire the valve, save the config) are granted by --yes without asking. An
    observation is always asked; when stdin has ended, --yes assumes what a healthy rig shows
    (the question is listed in `assumed`), and without it the answer is None (the check is
    SKIPPED); so is a request to act (turn a half-sphere by hand), whatever --yes says. On a pipe each question goes out as a line of its own, so a script can answer it.
    """

    def __init__(self, yes, stdin=None, stderr=None):
        self.yes = yes
        self.stdin = stdin or sys.stdin
        self.stderr = stderr or sys.stderr
        self.assumed = []
        self.ended = False

    def __call__(self, question):
        if question.confirm and self.yes:
            return True
        for _ in range(ASK_TRIES):
            line = self._read(f"? {question.text} [y/n] ")
            if line is None:
                break
            word = line.strip().lower()
            if word in YES or word in NO:
                return word in YES
            self.stderr.write("  answer y or n\n")
        if self.yes and not question.confirm and question.healthy is not None:
            self.assumed.append(question.key)
            return question.healthy
        return False if question.confirm else None

    def _read(self, prompt):
        if self.ended:
            return None
        tty = self.stdin.isatty()
        self.stderr.write(prompt if tty else prompt.rstrip() + "\n")
        self.stderr.flush()
        line = self.stdin.readline()
        if not line:
            self.ended = True
            if tty:
                self.stderr.write("\n")
            return None
        return line


def _only(ctx, param, value):
    if value is None:
        return bringup.CHECKS
    names = [n.strip() for n in value.split(",") if n.strip()]
    unknown = [n for n in names if n not in bringup.CHECKS]
    if unknown or not names:
        raise click.BadParameter(
            f"{unknown[0] if unknown else value!r} is not a check; choose from {', '.join(bringup.CHECKS)}"
        )
    return tuple(names)


def summary(results):
    rows = [[r.name, r.result, r.detail] for r in results]
    lines = [table(rows, ["check", "result", "detail"], align=["<", "<", "<"])]
    fixes = [(r.name, fix) for r in results if r.result == bringup.FAIL for fix in r.fixes]
    if fixes:
        lines.append("")
        lines += [f"fix ({name}): {fix}" for name, fix in fixes]
    return "\n".join(lines)


def closing_line(results):
    skipped = [r.name for r in results if r.result == bringup.SKIPPED]
    if any(r.result == bringup.FAIL for r in results):
        return "a check failed: fix it and run `rig check` again"
    if skipped:
        return f"nothing failed; skipped: {', '.join(skipped)} (see above)"
    return "all checks passed: next, `rig tune`"


@click.command()
@click.option("--yes", "-y", is_flag=True, help="Fire the valve and save the config found without asking.")
@click.option(
    "--only",
    callback=_only,
    metavar="CHECK[,CHECK...]",
    help=f"Run only these checks ({', '.join(bringup.CHECKS)}); they still run in that order.",
)
@click.option(
    "--duty",
    type=click.IntRange(bringup.CHECK_DUTY_MIN_PM, bringup.CHECK_DUTY_MAX_PM),
    default=bringup.CHECK_DUTY_PM,
    show_default=True,
    help="Duty (permille) of the single-motor pulses.",
)
@json_option
@pass_options
def check(options, yes, only, duty):
    """First bring-up: find the wiring mistakes, say how to fix each, save the right config.

    \b
    link       HELLO, versions, config source, reset cause, boot count, link counters
    encoders   with the motors off, the encoders must not count (noise, missing pull-up)
    valve      if valve_pin is set: one pulse with the motors off; you say if it clicked
    motors     each motor alone, a short low-duty pulse (MOTOR): its own encoder must count,
               the other not (swapped wires), not at full speed (the ENA/ENB jumper left on);
               no pulses at all: you say whether it turned (dead encoder, or no motor supply)
    direction  a gentle topspin; you say for each half-sphere whether its top moves forward,
               towards the court; a wrong one sets invert_a / invert_b (saved after you confirm)
    ppr        motors off, you turn each half-sphere 3 times by hand: its encoder must read 3
               turns, else enc_ppr is wrong for the discs (the right one saved after you confirm)

    Questions go to stderr and are answered y or n, one line each, also from a pipe. With
    --yes the valve is fired and the config saved without asking; questions about what you
    see are still asked, and once stdin has ended --yes takes what a healthy rig shows (but
    turns nothing by hand: ppr is then SKIPPED).
    The motors never get more than --duty (at most 30 %) or the gentle spin; every way out
    (Ctrl-C too) stops them. Ends with the table: PASS / FAIL / SKIPPED and a fix per FAIL.
    Exit 0 when nothing failed, 3 when a check failed, 4 when the rig cannot be reached.

    \b
    Examples:
      rig check
      rig check --only motors,direction
      printf 'y\\ny\\n' | rig check --yes          the answers from a pipe
      rig --port emu://?wiring=reversed_b check   the emulated rig with a reversed motor
    """
    operator = Operator(yes)
    progress = Progress(enabled=not options.json)
    with options.connect() as rig:
        run = bringup.Bringup(rig, operator, duty_pm=duty, say=progress.note)
        results = run.run(only)
    failed = any(r.result == bringup.FAIL for r in results)
    if options.json:
        emit_json(
            {
                "passed": not failed,
                "checks": [r.as_dict() for r in results],
                "changes": {k: new for k, (_, new) in run.changes.items()},
                "saved": run.saved,
                "assumed": operator.assumed,
            }
        )
    else:
        click.echo(summary(results))
        if operator.assumed:
            click.echo(f"\nassumed (--yes, no answer on stdin): {', '.join(operator.assumed)}")
        if run.changes:
            listed = ", ".join(f"{k} {old} → {new}" for k, (old, new) in run.changes.items())
            click.echo(f"\nconfig: {listed} {'saved to EEPROM' if run.saved else 'NOT saved'}")
        click.echo("\n" + closing_line(results))
    return CHECK_FAILED if failed else OK
