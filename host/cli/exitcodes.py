"""The one place that turns every error reaching the command line into one line plus an exit code."""

import re
import sys
import traceback

import click

from spinrig.host.base.errors import (
    INTERNAL,
    INTERRUPTED,
    NAK_EXIT_CODES,
    NAK_FIXES,
    UNREACHABLE,
    RigError,
    Terminated,
    lost_link_line,
)


def _interrupted(head, exc):
    """`interrupted: motors stopped` only when a STOP was sent; plain `interrupted` when nothing moved."""
    motors = getattr(exc, "rig_motors", None)
    return f"{head}: {motors}" if motors else head


def _client_module():
    try:
        import spinrig.host.device.client as client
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
    message, code = describe(exc)
    if verbose and not isinstance(exc, (click.ClickException, KeyboardInterrupt, click.Abort, Terminated)):
        traceback.print_exception(exc, file=stream)
    prefix = "" if message.startswith("rig") else "rig: "
    print(prefix + " ".join(message.split()), file=stream, flush=True)
    return code
