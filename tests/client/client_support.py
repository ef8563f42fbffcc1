"""A scripted device on a real pty pair, speaking the real codec: the pretend rig of the
device-client tests and of the `rig` CLI tests (tests/host imports this file by path)."""

import os
import select
import threading
import time
import tty

import spinrig.protocol as P

IDLE = P.STATES.value("IDLE")
FRAME_ERRORS = ("BAD_CRC", "BAD_FRAME", "FRAME_TOO_LONG")


class ScriptedDevice:
    """The device end of a pty: decodes requests, answers them from `handlers` or like an idle rig.

    handlers[name](message) returns a Message, a list of Messages/bytes to send, or None (no
    reply). Like the firmware, a frame equal to the last executed one (same seq and CRC) is not
    executed again: the remembered reply is resent. `lose_replies[name] = n` executes the next n
    such requests but loses their replies on the line; `drop_frames[name] = n` loses the next n
    such frames on their way in. `frames` records (time, raw line, message).
    `hello` overrides HELLO fields, `status` the STATUS/TEL record (an idle rig with encoders
    unless told otherwise); with `tel_period_s` it sends TEL that often, like the firmware (a
    host that connects waits for a first frame before it says HELLO).
    """

    def __init__(self, handlers=None, hello=None, status=None, tel_period_s=None):
        self.handlers = dict(handlers or {})
        self.lose_replies = {}
        self.drop_frames = {}
        known = dict(
            proto_major=P.PROTOCOL_VERSION[0],
            proto_minor=P.PROTOCOL_VERSION[1],
            schema_hash=P.SCHEMA_HASH,
            fw_major=1,
            fw_minor=2,
            fw_patch=3,
            caps=1,
            motors=2,
            boot_count=7,
            reset_cause=2,
            config_status=0,
        )
        # every field of the spec's HELLO record, so the device follows the spec as it grows
        self.hello_fields = {f.name: known.get(f.name, 0) for f in P.REQUESTS["HELLO"].reply}
        self.hello_fields.update(hello or {})
        self.status = dict(
            state=IDLE,
            flags=P.FLAGS.mask("ENCODERS"),
            faults=0,
            spin_mhz=0,
            meas_a_mhz=0,
            meas_b_mhz=0,
            duty_a_pm=0,
            duty_b_pm=0,
        )
        self.status.update(status or {})
        self.tel_period_s = tel_period_s
        self.config = {k.id: k.default for k in P.CONFIG.values()}
        self.frames = []  # (monotonic time, raw line, decoded request)
        self.executed = []  # names of requests actually executed
        self.rx_bytes = bytearray()
        self.event_seq = 0
        self._last = None  # (seq, raw line) of the last executed request
        self._last_reply = []
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        tty.setraw(self.master)
        self.path = os.ttyname(self.slave)
        self._lines = P.FrameDecoder(on_line=self._on_line)
        self._running = True
        self._thread = threading.Thread(target=self._serve, name="scripted-device", daemon=True)
        self._thread.start()

    # ---- what the tests use

    def send(self, *items):
        """Write Messages (encoded) or raw bytes to the host."""
        os.write(self.master, b"".join(P.encode(i) if isinstance(i, P.Message) else i for i in items))

    def event(self, name, **fields):
        message = P.event(name, self.event_seq, **fields)
        self.event_seq = (self.event_seq + 1) % (P.SEQ_MAX + 1)
        return message

    def boot_event(self):
        return self.event("BOOT", **self.hello_fields)

    def received(self, name=None):
        return [m for _, _, m in self.frames if name is None or m.name == name]

    def close(self):
        self._running = False
        self._thread.join(timeout=2)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass

    # ---- the device side

    def _on_line(self, line, outcome, message):
        if outcome == "ok" and message.kind == "request":
            self._handle(message, line)

    def _serve(self):
        next_tel = time.monotonic()
        while self._running:
            if self.tel_period_s and time.monotonic() >= next_tel:
                next_tel = time.monotonic() + self.tel_period_s
                self.send(self.event("TEL", **self.status))
            ready, _, _ = select.select([self.master], [], [], 0.02)
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            self.rx_bytes += data
            self._lines.feed(data)

    def _handle(self, message, raw):
        self.frames.append((time.monotonic(), raw, message))
        if self.drop_frames.get(message.name, 0) > 0:
            self.drop_frames[message.name] -= 1  # lost on the way in
            return
        if self._last == (message.seq, raw):
            self.send(*self._last_reply)
            return
        self.executed.append(message.name)
        handler = self.handlers.get(message.name, self.idle_reply)
        reply = handler(message)
        replies = [] if reply is None else reply if isinstance(reply, list) else [reply]
        if not any(r.kind == "nak" and r.error.name in FRAME_ERRORS for r in replies if isinstance(r, P.Message)):
            self._last, self._last_reply = (message.seq, raw), replies  # frame-level NAKs are never cached
        if self.lose_replies.get(message.name, 0) > 0:
            self.lose_replies[message.name] -= 1  # executed, but the reply is lost
        elif replies:
            self.send(*replies)

    def idle_reply(self, m):
        if m.name == "HELLO":
            return P.ack("HELLO", m.seq, **self.hello_fields)
        if m.name == "PING":
            return P.ack("PING", m.seq, uptime_ms=12345, renewed=0)
        if m.name in ("STOP",):
            return P.ack("STOP", m.seq, state=IDLE)
        if m.name == "STATUS":
            return P.ack("STATUS", m.seq, **self.status)
        if m.name == "COUNTERS":
            return P.ack("COUNTERS", m.seq, **{f.name: 0 for f in P.REQUESTS["COUNTERS"].reply})
        if m.name == "SPIN":
            return P.ack("SPIN", m.seq, spin_mhz=m["spin_mhz"], state=2)
        if m.name == "CFG_GET":
            return P.ack("CFG_GET", m.seq, key=m["key"], value=self.config[m["key"]])
        if m.name == "CFG_SET":
            self.config[m["key"]] = m["value"]
            return P.ack("CFG_SET", m.seq, key=m["key"], value=m["value"])
        return P.nak(m.name, m.seq, "WRONG_STATE")


def wait_until(predicate, timeout=3.0):
    """Poll until predicate() is true (for state reached by other threads); False on timeout."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()
