"""The host's errors: what the user can act on, and the documented exit code each one means."""

# The documented exit codes (README, `rig --help`).
OK = 0
INTERNAL = 1  # an unexpected error: a bug; -v shows the traceback
USAGE = 2  # bad input: unknown option, out-of-range value, malformed --set, port choice
NOT_READY = 3  # the rig did not reach READY in time
UNREACHABLE = 4  # no device, no HELLO, lost connection, protocol mismatch
DEVICE_FAULT = 5  # the device latched a fault or an emergency stop
INTERRUPTED = 130  # Ctrl-C (128 + SIGINT); SIGTERM/SIGHUP give 128 + their number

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


def lost_link_line(cause, url=None):
    """The one line for a port that failed mid-session (cable pulled, emulator gone)."""
    where = f" on {url}" if url else ""
    reason = " ".join(str(cause).split()) or type(cause).__name__
    return f"lost the rig{where} ({reason}): its lease stops the motors; check the cable, then `rig status`"
