"""Frame encoder and the byte-stream decoder: the host side of firmware/core/frame.c."""

from __future__ import annotations

import re
from dataclasses import dataclass

from ._tables import ESTOP_BYTE, MAX_FIELDS, MAX_FRAME_BYTES, SEQ_MAX
from .catalog import EVENTS, REQUESTS, ProtocolError
from .crc import crc16
from .message import NAK_FIELDS, Message, ack, check_fields, event, make_nak, nak, request
from .types import INT32_MAX, INT32_MIN

BODY_MAX = MAX_FRAME_BYTES - 2  # bytes between '$' and '\n'
LINE_CAP = MAX_FRAME_BYTES - 1  # ... plus the optional '\r'
REPLY_NAMES = ("ACK", "NAK")

_SPECIAL = re.compile(rb"[$\n" + re.escape(bytes([ESTOP_BYTE])) + rb"]")
_TAIL = re.compile(rb"\*([0-9A-F]{4})\Z")
_NUMBER = rb"(?:0|-?[1-9][0-9]*)"  # one spelling per number: no "+1", "01" or "-0"
_BODY = re.compile(rb"(0|[1-9][0-9]*),([A-Z][A-Z0-9_]*)(?:,([A-Z][A-Z0-9_]*|\?))?((?:," + _NUMBER + rb")*)\Z")


def encode(message: Message) -> bytes:
    """The one frame of `message`, '$' to '\\n'; ProtocolError if the spec does not allow it."""
    kind = message.kind
    if kind == "request":
        checked = request(message.name, message.seq, **message.fields)
        names = [checked.name]
    elif kind == "ack":
        checked = ack(message.request, message.seq, **message.fields)
        names = ["ACK", checked.request]
    elif kind == "nak":
        checked = nak(message.request, message.seq, message.fields.get("code", 0))
        check_fields("NAK", NAK_FIELDS, message.fields)
        names = ["NAK", checked.request or "?"]
    elif kind == "event":
        checked = event(message.name, message.seq, **message.fields)
        names = [checked.name]
    else:
        raise ProtocolError(f"unknown message kind {kind!r}")
    body = ",".join([str(checked.seq), *names, *map(str, checked.fields.values())]).encode("ascii")
    frame = b"$" + body + b"*%04X\n" % crc16(body)
    if len(frame) > MAX_FRAME_BYTES:  # the generator proves this cannot happen for in-range fields
        raise ProtocolError(f"{message}: {len(frame)} bytes, more than {MAX_FRAME_BYTES}")
    return frame


@dataclass
class DecoderCounters:
    """What FrameDecoder accepted and dropped; every rejected line counts once."""

    frames_ok: int = 0  # messages returned
    crc_errors: int = 0  # well-formed tail, CRC mismatch
    bad_frames: int = 0  # grammar, wrong field count, frame cut short by a new '$'
    unknown: int = 0  # CRC and grammar fine, but a name this host does not know
    overruns: int = 0  # lines longer than MAX_FRAME_BYTES, skipped to their '\n'
    junk_bytes: int = 0  # bytes outside frames, CR and LF not counted
    estop_bytes: int = 0  # E-stop bytes (a device never sends them; ignored)


