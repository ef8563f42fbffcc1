"""Hold the rig safely: open the port, HELLO, keepalive, and stop the motors on every way out.

The motors spin only while `rig` holds the rig. Every exit from a `with RigConnection(...)`
block — normal return, `q`, Ctrl-C, SIGTERM/SIGHUP (turned into the same unwinding), any
exception — sends STOP if this process commanded motion and the port still works. When the
port is gone (cable pulled, emulator killed) STOP cannot be sent; the firmware's host lease
(lease_ms) then stops the motors because the keepalive stopped with us.

While it holds a device port, a lock file names this process and `rig stop --emergency` from
another terminal reaches it there (host.device.holder): the E-stop byte then goes out at once.
"""

import errno
import os
import signal
import sys
import threading
import warnings

import spinrig.host.base.errors as errors
import spinrig.host.device.ports as ports
from spinrig.host.base.units import ms_to_s
from spinrig.host.device.client import Client, ProtocolVersionWarning
from spinrig.host.device.events import EventFeed
from spinrig.host.device.motion import STOP_TIMEOUT_S
from spinrig.host.device.observer import NO_OBSERVER
from spinrig.host.device.tap import PortTap, stderr_frame_printer

HELLO_TIMEOUT_S = 6.0  # the Uno's bootloader runs 0.5-2 s after the port opens


class PortInUse(errors.Unreachable):
    """Another process has the port open: its flock (POSIX) or Windows' exclusive open refused us."""

    def __init__(self, url, pids):
        self.url, self.pids = url, list(pids)
        by = f" (by pid {', '.join(map(str, self.pids))})" if self.pids else ""
        super().__init__(f"{url} is in use{by}: another program holds the rig; end it, or use another port")


def _access_denied(exc) -> bool:
    """Windows' answer for a COM port another process has open: pyserial's SerialException
    wraps WinError 5 (PermissionError, "Access is denied") and carries no errno of its own (on
    POSIX a permission problem has errno EACCES and means the user may not open the device)."""
    text = str(exc)
    return exc.errno is None and ("Access is denied" in text or "PermissionError(13" in text)


def _pids_in_use(url, exc) -> list[int] | None:
    """The pids holding `url` when exc says it is in use (else None): the flock's holders, or the
    `rig` the port's holder file names (the only way to learn it on Windows)."""
    from spinrig.host.device.holder import holder_of

    if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK) and "exclusively lock" in str(exc):
        pids = ports.lock_holders(url)
    elif _access_denied(exc):
        pids = []
    else:
        return None
    if not pids and (found := holder_of(url)) is not None and found[0] != os.getpid():
        pids = [found[0]]
    return pids


def open_serial(url, baud, exclusive=True):
    """The pyserial port for a device path or URL; one-line errors naming the fix.

    URL schemes beyond pyserial's own (`emu://`) must be registered with pyserial first: the
    command line does it (spinrig.host.emulator.harness.register) before it connects.
    exclusive=False is for the E-stop byte only (send_estop_unlocked).
    """
    import serial

    try:
        # exclusive: a second program on the same port would mix its frames into ours (POSIX
        # flock; Windows opens COM ports exclusively anyway; URL transports ignore it).
        return serial.serial_for_url(url, baudrate=baud, timeout=0.05, write_timeout=1.0, exclusive=exclusive)
    except ValueError as exc:
        raise errors.BadInput(f"port {url}: {exc}") from exc
    except serial.SerialException as exc:
        pids = _pids_in_use(url, exc)
        if pids is not None:
            raise PortInUse(url, pids) from exc
        reason = os.strerror(exc.errno) if isinstance(exc.errno, int) else " ".join(str(exc).split())
        raise errors.Unreachable(
            f"cannot open {url}: {reason}: check the cable, or choose another port with --port (`rig ports` lists them)"
        ) from exc
    except errors.RigError:
        raise  # the emulated rig's own one-line errors (EmulatorNotBuilt ...)
    except (RuntimeError, OSError) as exc:
        raise errors.Unreachable(" ".join(str(exc).split())) from exc


