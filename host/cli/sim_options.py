"""The simulation's shared click options: --model/--aero/--profile/--set, the SpinHz type, negative args.

    @click.command(cls=SignedArgsCommand)        # lets `rig spin -10` take -10 as an argument
    @click.argument("spin", type=SPIN_HZ)
    @model_options                               # the command gets sim_options: SimOptions
    def spin(spin, sim_options):
        sim.predict(spin, **sim_options.kwargs())

Every bad value becomes click.BadParameter: one line, exit 2.
"""

import functools
import math
import re
from dataclasses import dataclass, field

import click

from spinrig.sim import params as P
from spinrig.sim.aero import AERO
from spinrig.sim.profiles import DEFAULT_PROFILE, MODELS, ProfileError, list_profiles, load_profile

_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _number(text):
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(text)
    return value


class SpinHz(click.ParamType):
    """A spin in Hz within the rig's range, negative = backspin."""

    name = "HZ"

    def __init__(self, limit=P.SPIN_LIMIT_HZ):
        self.limit = limit

    def convert(self, value, param, ctx):
        try:
            spin = _number(value)
        except (TypeError, ValueError):
            self.fail(
                f"spin must be a number of Hz between {-self.limit:g} and {self.limit:g} "
                f"(negative = backspin), got {value!r}",
                param,
                ctx,
            )
        if abs(spin) > self.limit:
            self.fail(
                f"spin must be between {-self.limit:g} and {self.limit:g} Hz (negative = backspin), got {value}",
                param,
                ctx,
            )
        return spin


class Distance(click.ParamType):
    """A positive distance in metres."""

    name = "METRES"

    def convert(self, value, param, ctx):
        try:
            distance = _number(value)
        except (TypeError, ValueError):
            self.fail(f"distance must be a number of metres, got {value!r}", param, ctx)
        if distance <= 0:
            self.fail(f"distance must be positive (metres), got {value}", param, ctx)
        return distance


class Assignment(click.ParamType):
    """NAME=VALUE for a simulation parameter (sim/params.py): name, number and range checked."""

    name = "NAME=VALUE"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        name, sep, text = str(value).partition("=")
        name = name.strip()
        if not sep or not name:
            self.fail(f"expected NAME=VALUE (e.g. mu=0.4), got {value!r}; names: {', '.join(P.NAMES)}", param, ctx)
        try:
            number = _number(text)
        except ValueError:
            self.fail(f"{name}={text}: {text.strip()!r} is not a number", param, ctx)
        try:
            return name, P.check(name, number)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


class ProfileName(click.ParamType):
    """A profile that exists: built-in or in the user's profile folder."""

    name = "PROFILE"

    def convert(self, value, param, ctx):
        try:
            load_profile(value)
        except ProfileError as exc:
            self.fail(str(exc), param, ctx)
        return value

    def shell_complete(self, ctx, param, incomplete):
        from click.shell_completion import CompletionItem

        return [CompletionItem(name) for name in list_profiles() if name.startswith(incomplete)]


SPIN_HZ = SpinHz()
DISTANCE_M = Distance()
ASSIGNMENT = Assignment()
PROFILE = ProfileName()


@dataclass(frozen=True)
class SimOptions:
    """What the user chose with --model/--aero/--profile/--set."""

    model: str | None = None
    aero: str = "stepanek"
    profile: str = DEFAULT_PROFILE
    params: dict = field(default_factory=dict)

    def kwargs(self):
        """Keyword arguments for sim.predict / predict_many / uncertainty / aim."""
        return {"model": self.model, "aero": self.aero, "profile": self.profile, **self.params}

    def resolved_model(self):
        return self.model or load_profile(self.profile).model or "slide"


def model_options(command):
    """Add --model, --aero, --profile, --set NAME=VALUE; the command receives `sim_options`."""

    @click.option(
        "--model",
        type=click.Choice(MODELS),
        envvar="RIG_MODEL",
        show_envvar=True,
        help="Bounce law (essay: the essay's program).  [default: the profile's, else slide]",
    )
    @click.option(
        "--aero",
        type=click.Choice(tuple(AERO)),
        default="stepanek",
        envvar="RIG_AERO",
        show_default=True,
        show_envvar=True,
        help="Drag/lift coefficient set.",
    )
    @click.option(
        "--profile",
        type=PROFILE,
        default=DEFAULT_PROFILE,
        envvar="RIG_PROFILE",
        show_default=True,
        show_envvar=True,
        help="Parameter profile: rig (fitted), physics (essay), or your own.",
    )
    @click.option(
        "--set",
        "assignments",
        type=ASSIGNMENT,
        multiple=True,
        metavar="NAME=VALUE",
        help=f"Override a parameter (repeatable): {', '.join(P.NAMES)}.",
    )
    @functools.wraps(command)
    def wrapper(*args, model, aero, profile, assignments, **kwargs):
        options = SimOptions(model=model, aero=aero, profile=profile, params=dict(assignments))
        return command(*args, sim_options=options, **kwargs)

    return wrapper


class SignedArgsCommand(click.Command):
    """A command whose positional arguments may be negative numbers: `rig predict -10`.

    click would read "-10" as the short options -1 -0; such tokens are moved behind "--" with
    the other positionals (values of options, like `--from -16`, stay where they are).
    """

    def parse_args(self, ctx, args):
        takes_value = {
            name
            for p in self.get_params(ctx)
            if isinstance(p, click.Option) and not p.is_flag and not p.count
            for name in p.opts
        }
        options, positional = [], []
        tokens = iter(args)
        for token in tokens:
            if token == "--":
                positional.extend(tokens)
            elif _NEGATIVE_NUMBER.match(token) or not token.startswith("-") or token == "-":
                positional.append(token)
            else:
                options.append(token)
                value = next(tokens, None) if token in takes_value else None
                if value is not None:
                    options.append(value)
        return super().parse_args(ctx, options + (["--", *positional] if positional else []))
