"""The spec's value types shared by the runtime tables and the generator: rows, fields, config keys."""

from __future__ import annotations

from dataclasses import dataclass

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1  # every wire field is a signed 32-bit integer


@dataclass(frozen=True)
class Entry:
    """One row of an enumeration (value), bit table (bit) or the error table (code)."""

    name: str
    value: int
    doc: str


@dataclass(frozen=True)
class FieldSpec:
    """One integer field of a message; kind is int, enum:<table>, bits:<table> or config_value."""

    name: str
    kind: str
    min: int
    max: int
    unit: str
    doc: str

    @property
    def table(self) -> str | None:
        return self.kind.split(":", 1)[1] if ":" in self.kind else None

    @property
    def width(self) -> int:
        """Characters of the widest decimal spelling in [min, max]."""
        return max(len(str(self.min)), len(str(self.max)))


@dataclass(frozen=True)
class ConfigKey:
    id: int
    name: str
    unit: str
    min: int
    max: int
    default: int
    doc: str
    values: tuple[int, ...] = ()  # the only values allowed within min..max; () = all of them
    min_nonzero: int = 0  # > 0: besides 0 (off), only min_nonzero..max are allowed

    def allows(self, value: int) -> bool:
        if not self.min <= value <= self.max:
            return False
        if self.min_nonzero and value and value < self.min_nonzero:
            return False
        return not self.values or value in self.values

    def describe_values(self) -> str:
        """'0..19', '0 or 20..5000' (min_nonzero), or the allowed set with its runs shortened:
        '0, 8, 11, 12, 14..19'."""
        if self.min_nonzero:
            return f"0 or {self.min_nonzero}..{self.max}"
        if not self.values:
            return f"{self.min}..{self.max}"
        runs: list[list[int]] = []
        for v in self.values:
            if runs and v == runs[-1][-1] + 1:
                runs[-1].append(v)
            else:
                runs.append([v])
        return ", ".join(f"{r[0]}..{r[-1]}" if len(r) > 2 else ", ".join(map(str, r)) for r in runs)

    def describe_range(self) -> str:
        return f"{self.describe_values()} {self.unit}".rstrip()
