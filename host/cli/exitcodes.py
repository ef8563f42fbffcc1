"""The one place that turns every error reaching the command line into one line plus an exit code.

The error classes (host/base/errors.py) carry no exit codes: EXIT_CODES below is the one table.
"""

import contextlib
import re
import sys
import traceback

import click

from spinrig.host.base.errors import (
    BadInput,
    DeviceError,
    DeviceFault,
    DeviceTimeout,
    EmulatorError,
    LinkError,
    NakError,
    NotMeasured,
    NotReadyInTime,
    ProtocolMismatch,
    RigError,
    ShotLogError,
    SimulationRefused,
    Terminated,
    Unreachable,
    UnsupportedRequest,
    lost_link_line,
)
from spinrig.host.base.text import shown
from spinrig.host.cli.output import end_live_lines
from spinrig.protocol import ProtocolError

# The documented exit codes (README, `rig --help`).
OK = 0
INTERNAL = 1  # an unexpected error: a bug; -v shows the traceback
USAGE = 2  # bad input: unknown option, out-of-range value, malformed --set, port choice
NOT_READY = 3  # the rig did not reach READY in time
CHECK_FAILED = 3  # `rig check`: a bring-up check failed (the rig is not ready for use either)
UNREACHABLE = 4  # no device, no HELLO, lost connection, protocol mismatch
DEVICE_FAULT = 5  # the device latched a fault or an emergency stop
INTERRUPTED = 130  # Ctrl-C (128 + SIGINT); SIGTERM/SIGHUP give 128 + their number

EXIT_CODES_HELP = (
    "Exit codes: 0 ok, 2 bad input, 3 not READY in time, 4 device unreachable / no HELLO / "
    "protocol mismatch, 5 device fault or E-stop, 130 interrupted (motors stopped if they ran)."
)

# Error class -> exit code, the first class the error is an instance of decides (most specific
# first). A NAK's code depends on which error the device named: NAK_EXIT_CODES.
EXIT_CODES = (
    (BadInput, USAGE),
    (ProtocolError, USAGE),  # a request the spec does not allow, refused before it was sent
    (ShotLogError, USAGE),
    (NotReadyInTime, NOT_READY),
    (NotMeasured, NOT_READY),  # `rig measure video`: the file is fine, the measurement failed
    (Unreachable, UNREACHABLE),
    (DeviceFault, DEVICE_FAULT),
    (DeviceError, UNREACHABLE),  # no reply, link lost, protocol mismatch, a request too new
    (EmulatorError, UNREACHABLE),
    (RigError, INTERNAL),
)

# NAK error names (protocol/spec.toml [[errors]]) by the exit code they mean for the user.
NAK_EXIT_CODES = {
    "FAULT_LATCHED": DEVICE_FAULT,
    "ESTOP_LATCHED": DEVICE_FAULT,
    "EEPROM": DEVICE_FAULT,
    "OUT_OF_RANGE": USAGE,
    "BAD_ARGUMENT": USAGE,
    "UNKNOWN_KEY": USAGE,
    "NO_ENCODERS": USAGE,
    "WRONG_STATE": USAGE,
    "NOT_ARMED": USAGE,
    "NOT_READY": USAGE,
}

# What the user can do about a NAK, by its error name.
NAK_FIXES = {
    "FAULT_LATCHED": "see `rig status`, fix the cause, then `rig clear`",
    "ESTOP_LATCHED": "make the rig safe, then `rig clear`",
    "WRONG_STATE": "stop the motors first (`rig stop`)",
    "NO_ENCODERS": "fit encoders and set `rig config set enc_ppr 20`",
    "EEPROM": "the Uno's EEPROM may be worn: retry, then replace the board",
    "UNKNOWN_MESSAGE": "the firmware is older than this host: run `rig flash`",
}


def exit_code(exc):
    """The exit code of a RigError, from EXIT_CODES (and NAK_EXIT_CODES for a refused request)."""
    if isinstance(exc, NakError):
        return NAK_EXIT_CODES.get(exc.name, UNREACHABLE)
    return next(code for cls, code in EXIT_CODES if isinstance(exc, cls))


@contextlib.contextmanager
def simulation_errors():
    """The simulation's refusals (a ball that never lands, a fit the data cannot determine, a
    profile that cannot be saved, no matplotlib) as one line naming the command, exit 2."""
    from spinrig.sim import FitError, ProfileError
    from spinrig.sim.plots import PlottingUnavailable

    where = click.get_current_context().command_path
    try:
        yield
    except SimulationRefused as exc:
        exc.where = exc.where or where
        raise
    except (FitError, ProfileError, PlottingUnavailable) as exc:
        raise BadInput(f"{where}: {exc}") from None
    except ValueError as exc:
        raise SimulationRefused(exc, where) from None


