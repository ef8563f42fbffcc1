"""Exit codes of `rig` and the one place that turns every error into one line plus an exit code."""
import re
import sys
import traceback

import click

# The documented exit codes (README, `rig --help`).
OK = 0
INTERNAL = 1          # an unexpected error: a bug; -v shows the traceback
USAGE = 2             # bad input: unknown option, out-of-range value, malformed --set, port choice
NOT_READY = 3         # the rig did not reach READY in time
UNREACHABLE = 4       # no device, no HELLO, lost connection, protocol mismatch
DEVICE_FAULT = 5      # the device latched a fault or an emergency stop
INTERRUPTED = 130     # Ctrl-C (128 + SIGINT); SIGTERM/SIGHUP give 128 + their number

EXIT_CODES_HELP = (
    "Exit codes: 0 ok, 2 bad input, 3 not READY in time, 4 device unreachable / no HELLO / "
    "protocol mismatch, 5 device fault or E-stop, 130 interrupted (motors stopped if they ran)."
)

# What an interrupted command did to the motors (RigConnection notes it on the exception).
MOTORS_STOPPED = "motors stopped"
MOTORS_LEASE = "motors not confirmed stopped: the rig's lease stops them"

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


class RigError(Exception):
    """An error the user can act on: `str()` is the one line shown, `exit_code` the exit status."""

    exit_code = INTERNAL

    def __init__(self, message, exit_code=None):
        super().__init__(message)
        if exit_code is not None:
            self.exit_code = exit_code


class BadInput(RigError):
    exit_code = USAGE


class NotReadyInTime(RigError):
    exit_code = NOT_READY


class Unreachable(RigError):
    exit_code = UNREACHABLE


class DeviceFault(RigError):
    exit_code = DEVICE_FAULT


class Terminated(BaseException):
    """SIGTERM/SIGHUP arrived: unwinds like Ctrl-C, so the same cleanup stops the motors."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def note_motors(exc, motors):
    """Remember on an interrupting exception what leaving the rig did to the motors."""
    exc.rig_motors = motors


def _interrupted(head, exc):
    """`interrupted: motors stopped` only when a STOP was sent; plain `interrupted` when nothing moved."""
    motors = getattr(exc, "rig_motors", None)
    return f"{head}: {motors}" if motors else head


def lost_link_line(cause, url=None):
    """The one line for a port that failed mid-session (cable pulled, emulator gone)."""
    where = f" on {url}" if url else ""
    reason = " ".join(str(cause).split()) or type(cause).__name__
    return f"lost the rig{where} ({reason}): its lease stops the motors; check the cable, then `rig status`"


def _client_module():
    try:
        from spinrig.host import client
    except ImportError:
        return None
    return client


def _nak_line(exc):
    name = getattr(exc, "name", type(exc).__name__)
    description = getattr(exc, "description", "") or ""
    request = getattr(exc, "request", None)
    head = f"device refused {request}: {name}" if request else f"device refused: {name}"
    line = f"{head} ({description.rstrip('.')})" if description else head
    fix = NAK_FIXES.get(name)
    return (f"{line}: {fix}" if fix else line), NAK_EXIT_CODES.get(name, UNREACHABLE)


def describe(exc):
    """(one-line message, exit code) for any exception that reaches the command line."""
    if isinstance(exc, RigError):
        return str(exc), exc.exit_code
    if isinstance(exc, click.exceptions.UsageError):
        return _usage_line(exc), exc.exit_code
    if isinstance(exc, click.ClickException):
        return exc.format_message(), exc.exit_code
    if isinstance(exc, Terminated):
        return _interrupted(f"terminated by signal {exc.signum}", exc), 128 + exc.signum
    if isinstance(exc, (KeyboardInterrupt, click.Abort)):
        return _interrupted("interrupted", exc), INTERRUPTED
    client = _client_module()
    if client is not None:
        if isinstance(exc, client.NakError):
            return _nak_line(exc)
        if isinstance(exc, client.ProtocolMismatch):
            return str(exc), UNREACHABLE
        if isinstance(exc, client.DeviceTimeout):
            return f"no reply from the rig ({exc}): check the cable and --port", UNREACHABLE
        if isinstance(exc, client.LinkError):
            return lost_link_line(exc), UNREACHABLE
        if isinstance(exc, client.UnsupportedRequest):
            return str(exc), UNREACHABLE
        if isinstance(exc, client.DeviceError):
            return f"device error: {exc}", UNREACHABLE
    import serial
    if isinstance(exc, serial.SerialException):
        return f"serial port: {exc}: check the cable, or choose another port (`rig ports`)", UNREACHABLE
    if type(exc).__name__ in ("EmulatorNotBuilt", "EmulatorError"):
        return str(exc), UNREACHABLE
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"internal error: {type(exc).__name__}: {first} (rerun with -v for the traceback)", INTERNAL


def _usage_line(exc):
    """click's usage errors as one line: `rig spin: <problem> (see `rig spin --help`)`."""
    ctx = exc.ctx
    where = ctx.command_path if ctx is not None else "rig"
    _name_env_var_only_if_used(exc)
    message = _plain_range(" ".join(exc.format_message().split()))
    if message.endswith(".") and not message.endswith(".."):
        message = message[:-1]          # the hint in parentheses ends the sentence
    return f"{where}: {message} (see `{where} --help`)"


# click's IntRange/FloatRange say "5 is not in the range 1<=x<=100."; say it in words
_CLICK_RANGE = re.compile(r"is not in the range (?:(?P<low>[-\d.e+]+)(?P<lop><=?)x)?(?:(?P<hop><=?)(?P<high>[-\d.e+]+)"
                          r"|x(?P<gop>>=?)(?P<min>[-\d.e+]+))?")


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
    if not isinstance(exc, click.BadParameter) or exc.param_hint is not None or ctx is None \
            or not isinstance(param, click.Option) or param.name is None:
        return
    if ctx.get_parameter_source(param.name) is not click.core.ParameterSource.ENVIRONMENT:
        exc.param_hint = click.Parameter.get_error_hint(param, ctx)


def report(exc, verbose=False, stream=None):
    """Print `exc` as one line on stderr (after its traceback with -v); return the exit code."""
    stream = stream or sys.stderr
    message, code = describe(exc)
    if verbose and not isinstance(exc, (click.ClickException, KeyboardInterrupt, click.Abort, Terminated)):
        traceback.print_exception(exc, file=stream)
    prefix = "" if message.startswith("rig") else "rig: "
    print(prefix + " ".join(message.split()), file=stream, flush=True)
    return code