class FrameDecoder:
    """Turns received bytes into Messages; never raises, returns only frames whose CRC checks.

    Same rules as the device's frame.c (PROTOCOL.md, "What a receiver does with every byte").
    on_line, if given, is called as on_line(line: bytes, outcome: str, message | None) for every
    finished line ('$' up to, not including, '\\n'); outcome is "ok" or the counter it went to.
    """

    def __init__(self, on_line=None):
        self.counters = DecoderCounters()
        self.on_line = on_line
        self._buf = bytearray()
        self._in_frame = False
        self._discarding = False

    def __getattr__(self, name):  # decoder.crc_errors etc. read the counters
        counters = self.__dict__.get("counters")
        if counters is not None and hasattr(counters, name):
            return getattr(counters, name)
        raise AttributeError(name)

    def reset(self):
        """Forget a partial line (e.g. after reopening the port); counters are kept."""
        self._buf.clear()
        self._in_frame = self._discarding = False

    def feed(self, data: bytes) -> list[Message]:
        out: list[Message] = []
        data = bytes(data)
        pos = 0
        for match in _SPECIAL.finditer(data):
            self._run(data, pos, match.start())
            self._special(data[match.start()], out)
            pos = match.end()
        self._run(data, pos, len(data))
        return out

    def _run(self, data: bytes, start: int, end: int):
        """Ordinary bytes data[start:end] (no '$', '\\n' or E-stop byte)."""
        if start == end or self._discarding:
            return
        if not self._in_frame:
            chunk = data[start:end]
            self.counters.junk_bytes += len(chunk) - chunk.count(b"\r")
            return
        if len(self._buf) + end - start > LINE_CAP:
            self._too_long(bytes(self._buf) + data[start : start + LINE_CAP + 1 - len(self._buf)])
            self._discarding = True
            return
        self._buf += data[start:end]

    def _special(self, byte: int, out: list[Message]):
        if byte == ESTOP_BYTE:
            self.counters.estop_bytes += 1
        elif self._discarding:
            self._discarding = byte != 0x0A
        elif byte == 0x24:  # '$'
            if self._in_frame:
                self._drop(bytes(self._buf), "bad_frames")
            self._in_frame = True
            self._buf.clear()
        elif self._in_frame:  # '\n'
            self._in_frame = False
            line = bytes(self._buf)
            self._buf.clear()
            message = self._line(line)
            if message is not None:
                out.append(message)

    def _too_long(self, line: bytes):
        self._in_frame = False
        self._buf.clear()
        self._drop(line, "overruns")

    def _drop(self, line: bytes, counter: str, message=None):
        setattr(self.counters, counter, getattr(self.counters, counter) + 1)
        if self.on_line is not None:
            self.on_line(b"$" + line, counter, message)
        return None

    def _line(self, line: bytes) -> Message | None:
        if line.endswith(b"\r"):
            line = line[:-1]
        if len(line) > BODY_MAX:
            return self._drop(line, "overruns")
        tail = _TAIL.search(line)
        if tail is None:
            return self._drop(line, "bad_frames")
        body = line[:-5]
        if crc16(body) != int(tail.group(1), 16):
            return self._drop(line, "crc_errors")
        message, outcome = _parse(body)
        if message is None:
            return self._drop(line, outcome)
        self.counters.frames_ok += 1
        if self.on_line is not None:
            self.on_line(b"$" + line, "ok", message)
        return message


def _parse(body: bytes) -> tuple[Message | None, str]:
    """(message, "ok") or (None, counter name) for a CRC-checked body."""
    m = _BODY.match(body)
    if m is None:
        return None, "bad_frames"
    seq, name, req_name = int(m.group(1)), m.group(2).decode(), m.group(3)
    values = [int(v) for v in m.group(4).split(b",")[1:]]
    if seq > SEQ_MAX or len(values) > MAX_FIELDS or any(not INT32_MIN <= v <= INT32_MAX for v in values):
        return None, "bad_frames"
    if (req_name is None) == (name in REPLY_NAMES):  # the request slot follows ACK/NAK only
        return None, "bad_frames"
    if name in REPLY_NAMES:
        req_name = req_name.decode()
        if req_name == "?":
            if name == "ACK":
                return None, "bad_frames"
            req = None
        else:
            req = REQUESTS.get(req_name)
            if req is None:
                return None, "unknown"
        if name == "NAK":
            if len(values) != 1:
                return None, "bad_frames"
            return make_nak(seq, req and req.name, values[0]), "ok"
        return _with_fields("ack", seq, name, req.reply, values, req.name)
    if name in REQUESTS:
        return _with_fields("request", seq, name, REQUESTS[name].args, values, name)
    if name in EVENTS:
        return _with_fields("event", seq, name, EVENTS[name].fields, values, None)
    return None, "unknown"


def _with_fields(kind, seq, name, spec, values, request_name):
    if len(values) != len(spec):
        return None, "bad_frames"
    return Message(kind, seq, name, dict(zip((f.name for f in spec), values)), request_name), "ok"