def simulation_line(exc):
    """The one wording of a simulation's refusal: `rig predict: simulation: ...`."""
    return f"{exc.where or 'rig'}: simulation: {exc}"


def _interrupted(head, exc):
    """`interrupted: motors stopped` only when a STOP was sent; plain `interrupted` when nothing moved."""
    motors = getattr(exc, "rig_motors", None)
    return f"{head}: {motors}" if motors else head


def _nak_line(exc):
    head = f"device refused {exc.request}: {exc.name}" if exc.request else f"device refused: {exc.name}"
    description = exc.description or ""
    line = f"{head} ({description.rstrip('.')})" if description else head
    fix = NAK_FIXES.get(exc.name)
    return f"{line}: {fix}" if fix else line


def _rig_error_line(exc):
    """The line for a RigError: its own text, except where the device's words need the fix added."""
    if isinstance(exc, NakError):
        return _nak_line(exc)
    if isinstance(exc, DeviceTimeout):
        return f"no reply from the rig ({exc}): check the cable and --port"
    if isinstance(exc, LinkError):
        return lost_link_line(exc)
    if isinstance(exc, DeviceError) and not isinstance(exc, (ProtocolMismatch, UnsupportedRequest)):
        return f"device error: {exc}"
    return str(exc)


def describe(exc):
    """(one-line message, exit code) for any exception that reaches the command line."""
    if isinstance(exc, SimulationRefused):
        return simulation_line(exc), exit_code(exc)
    if isinstance(exc, (RigError, ProtocolError)):
        return _rig_error_line(exc), exit_code(exc)
    if isinstance(exc, click.exceptions.UsageError):
        return _usage_line(exc), exc.exit_code
    if isinstance(exc, click.ClickException):
        return exc.format_message(), exc.exit_code
    if isinstance(exc, Terminated):
        return _interrupted(f"terminated by signal {exc.signum}", exc), 128 + exc.signum
    if isinstance(exc, (KeyboardInterrupt, click.Abort)):
        return _interrupted("interrupted", exc), INTERRUPTED
    import serial

    if isinstance(exc, serial.SerialException):
        return f"serial port: {exc}: check the cable, or choose another port (`rig ports`)", UNREACHABLE
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"internal error: {type(exc).__name__}: {first} (rerun with -v for the traceback)", INTERNAL


def _usage_line(exc):
    """click's usage errors as one line: `rig spin: <problem> (see `rig spin --help`)`."""
    ctx = exc.ctx
    where = ctx.command_path if ctx is not None else "rig"
    _name_env_var_only_if_used(exc)
    message = _plain_range(" ".join(exc.format_message().split()))
    if message.endswith(".") and not message.endswith(".."):
        message = message[:-1]  # the hint in parentheses ends the sentence
    return f"{where}: {message} (see `{where} --help`)"


# click's IntRange/FloatRange say "5 is not in the range 1<=x<=100."; say it in words
_CLICK_RANGE = re.compile(
    r"is not in the range (?:(?P<low>[-\d.e+]+)(?P<lop><=?)x)?(?:(?P<hop><=?)(?P<high>[-\d.e+]+)"
    r"|x(?P<gop>>=?)(?P<min>[-\d.e+]+))?"
)


def _plain_range(message):
    def words(m):
        if m["min"] is not None:
            return f"must be {'at least' if m['gop'] == '>=' else 'above'} {m['min']}"
        if m["low"] is not None and m["high"] is not None:
            return f"must be between {m['low']} and {m['high']}"
        if m["high"] is not None:
            return f"must be {'at most' if m['hop'] == '<=' else 'below'} {m['high']}"
        return m.group(0)

    return _CLICK_RANGE.sub(words, message)


def _name_env_var_only_if_used(exc):
    """click names an option's env var in every error about it ("Invalid value for '--port'
    (env var: 'RIG_PORT')"), which misleads a user who typed --port: keep it only for a value
    that came from the environment."""
    param, ctx = getattr(exc, "param", None), exc.ctx
    if (
        not isinstance(exc, click.BadParameter)
        or exc.param_hint is not None
        or ctx is None
        or not isinstance(param, click.Option)
        or param.name is None
    ):
        return
    if ctx.get_parameter_source(param.name) is not click.core.ParameterSource.ENVIRONMENT:
        exc.param_hint = click.Parameter.get_error_hint(param, ctx)


def report(exc, verbose=False, stream=None):
    """Print `exc` as one line on stderr (after its traceback with -v); return the exit code."""
    stream = stream or sys.stderr
    end_live_lines()  # a live status line would otherwise run into the message
    message, code = describe(exc)
    if verbose and not isinstance(exc, (click.ClickException, KeyboardInterrupt, click.Abort, Terminated)):
        traceback.print_exception(exc, file=stream)
    prefix = "" if message.startswith("rig") else "rig: "
    print(prefix + shown(" ".join(message.split())), file=stream, flush=True)
    return code
