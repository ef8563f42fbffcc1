"""One protocol message (request, ACK, NAK or event) and the spec-checked builders that make them."""

from __future__ import annotations

from dataclasses import dataclass, field

from ._tables import SEQ_MAX
from .catalog import (
    CONFIG_BY_ID,
    ERRORS,
    EVENTS,
    REQUESTS,
    ErrorDef,
    Field,
    ProtocolError,
    error_by_code,
    error_by_name,
)

KINDS = ("request", "ack", "nak", "event")
NAK_FIELDS = (Field("code", "int", 1, 255, "", "Error code (see the error table)."),)


@dataclass(frozen=True)
class Message:
    """A decoded or to-be-encoded frame.

    kind     "request", "ack", "nak" or "event"
    seq      0..SEQ_MAX: the request's (echoed by its reply), or the device's event counter
    name     the frame's name: the request or event name, or "ACK"/"NAK"
    fields   field name -> int, in wire order ({"code": n} for a NAK)
    request  the request a request/ACK/NAK is or answers (None for events and for "NAK,?")
    error    the error of a NAK
    """

    kind: str
    seq: int
    name: str
    fields: dict[str, int] = field(default_factory=dict)
    request: str | None = None
    error: ErrorDef | None = None

    def __getitem__(self, name: str) -> int:
        return self.fields[name]

    def to_dict(self) -> dict:
        """The JSON form used by protocol/vectors."""
        out = {"kind": self.kind, "seq": self.seq, "name": self.name}
        if self.kind in ("ack", "nak"):
            out["request"] = self.request
        if self.kind == "nak":
            out["error"] = self.error.name if self.error else None
        out["fields"] = dict(self.fields)
        return out

    def __str__(self) -> str:
        head = f"{self.name} {self.request or '?'}" if self.kind in ("ack", "nak") else self.name
        if self.kind == "nak" and self.error:
            return f"#{self.seq} {head} {self.error.name}"
        return f"#{self.seq} {head} " + " ".join(f"{k}={v}" for k, v in self.fields.items())


def check_fields(where: str, spec: tuple[Field, ...], values: dict) -> dict[str, int]:
    """values ordered as the spec's fields, each checked; ProtocolError names what is wrong."""
    names = [f.name for f in spec]
    missing = [n for n in names if n not in values]
    extra = [n for n in values if n not in names]
    if missing or extra:
        expected = ", ".join(names) or "no fields"
        problems = ([f"missing {', '.join(missing)}"] if missing else []) + (
            [f"unknown {', '.join(extra)}"] if extra else []
        )
        raise ProtocolError(f"{where}: {'; '.join(problems)} (expects {expected})")
    out = {}
    for f in spec:
        key = CONFIG_BY_ID.get(out.get("key")) if f.kind == "config_value" else None
        out[f.name] = f.check(values[f.name], where, key)
    return out


def _seq(seq) -> int:
    if not isinstance(seq, int) or isinstance(seq, bool) or not 0 <= seq <= SEQ_MAX:
        raise ProtocolError(f"seq must be an integer 0..{SEQ_MAX}, got {seq!r}")
    return seq


def _request_def(name: str):
    try:
        return REQUESTS[name.upper()]
    except (KeyError, AttributeError):
        raise ProtocolError(f"no request {name!r}: one of {', '.join(REQUESTS)}") from None


def request(name: str, seq: int = 0, **args: int) -> Message:
    """A request with its arguments checked against the spec, e.g. request("SPIN", 3, spin_mhz=-10000)."""
    rdef = _request_def(name)
    return Message("request", _seq(seq), rdef.name, check_fields(rdef.name, rdef.args, args), rdef.name)


def ack(name: str, seq: int, **fields: int) -> Message:
    """The ACK of request `name` with its reply fields (used by device peers and tests)."""
    rdef = _request_def(name)
    return Message("ack", _seq(seq), "ACK", check_fields(f"ACK {rdef.name}", rdef.reply, fields), rdef.name)


def nak(name: str | None, seq: int, error: str | int) -> Message:
    """The NAK of request `name` (None: the request could not be read) with an error name or code."""
    rdef = _request_def(name) if name is not None else None
    err = error_by_name(error) if isinstance(error, str) else ERRORS.get(error)
    if err is None:
        raise ProtocolError(f"no error code {error!r}")
    return Message("nak", _seq(seq), "NAK", {"code": err.code}, rdef.name if rdef else None, err)


def event(name: str, seq: int, **fields: int) -> Message:
    """An event with its fields checked against the spec (used by device peers and tests)."""
    try:
        edef = EVENTS[name.upper()]
    except (KeyError, AttributeError):
        raise ProtocolError(f"no event {name!r}: one of {', '.join(EVENTS)}") from None
    return Message("event", _seq(seq), edef.name, check_fields(edef.name, edef.fields, fields))


def from_dict(data: dict) -> Message:
    """The inverse of Message.to_dict (vectors), checked against the spec."""
    kind, seq, fields = data["kind"], data["seq"], data.get("fields", {})
    if kind == "request":
        return request(data["name"], seq, **fields)
    if kind == "ack":
        return ack(data["request"], seq, **fields)
    if kind == "nak":
        return nak(data["request"], seq, data["error"])
    if kind == "event":
        return event(data["name"], seq, **fields)
    raise ProtocolError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")


def make_nak(seq: int, request_name: str | None, code: int) -> Message:
    """A decoded NAK: unknown codes (newer firmware) are kept, described as such."""
    return Message("nak", seq, "NAK", {"code": code}, request_name, error_by_code(code))