def send_estop_unlocked(url, baud):
    """The E-stop byte on a port that another process holds and whose holder did not answer:
    the port opened without the exclusive lock (POSIX flock is advisory), the byte written, the
    port closed. Nothing is read (the other process reads the port), so nothing is confirmed.
    Windows refuses a second open of a COM port at all: PortInUse again."""
    from spinrig.protocol import ESTOP

    port = open_serial(url, baud, exclusive=False)
    try:
        port.write(ESTOP)
        port.flush()
    finally:
        port.close()


class SignalGuard:
    """SIGTERM and SIGHUP raise Terminated in the main thread, so `finally` blocks run as for Ctrl-C."""

    # Windows has no SIGHUP; its console's Ctrl-Break arrives as SIGBREAK
    SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP", "SIGBREAK") if hasattr(signal, name))

    def __init__(self):
        self._saved = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._saved[signum] = signal.signal(signum, self._raise)
        return self

    def __exit__(self, *exc):
        for signum, handler in self._saved.items():
            signal.signal(signum, handler)
        self._saved.clear()
        return False

    @staticmethod
    def _raise(signum, frame):
        raise errors.Terminated(signum)


class _InterruptsIgnored:
    """A second Ctrl-C (or SIGTERM) while the motors are being stopped must not abort the STOP."""

    def __init__(self):
        self._saved = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, *SignalGuard.SIGNALS):
                self._saved[signum] = signal.signal(signum, signal.SIG_IGN)
        return self

    def __exit__(self, *exc):
        for signum, handler in self._saved.items():
            signal.signal(signum, handler)
        return False


