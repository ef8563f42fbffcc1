"""The spec's tables as Python objects: messages, fields, errors, enums, bits and config keys."""

from __future__ import annotations

from dataclasses import dataclass

from . import _tables as T
from .types import ConfigKey, Entry, FieldSpec


class ProtocolError(ValueError):
    """A message that the spec does not allow: unknown name, missing field, value out of range."""


@dataclass(frozen=True)
class Field(FieldSpec):
    """One integer field (name, kind, min, max, unit, doc), with the host's value check."""

    def describe_range(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.min}..{self.max}{unit}"

    def check(self, value, where: str, key: "ConfigKey | None" = None) -> int:
        """Returns value if the spec allows it here, else raises ProtocolError naming field and range."""
        if not isinstance(value, int) or isinstance(value, bool):
            raise ProtocolError(f"{where}: {self.name} must be an integer, got {value!r}")
        if self.kind == "config_value" and key is not None:
            if not key.allows(value):
                raise ProtocolError(
                    f"{where}: {self.name}={value} is outside {key.name}'s range {key.describe_range()}"
                )
            return value
        table = self.table
        if self.kind == "enum:config":
            if value not in CONFIG_BY_ID:
                raise ProtocolError(
                    f"{where}: {self.name}={value} is no config key id ({', '.join(map(str, CONFIG_BY_ID))})"
                )
        elif self.kind.startswith("enum:"):
            if value not in ENUMS[table].by_value:
                raise ProtocolError(
                    f"{where}: {self.name}={value} is not a value of {table} "
                    f"({', '.join(f'{e.value}={e.name}' for e in ENUMS[table].entries)})"
                )
        elif self.kind.startswith("bits:"):
            if value < 0 or value & ~BITS[table].all:
                raise ProtocolError(
                    f"{where}: {self.name}=0x{value:X} has bits outside {table} (0x{BITS[table].all:X})"
                )
        elif not self.min <= value <= self.max:
            raise ProtocolError(f"{where}: {self.name}={value} is outside {self.describe_range()}")
        return value


@dataclass(frozen=True)
class RequestDef:
    name: str
    index: int  # PROTO_REQ_* in the firmware header
    since: int  # protocol minor that added it
    doc: str
    args: tuple[Field, ...]
    reply: tuple[Field, ...]


@dataclass(frozen=True)
class EventDef:
    name: str
    index: int
    since: int
    doc: str
    fields: tuple[Field, ...]


@dataclass(frozen=True)
class ErrorDef:
    code: int
    name: str
    doc: str

    def __str__(self) -> str:
        return f"{self.name} ({self.code}): {self.doc}"


class _Table:
    """Rows of one enumeration or bit table, by name."""

    def __init__(self, table: str, rows):
        self.table = table
        self.entries = tuple(Entry(*row) for row in rows)
        self.by_name = {e.name: e for e in self.entries}

    def entry(self, name: str) -> Entry:
        try:
            return self.by_name[name.upper()]
        except KeyError:
            raise ProtocolError(f"no {self.table} entry {name!r}: one of {', '.join(self.by_name)}") from None


class EnumTable(_Table):
    """An enumeration (states, reasons, config_status): value <-> name."""

    def __init__(self, table: str, rows):
        super().__init__(table, rows)
        self.by_value = {e.value: e for e in self.entries}

    def name(self, value: int) -> str:
        """The entry's name, or '<table>#<value>' for a value this host does not know."""
        entry = self.by_value.get(value)
        return entry.name if entry else f"{self.table}#{value}"

    def value(self, name: str) -> int:
        return self.entry(name).value


class BitTable(_Table):
    """A bit set (faults, flags, caps, reset_causes): mask <-> names."""

    def __init__(self, table: str, rows):
        super().__init__(table, rows)
        self.all = sum(1 << e.value for e in self.entries)

    def names(self, mask: int) -> list[str]:
        """Names of the set bits, lowest first; unknown bits as 'bit<n>'."""
        out = [e.name for e in sorted(self.entries, key=lambda e: e.value) if mask >> e.value & 1]
        unknown = mask & ~self.all
        out += [f"bit{b}" for b in range(unknown.bit_length()) if unknown >> b & 1]
        return out

    def mask(self, *names: str) -> int:
        return sum(1 << self.entry(n).value for n in names)


def _fields(rows) -> tuple[Field, ...]:
    return tuple(Field(*row) for row in rows)


REQUESTS = {
    name: RequestDef(name, i, since, doc, _fields(args), _fields(reply))
    for i, (name, since, doc, args, reply) in enumerate(T.REQUESTS)
}
EVENTS = {name: EventDef(name, i, since, doc, _fields(flds)) for i, (name, since, doc, flds) in enumerate(T.EVENTS)}
ERRORS = {code: ErrorDef(code, name, doc) for code, name, doc in T.ERRORS}
ERRORS_BY_NAME = {e.name: e for e in ERRORS.values()}
CONFIG = {row[1]: ConfigKey(*row) for row in T.CONFIG}
CONFIG_BY_ID = {k.id: k for k in CONFIG.values()}

STATES = EnumTable("states", T.STATES)
REASONS = EnumTable("reasons", T.REASONS)
CONFIG_STATUS = EnumTable("config_status", T.CONFIG_STATUS)
FAULTS = BitTable("faults", T.FAULTS)
FLAGS = BitTable("flags", T.FLAGS)
CAPS = BitTable("caps", T.CAPS)
RESET_CAUSES = BitTable("reset_causes", T.RESET_CAUSES)
ENUMS = {t.table: t for t in (STATES, REASONS, CONFIG_STATUS)}
BITS = {t.table: t for t in (FAULTS, FLAGS, CAPS, RESET_CAUSES)}


def error_by_code(code: int) -> ErrorDef:
    """The error with that code; codes a newer firmware added come back as ERROR_<code>."""
    return ERRORS.get(code) or ErrorDef(code, f"ERROR_{code}", "An error code this host's protocol tables do not know.")


def error_by_name(name: str) -> ErrorDef:
    try:
        return ERRORS_BY_NAME[name.upper()]
    except KeyError:
        raise ProtocolError(f"no error named {name!r}") from None


def config_key(key: str | int) -> ConfigKey:
    """A config key by name or wire id; ProtocolError lists the names when there is none."""
    found = CONFIG_BY_ID.get(key) if isinstance(key, int) else CONFIG.get(str(key).lower())
    if found is None:
        raise ProtocolError(f"no config key {key!r}: one of {', '.join(CONFIG)}")
    return found


def state_name(value: int) -> str:
    return STATES.name(value)


def reason_name(value: int) -> str:
    return REASONS.name(value)


def fault_names(mask: int) -> list[str]:
    return FAULTS.names(mask)


def flag_names(mask: int) -> list[str]:
    return FLAGS.names(mask)
