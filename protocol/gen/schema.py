"""Loads protocol/spec.toml, validates it and resolves it into the model every generator uses."""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..crc import CRC_CHECK, CRC_INIT, CRC_NAME, CRC_POLY, crc16
from ..types import INT32_MAX, INT32_MIN, ConfigKey, Entry, FieldSpec

SPEC_PATH = Path(__file__).resolve().parents[1] / "spec.toml"

CRC_TAIL = len("*XXXX\n")  # '*', four hex digits, '\n'

VALUE_TABLES = ("states", "reasons", "config_status")  # enum:<table>, plus enum:config
BIT_TABLES = ("faults", "flags", "caps", "reset_causes")  # bits:<table>
RESERVED_NAMES = ("ACK", "NAK")

MESSAGE_NAME = re.compile(r"[A-Z][A-Z0-9_]*\Z")
FIELD_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
FIELD_KEYS = {"name", "kind", "min", "max", "unit", "doc"}


class SpecError(ValueError):
    """The spec breaks a rule; the message lists every problem, one per line."""


@dataclass(frozen=True)
class RequestSpec:
    name: str
    doc: str
    since: int  # protocol minor version that added it
    args: tuple[FieldSpec, ...]
    reply: tuple[FieldSpec, ...]
    reply_record: str | None  # shared record name when the reply is one


@dataclass(frozen=True)
class EventSpec:
    name: str
    doc: str
    since: int
    fields: tuple[FieldSpec, ...]
    record: str | None


@dataclass(frozen=True)
class Constant:
    """A documented device behaviour fixed by the spec (a timing), e.g. the manual-valve window."""

    name: str
    value: int
    unit: str
    doc: str


@dataclass
class Spec:
    """The resolved spec: every table in spec order, ranges resolved from kinds."""

    name: str
    version: tuple[int, int]
    baud: int
    framing: str
    max_frame_bytes: int
    max_fields: int
    seq_max: int
    estop_byte: int
    crc: dict
    enums: dict[str, tuple[Entry, ...]] = field(default_factory=dict)  # VALUE_TABLES
    bits: dict[str, tuple[Entry, ...]] = field(default_factory=dict)  # BIT_TABLES
    errors: tuple[Entry, ...] = ()
    records: dict[str, tuple[str, tuple[FieldSpec, ...]]] = field(default_factory=dict)
    requests: tuple[RequestSpec, ...] = ()
    events: tuple[EventSpec, ...] = ()
    config: tuple[ConfigKey, ...] = ()
    config_version: int = 0
    constants: tuple[Constant, ...] = ()

    @property
    def name_max(self) -> int:
        return max(len(m.name) for m in (*self.requests, *self.events))

    def canonical(self) -> str:
        """The wire-relevant spec as text (no docs, no defaults); PROTOCOL.md documents the form."""
        lines = [
            f"protocol {self.name} {self.version[0]}.{self.version[1]}",
            f"frame {self.baud} {self.framing} {self.max_frame_bytes} {self.max_fields} "
            f"{self.seq_max} {self.estop_byte} {self.crc['name']}",
        ]
        lines += [f"constant {c.name} {c.value} {c.unit}".rstrip() for c in self.constants]
        for table, entries in self.enums.items():
            lines += [f"enum {table} {e.value} {e.name}" for e in sorted(entries, key=lambda e: e.value)]
        for table, entries in self.bits.items():
            lines += [f"bits {table} {e.value} {e.name}" for e in sorted(entries, key=lambda e: e.value)]
        lines += [f"error {e.value} {e.name}" for e in sorted(self.errors, key=lambda e: e.value)]
        for req in sorted(self.requests, key=lambda r: r.name):
            lines.append(f"request {req.name} {req.since}")
            lines += [_canonical_field("arg", f) for f in req.args]
            lines += [_canonical_field("reply", f) for f in req.reply]
        for evt in sorted(self.events, key=lambda e: e.name):
            lines.append(f"event {evt.name} {evt.since}")
            lines += [_canonical_field("field", f) for f in evt.fields]
        for k in sorted(self.config, key=lambda k: k.id):
            lines.append(f"config {k.id} {k.name} {k.min} {k.max} {k.unit}".rstrip())
            if k.values:
                lines.append(f"config_values {k.id} " + " ".join(map(str, k.values)))
            if k.min_nonzero:
                lines.append(f"config_min_nonzero {k.id} {k.min_nonzero}")
        lines.append(f"config_version {self.config_version}")
        return "\n".join(lines) + "\n"

    @property
    def schema_hash(self) -> int:
        return crc16(self.canonical().encode("utf-8"))

    def worst_case_frames(self) -> list[tuple[str, int]]:
        """(description, bytes) of the longest possible frame of every message, '$' to '\\n'."""
        seq = len(str(self.seq_max))

        def length(names: list[str], fields) -> int:
            body = [seq * "9", *names, *(f.width * "9" for f in fields)]
            return 1 + len(",".join(body)) + CRC_TAIL

        code_width = max(len(str(e.value)) for e in self.errors)
        longest_request = max((r.name for r in self.requests), key=len)
        out = []
        for req in self.requests:
            out.append((f"request {req.name}", length([req.name], req.args)))
            out.append((f"ACK {req.name}", length(["ACK", req.name], req.reply)))
        out.append((f"NAK {longest_request}", length(["NAK", longest_request], []) + 1 + code_width))
        out += [(f"event {e.name}", length([e.name], e.fields)) for e in self.events]
        return out


