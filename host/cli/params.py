"""click parameter types of the `rig` CLI: ports, baud rates, durations, session names (each rejects bad input in one
line), and the command class that takes negative numbers as arguments."""

import contextlib
import importlib
import math
import re
from pathlib import Path

import click

_NUMBER = r"(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?"
_NEGATIVE_NUMBER = re.compile(rf"^-{_NUMBER}(,[-+]?{_NUMBER})*$")  # -10, or a list starting with one: -10,0,10
STANDARD_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 250000, 500000, 1000000)


def _known_url_schemes():
    import serial

    from spinrig.host.emulator.harness import register

    register()  # emu://
    return serial.protocol_handler_packages


def _scheme_known(scheme):
    for package in _known_url_schemes():
        try:
            importlib.import_module(f"{package}.protocol_{scheme}")
        except ImportError:
            continue
        return True
    return False


class PortType(click.ParamType):
    """A device path (/dev/ttyACM0, COM3) or a pyserial URL (socket://, rfc2217://, loop://, emu://)."""

    name = "PORT"

    def convert(self, value, param, ctx):
        value = str(value).strip()
        if not value:
            self.fail("empty port: give a device such as /dev/ttyACM0 or a URL such as emu://", param, ctx)
        match = re.match(r"^([A-Za-z][A-Za-z0-9+.-]*)://", value)
        if match and not _scheme_known(match.group(1).lower()):
            self.fail(
                f"{value!r}: unknown URL scheme {match.group(1)!r}; use a device path, "
                "socket://HOST:PORT, rfc2217://HOST:PORT, loop:// or emu://",
                param,
                ctx,
            )
        return value


class BaudType(click.ParamType):
    """A positive integer bit rate; the rig's firmware speaks 115200."""

    name = "BAUD"

    def convert(self, value, param, ctx):
        if isinstance(value, int):
            baud = value
        else:
            try:
                baud = int(str(value).strip())
            except ValueError:
                self.fail(f"{value!r} is not a bit rate: try 115200", param, ctx)
        if baud <= 0:
            self.fail(f"{baud} is not a bit rate: try 115200", param, ctx)
        if baud not in STANDARD_BAUDS:
            self.fail(
                f"{baud} is not a standard rate ({', '.join(map(str, STANDARD_BAUDS))}): "
                "the rig's firmware speaks 115200",
                param,
                ctx,
            )
        return baud


class FiniteRange(click.FloatRange):
    """click's FloatRange that also refuses nan and inf (which compare as inside any range)."""

    def convert(self, value, param, ctx):

        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return number


class Seconds(click.ParamType):
    """A duration in seconds within [minimum, maximum]; accepts a unit suffix `s` or `ms`."""

    name = "SECONDS"

    def __init__(self, minimum=0.0, maximum=3600.0):
        self.minimum, self.maximum = minimum, maximum

    def convert(self, value, param, ctx):
        if isinstance(value, (int, float)):
            seconds = float(value)
        else:
            match = re.fullmatch(r"\s*([-+]?\d+(?:\.\d*)?|[-+]?\.\d+)\s*(ms|s)?\s*", str(value))
            if not match:
                self.fail(f"{value!r} is not a duration: give seconds, e.g. 5 or 2.5s or 800ms", param, ctx)
            seconds = float(match.group(1)) / (1000.0 if match.group(2) == "ms" else 1.0)
        if not self.minimum <= seconds <= self.maximum:
            self.fail(f"{value} is out of range: give {self.minimum:g} to {self.maximum:g} s", param, ctx)
        return seconds


def _motor_duty_max_pm():
    from spinrig.protocol import REQUESTS

    return next(f.max for f in REQUESTS["MOTOR"].args if f.name == "duty_pm")


