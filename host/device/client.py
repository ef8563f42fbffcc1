"""The rig's device client: requests with timeout and retransmit, events, keepalive, HELLO on connect.

Works on any pyserial-like port (read/write/timeout; in_waiting if it has one). One reader
thread feeds a FrameDecoder and hands each ACK/NAK to the request waiting for its seq, and each
event to the subscribers (the latest of each kind is kept for polling). PROTOCOL.md describes
the rules this follows: one request in flight, the same frame resent on timeout (the device is
idempotent per seq + CRC), a NAK BAD_CRC/BAD_FRAME/FRAME_TOO_LONG resent too.

    with Client(serial.serial_for_url(url, baudrate=115200, timeout=0.05)) as rig:
        rig.connect()                  # waits through the Uno's auto-reset, checks versions
        rig.start_keepalive()
        with motion_guard(rig):        # device/motion.py: STOP on the way out if the motors still move
            rig.spin(-10.0)
"""

from __future__ import annotations

import contextlib
import logging
import queue
import random
import threading
import time
import warnings
from collections.abc import Callable

from spinrig import protocol as P
from spinrig.host.base.errors import (
    DeviceError,
    DeviceTimeout,
    LinkError,
    NakError,
    ProtocolMismatch,
    UnsupportedRequest,
)
from spinrig.host.base.units import hz_to_mhz, mhz_to_hz, ms_to_s, s_to_ms
from spinrig.host.device.motion import MotionTracker
from spinrig.host.device.replies import Cleared, FireReply, Hello, Spin, Status

log = logging.getLogger(__name__)

RETRANSMIT_ERRORS = frozenset({"BAD_CRC", "BAD_FRAME", "FRAME_TOO_LONG"})  # it never arrived intact
LEASE_FIELD = "lease"  # the token SPIN, MOTOR and PING carry: only the host that commanded motion renews
DEFAULT_LEASE_MS = P.CONFIG["lease_ms"].default
KEEPALIVE_FRACTION = 0.3  # ping every 30 % of the lease: two pings may be lost in a row
BOOT_WAIT_S = 2.5  # optiboot runs 0.5-2 s after the DTR reset, then BOOT arrives
HELLO_RETRY_S = 0.3
SAVE_TIMEOUT_S = 1.0
# Config changes need the rig at rest (flag MOVING clear). After a STOP the duties ramp down
# through the slew limit: at most full duty (MOTOR's duty_pm maximum) at the slowest slew_pm_s,
# plus a valve pulse already running (the longest valve_ms), plus a margin: this bounds the wait
# (12.5 s with the spec's 1000 permille, 100 permille/s and 2000 ms).
_FULL_DUTY_PM = next(f.max for f in P.REQUESTS["MOTOR"].args if f.name == "duty_pm")
AT_REST_MARGIN_S = 0.5
AT_REST_TIMEOUT_S = _FULL_DUTY_PM / P.CONFIG["slew_pm_s"].min + ms_to_s(P.CONFIG["valve_ms"].max) + AT_REST_MARGIN_S
AT_REST_POLL_S = 0.05
COMMANDED_STATES = frozenset({"SPINUP", "READY", "ARMED", "FIRE", "MANUAL"})  # waiting would not end it


class ProtocolVersionWarning(UserWarning):
    """Minor version or schema hash differ: works on the common subset."""


class _Pending:
    """The request in flight; every reply with its seq (and request, or '?') is queued for it.

    A queue, not a slot: after a NAK BAD_FRAME and the resend it causes, the first copy's ACK
    may already be on its way, and each reply must be taken or counted as stale, never lost.
    """

    def __init__(self, name: str, seq: int):
        self.name, self.seq = name, seq
        self.replies: queue.Queue = queue.Queue()  # Messages; None wakes the waiter (link down)

    def matches(self, message: P.Message) -> bool:
        return message.seq == self.seq and message.request in (self.name, None)


