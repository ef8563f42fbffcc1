"""The host's one error hierarchy: every error the user can act on is a RigError whose str() is the line shown.

The exit code each class means is not here: host/cli/exitcodes.py maps classes to codes in one table.

    RigError
    ├── BadInput           a value, name or file the user gave is wrong (a typed entry: EntryError)
    ├── NotReadyInTime     the rig did not reach READY within the timeout
    ├── NotMeasured        a good video in which nothing could be measured (no ball)
    ├── Unreachable        no port, no HELLO, the link was lost
    ├── DeviceFault        the rig latched a fault or an emergency stop
    ├── DeviceError        the device refused or failed a request
    │   ├── NakError, DeviceTimeout, LinkError, ProtocolMismatch, UnsupportedRequest
    ├── EmulatorError      the emulated rig failed or is not built (EmulatorNotBuilt), or refused
    │                      a file it must not use (EmulatorRefused, also a BadInput)
    └── ShotLogError       the shot log or a session in it (NoShotLog, SessionExists)
"""

# What an interrupted command did to the motors (the motion tracker notes it on the exception).
MOTORS_STOPPED = "motors stopped"
MOTORS_LEASE = "motors not confirmed stopped: the rig's lease stops them"


class RigError(Exception):
    """An error the user can act on: `str()` is the one line shown."""


class BadInput(RigError):
    """Bad input: an out-of-range value, a malformed option, no or several rigs found."""


class SimulationRefused(BadInput):
    """The simulation refused a request (a ball that never comes down, a spin that is no number),
    raised where it happens and worded once, by the command line (`simulation: ...`). `where` is
    the command, when the command line knows it."""

    def __init__(self, reason, where: str = ""):
        super().__init__(str(reason))
        self.where = where


class NotReadyInTime(RigError):
    """The rig did not reach READY in time."""


class NotMeasured(RigError):
    """A readable input in which the measurement failed: a video without a moving ball."""


class Unreachable(RigError):
    """No device, no HELLO, a lost connection."""


class DeviceFault(RigError):
    """The device latched a fault or an emergency stop."""


class DeviceError(RigError):
    """Anything the device did (or failed to do) that ends a request."""


class NakError(DeviceError):
    """The device refused a request; name/code/description come from the spec's error table."""

    def __init__(self, name: str, code: int = 0, description: str = "", request: str | None = None):
        super().__init__(name, code, description, request)
        self.name, self.code, self.description, self.request = name, code, description, request

    def __str__(self) -> str:
        head = f"{self.request} refused" if self.request else "refused"
        return f"{head}: {self.name} ({self.code}): {self.description}".rstrip(": ")


class DeviceTimeout(DeviceError):
    """No reply within the timeout, retransmits included."""


class LinkError(DeviceError):
    """The port failed (cable pulled, emulator gone): nothing more can be sent or received."""


class ProtocolMismatch(DeviceError):
    """The firmware speaks another protocol major version; str() says what to do."""


class UnsupportedRequest(DeviceError):
    """The request is newer than the protocol minor the firmware speaks: refused before sending."""


class EmulatorError(RigError, RuntimeError):
    """The emulated rig's harness failed, refused a command, or went away."""


class EmulatorNotBuilt(EmulatorError):
    """The harness binary or the firmware image has not been built yet."""


class EmulatorRefused(BadInput, EmulatorError):
    """A file given to the emulated rig that it must not use (an EEPROM file it would overwrite,
    an image that is not AVR firmware): bad input."""


class ShotLogError(RigError):
    """A shot-log problem the user must fix: the file, or a session name in it."""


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