def _canonical_field(role: str, f: FieldSpec) -> str:
    return f"{role} {f.name} {f.kind} {f.min} {f.max} {f.unit}".rstrip()


class _Problems:
    """Collects every problem so one run reports them all."""

    def __init__(self):
        self.items: list[str] = []

    def __call__(self, where: str, what: str):
        self.items.append(f"{where}: {what}")

    def raise_if_any(self, path):
        if self.items:
            raise SpecError(f"{path}: {len(self.items)} problem(s)\n  " + "\n  ".join(self.items))


def load(path: Path | str = SPEC_PATH) -> Spec:
    """Read and validate the spec; SpecError lists every problem found."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SpecError(f"{path}: {exc}") from None
    problems = _Problems()
    spec = _resolve(raw, problems)
    if spec is not None:
        _check(spec, problems)
    problems.raise_if_any(path)
    return spec


def _keys(obj, where: str, required: set[str], optional: set[str], problem) -> bool:
    if not isinstance(obj, dict):
        problem(where, "must be a table")
        return False
    missing, unknown = required - obj.keys(), obj.keys() - required - optional
    if missing:
        problem(where, f"missing {', '.join(sorted(missing))}")
    if unknown:
        problem(where, f"unknown key(s) {', '.join(sorted(unknown))}")
    return not missing


def _int(value, where: str, problem, lo=INT32_MIN, hi=INT32_MAX) -> int:
    if not isinstance(value, int) or isinstance(value, bool):
        problem(where, f"must be an integer, got {value!r}")
        return 0
    if not lo <= value <= hi:
        problem(where, f"{value} is outside {lo}..{hi}")
    return value


def _entries(raw, table: str, value_key: str, lo: int, hi: int, problem) -> tuple[Entry, ...]:
    rows = raw.get(table, [])
    if not isinstance(rows, list) or not rows:
        problem(table, "must be a non-empty array of tables")
        return ()
    out = []
    for i, row in enumerate(rows):
        where = f"{table}[{i}]"
        if not _keys(row, where, {"name", value_key, "doc"}, set(), problem):
            continue
        if not MESSAGE_NAME.match(str(row["name"])):
            problem(where, f"name {row['name']!r} must match [A-Z][A-Z0-9_]*")
        out.append(
            Entry(str(row["name"]), _int(row[value_key], f"{where}.{value_key}", problem, lo, hi), str(row["doc"]))
        )
    _unique(out, table, problem)
    return tuple(out)


def _unique(entries, table: str, problem, attrs=("name", "value")):
    for attr in attrs:
        seen = {}
        for e in entries:
            key = getattr(e, attr)
            if key in seen:
                problem(table, f"duplicate {attr} {key!r}")
            seen[key] = e


def _resolve(raw: dict, problem) -> Spec | None:
    proto = raw.get("protocol")
    required = {"name", "version", "baud", "framing", "max_frame_bytes", "max_fields", "seq_max", "estop_byte", "crc"}
    if not _keys(proto, "protocol", required, set(), problem):
        return None
    version = proto["version"]
    if not (
        isinstance(version, list) and len(version) == 2 and all(isinstance(v, int) and 0 <= v <= 255 for v in version)
    ):
        problem("protocol.version", "must be [major, minor], each 0..255")
        version = [0, 0]
    spec = Spec(
        name=str(proto["name"]),
        version=(version[0], version[1]),
        baud=_int(proto["baud"], "protocol.baud", problem, 300, 4_000_000),
        framing=str(proto["framing"]),
        # frame_rx_t keeps the line length in a uint8_t and the seq is formatted from a uint8_t.
        max_frame_bytes=_int(proto["max_frame_bytes"], "protocol.max_frame_bytes", problem, 32, 255),
        max_fields=_int(proto["max_fields"], "protocol.max_fields", problem, 1, 32),
        seq_max=_int(proto["seq_max"], "protocol.seq_max", problem, 1, 255),
        estop_byte=_int(proto["estop_byte"], "protocol.estop_byte", problem, 0, 255),
        crc=dict(proto["crc"]) if isinstance(proto["crc"], dict) else {},
    )
    for table in VALUE_TABLES:
        spec.enums[table] = _entries(raw, table, "value", 0, 255, problem)
    for table in BIT_TABLES:
        spec.bits[table] = _entries(raw, table, "bit", 0, 30, problem)  # masks stay positive int32
    spec.errors = _entries(raw, "errors", "code", 1, 255, problem)
    spec.config, spec.config_version = _config(raw, problem)
    spec.constants = _constants(raw, problem)

    def fields(rows, where):
        if not isinstance(rows, list):
            problem(where, "must be an array of fields or the name of a record")
            return ()
        out = tuple(f for i, row in enumerate(rows) if (f := _field(spec, row, f"{where}[{i}]", problem)) is not None)
        _unique(out, where, problem, attrs=("name",))
        return out

    records = raw.get("records", {})
    for rname, rec in records.items() if isinstance(records, dict) else ():
        if _keys(rec, f"records.{rname}", {"doc", "fields"}, set(), problem):
            spec.records[rname] = (str(rec["doc"]), fields(rec["fields"], f"records.{rname}.fields"))

    def fields_or_record(value, where):
        if isinstance(value, str):
            if value not in spec.records:
                problem(where, f"no record named {value!r}")
                return (), None
            return spec.records[value][1], value
        return fields(value, where), None

    requests = []
    for i, row in enumerate(raw.get("requests", [])):
        where = f"requests[{i}]"
        if not _keys(row, where, {"name", "doc", "args", "reply"}, {"since"}, problem):
            continue
        where = f"requests.{row['name']}"
        reply, record = fields_or_record(row["reply"], f"{where}.reply")
        requests.append(
            RequestSpec(
                str(row["name"]),
                str(row["doc"]),
                _since(spec, row, where, problem),
                fields(row["args"], f"{where}.args"),
                reply,
                record,
            )
        )
    spec.requests = tuple(requests)
    events = []
    for i, row in enumerate(raw.get("events", [])):
        where = f"events[{i}]"
        if not _keys(row, where, {"name", "doc", "fields"}, {"since"}, problem):
            continue
        where = f"events.{row['name']}"
        flds, record = fields_or_record(row["fields"], f"{where}.fields")
        events.append(EventSpec(str(row["name"]), str(row["doc"]), _since(spec, row, where, problem), flds, record))
    spec.events = tuple(events)
    return spec


def _since(spec: Spec, row: dict, where: str, problem) -> int:
    since = _int(row.get("since", 0), f"{where}.since", problem, 0, 255)
    if since > spec.version[1]:
        problem(f"{where}.since", f"minor {since} is newer than the protocol version {spec.version}")
    return since


def _constants(raw: dict, problem) -> tuple[Constant, ...]:
    table = raw.get("constants", {})
    if not isinstance(table, dict):
        problem("constants", "must be a table of {value, unit, doc}")
        return ()
    out = []
    for name, row in table.items():
        where = f"constants.{name}"
        if not FIELD_NAME.match(name):
            problem(where, "name must match [a-z][a-z0-9_]*")
        if _keys(row, where, {"value", "unit", "doc"}, set(), problem):
            out.append(
                Constant(name, _int(row["value"], f"{where}.value", problem, 0), str(row["unit"]), str(row["doc"]))
            )
    return tuple(out)


def _config(raw: dict, problem) -> tuple[tuple[ConfigKey, ...], int]:
    meta = raw.get("config_meta", {})
    version = 0
    if _keys(meta, "config_meta", {"config_version"}, set(), problem):
        version = _int(meta["config_version"], "config_meta.config_version", problem, 0, 255)
    keys = []
    for i, row in enumerate(raw.get("config", [])):
        where = f"config[{i}]"
        if not _keys(
            row, where, {"id", "name", "unit", "min", "max", "default", "doc"}, {"values", "min_nonzero"}, problem
        ):
            continue
        where = f"config.{row['name']}"
        if not FIELD_NAME.match(str(row["name"])):
            problem(where, "name must match [a-z][a-z0-9_]*")
        key = ConfigKey(
            _int(row["id"], f"{where}.id", problem, 1, 255),
            str(row["name"]),
            str(row["unit"]),
            _int(row["min"], f"{where}.min", problem),
            _int(row["max"], f"{where}.max", problem),
            _int(row["default"], f"{where}.default", problem),
            str(row["doc"]),
            _values(row.get("values", []), f"{where}.values", problem),
            _int(row.get("min_nonzero", 0), f"{where}.min_nonzero", problem, 0),
        )
        if key.min_nonzero and not (key.min == 0 and 0 < key.min_nonzero <= key.max and not key.values):
            problem(f"{where}.min_nonzero", "needs min 0, at most max, and no `values`")
        if key.min > key.max:
            problem(where, f"min {key.min} > max {key.max}")
        elif not key.allows(key.default):
            problem(where, f"default {key.default} is outside {key.describe_values()}")
        elif key.values and not (key.values[0] == key.min and key.values[-1] == key.max):
            problem(f"{where}.values", f"must run from min {key.min} to max {key.max}")
        keys.append(key)
    if not keys:
        problem("config", "must list at least one key")
    _unique(keys, "config", problem, attrs=("name", "id"))
    return tuple(keys), version


def _values(raw, where: str, problem) -> tuple[int, ...]:
    """A config key's allowed set: ascending, distinct, 0..31 (the firmware keeps it as a 32-bit mask)."""
    if not isinstance(raw, list):
        problem(where, "must be an array of integers")
        return ()
    values = tuple(_int(v, where, problem, 0, 31) for v in raw)
    if list(values) != sorted(set(values)):
        problem(where, "must be ascending without repeats")
    return values


