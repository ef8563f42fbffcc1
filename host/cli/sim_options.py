"""The simulation's shared click options: --model/--aero/--profile/--set, and the spin and distance types.

    @click.command(cls=SignedArgsCommand)        # params.py: lets `rig spin -10` take -10 as an argument
    @click.argument("spin", type=SPIN_HZ)
    @model_options                               # the command gets sim_options: spinrig.sim SimOptions
    def spin(spin, sim_options):
        sim.predict(spin, **sim_options.kwargs())

Every bad value becomes click.BadParameter: one line, exit 2.
"""

import functools
import math

import click

from spinrig.host.device.replies import SPIN_LIMIT_HZ
from spinrig.sim import params as P
from spinrig.sim.aero import AERO, DEFAULT_AERO
from spinrig.sim.options import SimOptions
from spinrig.sim.profiles import DEFAULT_PROFILE, MODELS, ProfileError, check_new_name, list_profiles, load_profile


def with_spin_range(documented):
    """Fills `{limit}` in a command's (or class's) docstring with the rig's spin limit in Hz (the
    spec's SPIN range); put it right above the function, below @click.command."""
    documented.__doc__ = documented.__doc__.replace("{limit}", f"{SPIN_LIMIT_HZ:g}")
    return documented


def _number(text):
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(text)
    return value


class SpinHz(click.ParamType):
    """A spin in Hz within the rig's range, negative = backspin."""

    name = "HZ"

    def __init__(self, limit=SPIN_LIMIT_HZ):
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


@with_spin_range
class SpinList(click.ParamType):
    """Comma-separated spin settings in Hz, each checked like `rig spin HZ` (-{limit}..{limit})."""

    name = "HZ,HZ,..."

    def __init__(self, repeat_hint=""):
        self.repeat_hint = repeat_hint

    def convert(self, value, param, ctx):
        if isinstance(value, (list, tuple)):
            return list(value)
        parts = [p.strip() for p in str(value).split(",")]
        if not all(parts):
            self.fail(f"{value!r}: give spins separated by commas, e.g. -12,-7,0,7,12", param, ctx)
        spins = [float(SpinHz().convert(p, param, ctx)) for p in parts]
        if len(set(spins)) != len(spins):
            self.fail(f"{value!r} lists a spin twice: list each once{self.repeat_hint}", param, ctx)
        return spins


class Distance(click.ParamType):
    """A distance in the one notation of the whole tool: 3.3, 3,3, 330cm, 3300mm, px:P/ruler:R (measure.py)."""

    name = "METRES"

    def convert(self, value, param, ctx):
        from spinrig.host.experiment.measure import EntryError, parse_distance

        if isinstance(value, (int, float)):
            value = repr(float(value))
        try:
            return parse_distance(str(value))
        except EntryError as exc:
            self.fail(str(exc), param, ctx)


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


class NewProfileName(click.ParamType):
    """A name to save a user profile under: a file name, not a built-in profile's."""

    name = "PROFILE"

    def convert(self, value, param, ctx):
        try:
            return check_new_name(value)
        except ProfileError as exc:
            self.fail(str(exc), param, ctx)


SPIN_HZ = SpinHz()
DISTANCE_M = Distance()
ASSIGNMENT = Assignment()
PROFILE = ProfileName()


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
        default=DEFAULT_AERO,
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