class Client:
    """A connected device; see the module docstring. Thread-safe: requests are serialised."""

    def __init__(self, port, *, timeout: float = 0.3, retries: int = 3, read_chunk: int = 256):
        self.port = port
        self.timeout, self.retries = timeout, retries
        if getattr(port, "timeout", 0) is None:
            port.timeout = 0.05  # the reader thread must wake up to notice close()
        self.decoder = P.FrameDecoder()
        self.hello_info: Hello | None = None
        self.link_error: Exception | None = None
        self.boots = 0  # BOOT events seen: the device reset
        self.stale_replies = 0  # replies dropped: not the seq and request in flight (late duplicates)
        self._read_chunk = read_chunk
        self._seq = random.randrange(P.SEQ_MAX + 1)  # unlikely to echo the last seq of a previous host
        lease = next(f for f in P.REQUESTS["PING"].args if f.name == LEASE_FIELD)
        self.lease_token = random.randint(lease.min, lease.max)  # this connection's, sent with every renewal
        self.lease_held = False  # the last PING renewed the lease: the motion is ours
        self._request_lock = threading.Lock()
        self._state_lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._pending: _Pending | None = None
        self._subscribers: list = []
        self._latest: dict[str, P.Message] = {}
        self._frame_seen = threading.Event()
        self._last_renewal = 0.0  # when a frame carrying the lease token last went out
        self._closing = threading.Event()
        self._keepalive: threading.Thread | None = None
        self._keepalive_stop = threading.Event()
        self.keepalive_period: float | None = None
        self.motion = MotionTracker()  # whether a STOP is owed (motion.py)
        self._reader = threading.Thread(target=self._read_loop, name="spinrig-client-reader", daemon=True)
        self._reader.start()

    # ---------------------------------------------------------------- lifetime

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.motion.release(self)
        self.close()
        return False

    def close(self):
        """Stop the keepalive and reader threads. The port itself belongs to the caller."""
        self.stop_keepalive()
        self._closing.set()
        cancel = getattr(self.port, "cancel_read", None)
        if cancel is not None:
            with contextlib.suppress(Exception):
                cancel()
        if self._reader is not threading.current_thread():
            self._reader.join(timeout=2)

    # ---------------------------------------------------------------- requests

    def request(self, name: str, *, timeout: float | None = None, retries: int | None = None, **args: int) -> P.Message:
        """Send a request and return its ACK; NakError, DeviceTimeout, LinkError, UnsupportedRequest.

        Arguments are checked against the spec first (ProtocolError names the field and range).
        The lease token is filled in (SPIN, MOTOR, PING). On timeout the same frame (same seq) is
        resent `retries` times.
        """
        rdef = P.REQUESTS.get(name.upper())
        if rdef is None:
            raise P.ProtocolError(f"no request {name!r}: one of {', '.join(P.REQUESTS)}")
        renews = any(f.name == LEASE_FIELD for f in rdef.args)
        if renews:
            args.setdefault(LEASE_FIELD, self.lease_token)
        self._check_supported(rdef)
        timeout = self.timeout if timeout is None else timeout
        retries = self.retries if retries is None else retries
        with self._request_lock:
            seq = self._next_seq()
            frame = P.encode(P.request(rdef.name, seq, **args))
            pending = _Pending(rdef.name, seq)
            with self._state_lock:
                self._pending = pending
            try:
                reply = self._exchange(pending, frame, timeout, retries, renews)
                if rdef.name == "PING":
                    self.lease_held = bool(reply["renewed"])
                return reply
            finally:
                with self._state_lock:
                    self._pending = None
                    self.stale_replies += sum(1 for m in pending.replies.queue if m is not None)

    def _exchange(self, pending: _Pending, frame: bytes, timeout: float, retries: int, renews: bool) -> P.Message:
        start = time.monotonic()
        for attempt in range(retries + 1):
            self._raise_if_link_down()
            self.motion.sent(pending.name)  # when sent: a lost ACK may still have started the motors
            self._write(frame)
            if renews:
                self._last_renewal = time.monotonic()
            try:
                reply = pending.replies.get(timeout=timeout)
            except queue.Empty:
                continue
            self._raise_if_link_down()
            if reply is None:
                continue
            if reply.kind == "ack":
                self.motion.acknowledged(pending.name)
                return reply
            error = reply.error
            if error.name in RETRANSMIT_ERRORS and attempt < retries:
                log.info("%s #%d: NAK %s, resending", pending.name, pending.seq, error.name)
                continue
            raise NakError(error.name, error.code, error.doc, pending.name)
        raise DeviceTimeout(
            f"no reply to {pending.name} #{pending.seq} after {retries + 1} "
            f"tr{'y' if retries == 0 else 'ies'} in {time.monotonic() - start:.1f} s"
        )

    def _next_seq(self) -> int:
        self._seq = (self._seq + 1) % (P.SEQ_MAX + 1)
        return self._seq

    def _check_supported(self, rdef):
        hello = self.hello_info
        if hello is not None and hello.protocol[0] == P.PROTOCOL_VERSION[0] and rdef.since > hello.protocol[1]:
            raise UnsupportedRequest(
                f"{rdef.name} needs protocol {P.PROTOCOL_VERSION[0]}.{rdef.since}, the firmware speaks "
                f"{hello.protocol_text}: run `rig flash`"
            )

    def _raise_if_link_down(self):
        if self.link_error is not None:
            raise LinkError(f"the serial link is down: {self.link_error}") from self.link_error
        if self._closing.is_set():
            raise LinkError("the client is closed")

    def _write(self, data: bytes):
        try:
            with self._write_lock:
                self.port.write(data)
        except Exception as exc:
            self._link_down(exc)
            raise LinkError(f"writing to the port failed: {exc}") from exc

    def estop(self):
        """Send the E-stop byte (outside framing): the device stops both motors at once and latches."""
        self._write(P.ESTOP)

    # ---------------------------------------------------------------- reader thread and events

    def _read_loop(self):
        while not self._closing.is_set():
            try:
                waiting = getattr(self.port, "in_waiting", 0) or 0
                data = self.port.read(max(1, min(waiting, self._read_chunk)))
            except Exception as exc:
                if not self._closing.is_set():
                    self._link_down(exc)
                return
            if data:
                for message in self.decoder.feed(data):
                    self._dispatch(message)

    def _link_down(self, exc: Exception):
        if self.link_error is None:
            self.link_error = exc
            log.warning("serial link down: %s", exc)
        with self._state_lock:
            pending = self._pending
        if pending is not None:
            pending.replies.put(None)  # wakes the waiting request, which then sees link_error

    def _dispatch(self, message: P.Message):
        self._frame_seen.set()
        if message.kind in ("ack", "nak"):
            with self._state_lock:
                pending = self._pending
                if pending is not None and pending.matches(message):
                    pending.replies.put(message)
                    return
            self.stale_replies += 1
            log.debug("reply nobody waits for (late duplicate?): %s", message)
            return
        if message.kind != "event":
            return
        if message.name == "BOOT":
            self.boots += 1
        self._latest[message.name] = message
        for callback in list(self._subscribers):
            try:
                callback(message)
            except Exception:  # a subscriber's bug must not stop the link
                log.exception("event subscriber %r failed on %s", callback, message)

    def subscribe(self, callback):
        """Call callback(message) for every event (in the reader thread); returns an unsubscribe function."""
        self._subscribers.append(callback)
        return lambda: self._subscribers.remove(callback) if callback in self._subscribers else None

    def event_queue(self, maxsize: int = 10000) -> queue.Queue:
        """A queue that receives every event from now on (oldest dropped when full)."""
        q: queue.Queue = queue.Queue(maxsize)

        def put(message):
            while True:
                try:
                    q.put_nowait(message)
                    return
                except queue.Full:
                    with contextlib.suppress(queue.Empty):
                        q.get_nowait()

        self.subscribe(put)
        return q

    def latest(self, name: str) -> P.Message | None:
        """The most recent event of that name (e.g. "TEL", "STATE"), or None."""
        return self._latest.get(name)

    @property
    def latest_status(self) -> Status | None:
        tel = self._latest.get("TEL")
        return Status.from_fields(tel.fields) if tel else None

    def wait_event(self, name: str, timeout: float, where=None) -> P.Message | None:
        """The next event called `name` (and matching `where`) within timeout s, else None."""
        got: queue.Queue = queue.Queue()

        def match(message):
            if message.name == name and (where is None or where(message)):
                got.put(message)

        unsubscribe = self.subscribe(match)
        try:
            return got.get(timeout=timeout)
        except queue.Empty:
            return None
        finally:
            unsubscribe()

    # ---------------------------------------------------------------- connect and keepalive

    def connect(self, timeout: float = 6.0, boot_wait: float = BOOT_WAIT_S) -> Hello:
        """HELLO through the Uno's auto-reset, then the version check.

        Waits (up to boot_wait) for the first frame from the device — its BOOT event after a reset,
        or telemetry when it did not reset — before sending anything, so that no byte reaches the
        bootloader; then retries HELLO until `timeout`, ignoring whatever else arrives.
        Raises DeviceTimeout, or ProtocolMismatch on another major version.
        """
        deadline = time.monotonic() + timeout
        self._frame_seen.wait(max(0.0, min(boot_wait, deadline - time.monotonic())))
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise DeviceTimeout(f"no HELLO reply within {timeout:g} s")
            try:
                reply = self.request("HELLO", timeout=min(HELLO_RETRY_S, remaining), retries=0)
                break
            except DeviceTimeout:
                continue
        self.hello_info = hello = Hello.from_fields(reply.fields)
        self._check_version(hello)
        return hello

    def _check_version(self, hello: Hello):
        host, device = P.PROTOCOL_VERSION, hello.protocol
        if device[0] != host[0]:
            raise ProtocolMismatch(
                f"firmware speaks protocol {device[0]}.x, this host needs {host[0]}.x: run `rig flash`"
            )
        if device[1] != host[1]:
            warnings.warn(
                f"firmware speaks protocol {hello.protocol_text}, this host {host[0]}.{host[1]}: "
                "using what both know (`rig flash` updates the firmware)",
                ProtocolVersionWarning,
                stacklevel=3,
            )
        elif hello.schema_hash != P.SCHEMA_HASH:
            warnings.warn(
                f"firmware and host both speak protocol {hello.protocol_text} but were built from "
                f"different specs (schema hash 0x{hello.schema_hash:04X}, host 0x{P.SCHEMA_HASH:04X}): "
                "rebuild and `rig flash`",
                ProtocolVersionWarning,
                stacklevel=3,
            )

    def start_keepalive(self, period: float | None = None) -> float:
        """PING in the background so the device's lease never runs out; returns the period in s.

        Default period: 30 % of the device's lease_ms (read with CFG_GET, 1000 ms if that fails).
        Only SPIN, MOTOR and PING carry the lease token, so a PING goes out whenever none of them
        did for a period, whatever else is sent. The device counts a PING as a renewal only while
        this host holds the lease (it sent the last SPIN or MOTOR): a second program on the port
        keeps nothing running.
        """
        if self._keepalive is not None:
            return self.keepalive_period
        if period is None:
            try:
                lease_ms = self.config_get("lease_ms")
            except DeviceError as exc:
                log.info("lease_ms unreadable (%s): assuming %d ms", exc, DEFAULT_LEASE_MS)
                lease_ms = DEFAULT_LEASE_MS
            period = KEEPALIVE_FRACTION * ms_to_s(lease_ms)
        self.keepalive_period = period
        self._keepalive_stop.clear()
        self._keepalive = threading.Thread(
            target=self._keepalive_loop, args=(period,), name="spinrig-client-keepalive", daemon=True
        )
        self._keepalive.start()
        return period

    def stop_keepalive(self):
        thread, self._keepalive = self._keepalive, None
        if thread is not None:
            self._keepalive_stop.set()
            if thread is not threading.current_thread():
                thread.join(timeout=2)

    def _keepalive_loop(self, period: float):
        while not self._keepalive_stop.is_set() and self.link_error is None:
            idle = time.monotonic() - self._last_renewal
            if idle < period:
                self._keepalive_stop.wait(period - idle)
                continue
            try:
                self.request("PING", timeout=min(self.timeout, period), retries=0)
            except LinkError:
                return
            except DeviceError as exc:
                log.info("keepalive PING: %s", exc)

    # ---------------------------------------------------------------- typed requests

    def hello(self) -> Hello:
        return Hello.from_fields(self.request("HELLO").fields)

    def ping(self) -> float:
        """The device's uptime in s (modulo 2^31 ms)."""
        return ms_to_s(self.request("PING")["uptime_ms"])

    def spin(self, hz: float) -> Spin:
        """Ball spin target in Hz (negative = backspin); sent in mHz."""
        reply = self.request("SPIN", spin_mhz=hz_to_mhz(hz))
        return Spin(mhz_to_hz(reply["spin_mhz"]), P.state_name(reply["state"]))

    def motor(self, motor: int | str, duty_pm: int) -> dict:
        """Raw duty (permille, signed) for motor 0/"A" or 1/"B" (diagnostics; enters MANUAL)."""
        index = {"A": 0, "B": 1}.get(str(motor).upper(), motor)
        return dict(self.request("MOTOR", motor=index, duty_pm=int(duty_pm)).fields)

    def stop(self, timeout: float | None = None) -> str:
        """Stop both motors; returns the state after it."""
        return P.state_name(self.request("STOP", timeout=timeout)["state"])

    def clear(self) -> Cleared:
        reply = self.request("CLEAR")
        return Cleared(P.state_name(reply["was"]), P.fault_names(reply["faults"]))

    def status(self) -> Status:
        return Status.from_fields(self.request("STATUS").fields)

    def arm(self) -> float:
        """Arm the launcher; returns the window in s during which FIRE is accepted."""
        return ms_to_s(self.request("ARM")["window_ms"])

    def fire(self) -> FireReply:
        reply = self.request("FIRE")
        return FireReply(reply["shot"], ms_to_s(reply["valve_ms"]))

    def config_get(self, key: str | int) -> int:
        """A config value in the key's unit (see P.config_key(key).unit)."""
        return self.request("CFG_GET", key=P.config_key(key).id)["value"]

    def config_set(self, key: str | int, value: int, on_wait: Callable[[], None] | None = None) -> int:
        """Set a config value in RAM (checked against the key's range first); returns the stored value.

        Right after a STOP the motors are still ramping down: waits until the rig is at rest,
        calling on_wait() once first when it has to.
        """
        return self._at_rest("CFG_SET", on_wait, key=P.config_key(key).id, value=value)["value"]

    def wait_at_rest(self, timeout: float = AT_REST_TIMEOUT_S) -> bool:
        """True once STATUS shows flag MOVING clear; False at once while motion is commanded, or at timeout."""
        deadline = time.monotonic() + timeout
        while True:
            status = self.status()
            if "MOVING" not in status.flags:
                return True
            if status.state in COMMANDED_STATES or time.monotonic() >= deadline:
                return False
            time.sleep(AT_REST_POLL_S)

    def _at_rest(self, name: str, on_wait: Callable[[], None] | None, **args: int) -> P.Message:
        """A request the device takes only at rest (CFG_SET, CFG_RESET): on WRONG_STATE, wait for it
        (on_wait() first, if the motors are still moving), once."""
        try:
            return self.request(name, **args)
        except NakError as exc:
            if exc.name != "WRONG_STATE":
                raise
            status = self.status()
            if on_wait is not None and "MOVING" in status.flags and status.state not in COMMANDED_STATES:
                on_wait()
            if not self.wait_at_rest():
                raise
        return self.request(name, **args)

    def config_list(self) -> dict[str, int]:
        """Every key the device has, name -> value (ids this host does not know as "id<n>")."""
        first = self.request("CFG_LIST", index=0)
        entries = [first] + [self.request("CFG_LIST", index=i) for i in range(1, first["count"])]
        return {
            (P.CONFIG_BY_ID[e["key"]].name if e["key"] in P.CONFIG_BY_ID else f"id{e['key']}"): e["value"]
            for e in entries
        }

    def config_save(self) -> int:
        """Persist the RAM config to EEPROM; returns the bytes written.

        EEPROM writes take ~3.4 ms a byte, so the reply may take a few hundred ms: each try waits
        SAVE_TIMEOUT_S (a resend meanwhile is ignored by the busy device, never run twice).
        """
        return self.request("CFG_SAVE", timeout=max(self.timeout, SAVE_TIMEOUT_S))["bytes"]

    def config_reset(self, on_wait: Callable[[], None] | None = None) -> int:
        """Load the defaults into RAM; returns how many keys were reset (waits as config_set)."""
        return self._at_rest("CFG_RESET", on_wait)["count"]

    def tel_rate(self, period_s: float) -> float:
        """Telemetry period in s (0 = off); returns the period in force.

        The period takes the values of config key tel_ms (it sets that key): ProtocolError otherwise."""
        period_ms, key = s_to_ms(period_s), P.CONFIG["tel_ms"]
        if not key.allows(period_ms):
            raise P.ProtocolError(f"TEL_RATE: period_ms={period_ms} is not allowed: tel_ms is {key.describe_range()}")
        return ms_to_s(self.request("TEL_RATE", period_ms=period_ms)["period_ms"])

    def counters(self) -> dict[str, int]:
        """The device's link and loop health counters."""
        return dict(self.request("COUNTERS").fields)