def _field(spec: Spec, row, where: str, problem) -> FieldSpec | None:
    if not _keys(row, where, {"name", "doc"}, FIELD_KEYS - {"name", "doc"}, problem):
        return None
    name, kind = str(row["name"]), str(row.get("kind", "int"))
    if not FIELD_NAME.match(name):
        problem(where, f"name {name!r} must match [a-z][a-z0-9_]*")
    lo, hi = row.get("min", INT32_MIN), row.get("max", INT32_MAX)
    table = kind.split(":", 1)[1] if ":" in kind else None
    if kind.startswith("enum:") and table in spec.enums:
        values = [e.value for e in spec.enums[table]] or [0]
        lo, hi = min(values), max(values)
    elif kind == "enum:config":
        ids = [k.id for k in spec.config] or [0]
        lo, hi = min(ids), max(ids)
    elif kind.startswith("bits:") and table in spec.bits:
        lo, hi = 0, sum(1 << e.value for e in spec.bits[table])
    elif kind not in ("int", "config_value"):
        problem(
            where,
            f"kind {kind!r} is not int, config_value, enum:<{'|'.join(VALUE_TABLES)}|config> "
            f"or bits:<{'|'.join(BIT_TABLES)}>",
        )
    if kind != "int" and ("min" in row or "max" in row):
        problem(where, f"min/max come from kind {kind!r}; remove them")
    lo = _int(lo, f"{where}.min", problem)
    hi = _int(hi, f"{where}.max", problem)
    if lo > hi:
        problem(where, f"min {lo} > max {hi}")
    return FieldSpec(name, kind, lo, hi, str(row.get("unit", "")), str(row["doc"]))