class RigConnection:
    """A connected rig for the duration of a `with` block (see the module docstring).

    Every request goes through the methods here; the client's motion tracker (motion.py) knows
    whether SPIN, MOTOR, ARM or FIRE left a STOP owed, and close() settles it.
    """

    def __init__(
        self,
        port=None,
        *,
        baud=115200,
        verbose=0,
        hello_timeout_s=HELLO_TIMEOUT_S,
        keepalive=True,
        frame_listener=None,
        estop_first=False,
        observer=None,
    ):
        """estop_first: the E-stop byte goes out the moment the port is open, before any handshake.
        observer: a RigObserver told of every device event and of what the drivers do (--view)."""
        self.requested_port = port
        self.baud = baud
        self.verbose = verbose
        self.hello_timeout_s = hello_timeout_s
        self.keepalive = keepalive
        self.frame_listener = frame_listener
        self.observer = observer or NO_OBSERVER
        self.url = None
        self.serial = None
        self.tap = None
        self._client = None
        self.events = None
        self.hello = None
        self.motors_after = None  # how close() left them: errors.MOTORS_* or None
        self.estop_first = estop_first
        self.holder = None
        self._signals = SignalGuard()

    # ---------------------------------------------------------------- lifetime

    def __enter__(self):
        self._signals.__enter__()
        try:
            self.url = ports.resolve(self.requested_port)
            self.serial = open_serial(self.url, self.baud)
            if self.estop_first:
                from spinrig.protocol import ESTOP

                self.serial.write(ESTOP)
                self.serial.flush()
            self.tap = PortTap(self.serial)
            if self.verbose:
                self.tap.add_listener(stderr_frame_printer())
            if self.frame_listener is not None:
                self.tap.add_listener(self.frame_listener)
            self._client = Client(self.tap)
            self._client.subscribe(self.observer.device_event)
            self.events = EventFeed(self._client)
            self._hold()
            self.hello = self._connect()
            self._restore_left_behind()
            self.observer.connected(self.hello, self.url)
            if self.keepalive:
                self._client.start_keepalive()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        if isinstance(exc, (KeyboardInterrupt, errors.Terminated)):
            errors.note_motors(exc, self.motors_after)
        return False

    def _connect(self):
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ProtocolVersionWarning)
                hello = self._client.connect(timeout=self.hello_timeout_s)
        except errors.DeviceTimeout as exc:
            raise errors.Unreachable(
                f"no HELLO from a rig on {self.url} within {self.hello_timeout_s:g} s: is the spinrig "
                "firmware on it (`rig flash`) and is this the right port (`rig ports`)?"
            ) from exc
        for warning in caught:
            print(f"rig: warning: {warning.message}", file=sys.stderr, flush=True)
        return hello

    def _hold(self):
        """Name this process in the port's lock file, reachable there by `rig stop --emergency`
        (a device path) and holding what a kill -9 would leave changed in the running config
        (every port whose rig keeps it: a network port too)."""
        from spinrig.host.device.holder import PortHolder, keeps_running_config, shareable

        if shareable(self.url) or keeps_running_config(self.url):
            try:
                self.holder = PortHolder(self.url, self._client.estop).start()
            except OSError as exc:  # no runtime dir: the E-stop from elsewhere then needs the port
                print(f"rig: warning: cannot name this process as the port's holder ({exc})", file=sys.stderr)

    def _restore_left_behind(self):
        """Put back the running config a `rig` killed on this port had changed for a while."""
        left = dict(self.holder.inherited) if self.holder is not None else {}
        if "tel_ms" in left:
            self._client.tel_rate(ms_to_s(int(left["tel_ms"])))
            print(
                f"rig: restored tel_ms = {left['tel_ms']} (a `rig` that ended without cleaning up had changed it)",
                file=sys.stderr,
                flush=True,
            )
            self.holder.forget_restore("tel_ms")

    def set_tel_rate_for_a_while(self, period_s):
        """Change the telemetry rate until restore_tel_rate(); a kill -9 meanwhile is undone by
        the next `rig` on this port. Returns the tel_ms in force before."""
        before = self._client.config_get("tel_ms")
        if self.holder is not None:
            self.holder.must_restore("tel_ms", before)
        self._client.tel_rate(period_s)
        return before

    def restore_tel_rate(self, tel_ms):
        self._client.tel_rate(ms_to_s(tel_ms))
        if self.holder is not None:
            self.holder.forget_restore("tel_ms")

    def close(self):
        """Stop the motors if we moved them and the link still works; then release everything.

        `motors_after` says what happened to them: MOTORS_STOPPED (STOP sent and acknowledged),
        MOTORS_LEASE (they may run until the firmware's lease stops them), None (not moved).
        """
        with _InterruptsIgnored():
            try:
                if self._client is not None:
                    self.motors_after = self._client.motion.release(self._client, STOP_TIMEOUT_S)
            finally:
                if self.holder is not None:
                    self.holder.stop()
                    self.holder = None
                for part in (self._client, self.serial):
                    if part is not None:
                        try:
                            part.close()
                        except Exception:
                            pass
                self._client = self.serial = None
                self._signals.__exit__()

    @property
    def motion_commanded(self):
        """True while the motors may be moving at our command (a STOP is owed)."""
        return self._client is not None and self._client.motion.owed

    def link_alive(self):
        return self._client is not None and self._client.link_error is None

    def check_link(self):
        """Unreachable (exit 4) once the port has failed: the cable was pulled or the device vanished."""
        if self._client is not None and self._client.link_error is not None:
            raise errors.Unreachable(errors.lost_link_line(self._client.link_error, self.url))

    # ---------------------------------------------------------------- commands that move things

    def spin(self, hz):
        return self._client.spin(hz)

    def motor(self, motor, duty_pm):
        return self._client.motor(motor, duty_pm)

    def arm(self):
        return self._client.arm()

    def fire(self):
        return self._client.fire()

    def stop(self):
        return self._client.stop()

    def estop(self):
        """The E-stop byte: both motors off at once (no slew), latched until CLEAR."""
        self._client.estop()

    # ---------------------------------------------------------------- requests that move nothing

    def status(self):
        return self._client.status()

    def counters(self):
        return self._client.counters()

    def clear(self):
        return self._client.clear()

    def tel_rate(self, period_s):
        return self._client.tel_rate(period_s)

    def config_get(self, key):
        return self._client.config_get(key)

    def config_set(self, key, value, on_wait=None):
        return self._client.config_set(key, value, on_wait)

    def config_list(self):
        return self._client.config_list()

    def config_save(self):
        return self._client.config_save()

    def config_reset(self, on_wait=None):
        return self._client.config_reset(on_wait)