class DutyList(click.ParamType):
    """Comma-separated duty levels in permille of full drive, each within (0, MOTOR's duty_pm
    maximum], rising (the fit uses the rising steps between levels), each once."""

    duty_max_pm = _motor_duty_max_pm()  # the spec's MOTOR duty_pm range: 1000 permille

    name = "PERMILLE,..."

    def convert(self, value, param, ctx):
        if isinstance(value, (list, tuple)):
            return list(value)
        try:
            levels = [int(part) for part in str(value).split(",") if part.strip()]
        except ValueError:
            self.fail(f"{value!r}: give integers in permille, e.g. 200,350,500,650", param, ctx)
        if len(levels) < 2 or any(not 0 < level <= self.duty_max_pm for level in levels):
            self.fail(f"{value!r}: give at least two levels between 1 and {self.duty_max_pm} permille", param, ctx)
        if len(set(levels)) != len(levels):
            self.fail(f"{value!r} lists a level twice: give each level once, e.g. 200,350,500", param, ctx)
        if levels != sorted(levels):
            rising = ",".join(map(str, sorted(levels)))
            self.fail(f"{value!r}: give the levels rising (the fit uses the rising steps), e.g. {rising}", param, ctx)
        return levels


PORT = PortType()
BAUD = BaudType()


class RulerLength(click.ParamType):
    """The distance between two ruler marks in the tool's distance notation: 3, 3,0, 300cm, 3000mm
    (`rig measure video --ruler-m`, a session's --video-ruler-m, the px:P/ruler:R entries' --ruler-m)."""

    name = "METRES"
    LOW_M, HIGH_M = 0.01, 20.0

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        from spinrig.host.experiment.measure import EntryError, parse_distance

        text = str(value).strip()
        try:
            metres = None if text.lower().startswith("px:") else parse_distance(text)
        except EntryError:
            metres = None
        if metres is None or not (self.LOW_M <= metres <= self.HIGH_M):
            self.fail(
                f"{text!r}: give the distance between the two marks, {self.LOW_M * 100:g} cm to {self.HIGH_M:g} m, "
                "in m or with its unit (3, 3,0, 300cm, 3000mm)",
                param,
                ctx,
            )
        return metres


RULER_LENGTH = RulerLength()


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


class SessionName(click.ParamType):
    """The name of a session already in the log, looked up as given (exact match).

    Names made by an older spinrig may break today's rule for new names (spaces, symbols):
    they are still found, so they can be shown, renamed, exported, deleted and reported.
    """

    name = "NAME"


class NewSessionName(click.ParamType):
    """A name for a new session, usable as a file name: letters, digits, '.', '_', '-' (the shot log's own check)."""

    name = "NAME"

    def convert(self, value, param, ctx):
        from spinrig.host.base.errors import ShotLogError
        from spinrig.host.experiment.limits import check_name

        try:
            return check_name(value, "name")
        except ShotLogError as exc:
            self.fail(str(exc).removeprefix("name: "), param, ctx)


SESSION = SessionName()
NEW_SESSION = NewSessionName()
db_option = click.option(
    "--db",
    type=click.Path(dir_okay=False, path_type=Path),
    envvar="RIG_DB",
    show_envvar=True,
    help="Shot log file (default: $XDG_DATA_HOME/spinrig/shots.sqlite3).",
)


class OutputFile(click.ParamType):
    """A file a command will write: not empty, its folder exists, and it can be created there.

    Checked when the command line is read, before any work starts; the probe leaves nothing
    behind (an existing file is opened for appending, a new one is created and removed).
    """

    name = "FILE"

    def __init__(self, allow_dash=False):
        self.allow_dash = allow_dash

    def convert(self, value, param, ctx):
        if isinstance(value, Path):
            return value
        text = str(value)
        if not text.strip():
            self.fail("empty file name: give a file to write", param, ctx)
        if self.allow_dash and text == "-":
            return Path("-")
        path = Path(text)
        try:
            path.stat()
        except FileNotFoundError:
            pass
        except OSError as exc:  # a name too long, a folder that is a file ...
            self.fail(f"cannot write {text}: {exc.strerror or exc}", param, ctx)
        if path.is_dir():
            self.fail(f"{text} is a folder: give a file name inside it", param, ctx)
        folder = path.parent
        if not folder.is_dir():
            self.fail(f"folder {folder} does not exist: create it first or give another path", param, ctx)
        existed = path.exists()
        try:
            with open(path, "ab" if existed else "xb"):
                pass
        except OSError as exc:
            self.fail(f"cannot write {text}: {exc.strerror or exc}", param, ctx)
        if not existed:
            with contextlib.suppress(OSError):
                path.unlink()
        return path