def _check(spec: Spec, problem):
    """Rules across tables: names, field counts, frame lengths, CRC, E-stop byte, C identifiers."""
    crc = spec.crc
    expected = {
        "name": CRC_NAME,
        "width": 16,
        "poly": CRC_POLY,
        "init": CRC_INIT,
        "refin": False,
        "refout": False,
        "xorout": 0,
        "check": CRC_CHECK,
    }
    if crc != expected:
        problem("protocol.crc", f"only {expected} is implemented (protocol/crc.py, frame.c)")
    if crc16(b"123456789") != CRC_CHECK:
        problem("protocol.crc", "crc16('123456789') does not give the check value")
    if not (spec.estop_byte < 0x20 or spec.estop_byte >= 0x7F) or spec.estop_byte in b"\r\n":
        problem("protocol.estop_byte", "must be a control byte other than CR and LF (never part of a frame)")
    names = [m.name for m in (*spec.requests, *spec.events)]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problem("requests/events", f"name {name} is used twice")
    for msg in (*spec.requests, *spec.events):
        if not MESSAGE_NAME.match(msg.name):
            problem(msg.name, "name must match [A-Z][A-Z0-9_]*")
        if msg.name in RESERVED_NAMES:
            problem(msg.name, f"{'/'.join(RESERVED_NAMES)} are reserved for replies")
    for req in spec.requests:
        for role, flds in (("args", req.args), ("reply", req.reply)):
            _check_fields(spec, f"requests.{req.name}.{role}", flds, problem)
    for evt in spec.events:
        _check_fields(spec, f"events.{evt.name}.fields", evt.fields, problem)
    for what, length in spec.worst_case_frames():
        if length > spec.max_frame_bytes:
            problem("protocol.max_frame_bytes", f"{what} can be {length} bytes long, more than {spec.max_frame_bytes}")
    if not spec.requests or not spec.events:
        problem("spec", "needs requests and events")
    from .c_header import c_identifiers  # the header's names must not collide

    idents = c_identifiers(spec)
    for ident in sorted({i for i in idents if idents.count(i) > 1}):
        problem("C header", f"identifier {ident} would be defined twice")


def _check_fields(spec: Spec, where: str, flds, problem):
    if len(flds) > spec.max_fields:
        problem(where, f"{len(flds)} fields, more than max_fields {spec.max_fields}")
    names = [f.name for f in flds]
    for f in flds:
        if f.kind == "config_value" and "key" not in names[: names.index(f.name)]:
            problem(f"{where}.{f.name}", "a config_value field needs an enum:config field named key before it")
