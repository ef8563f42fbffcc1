"""Emits protocol/PROTOCOL.md: the hand-written PROTOCOL.md.in with the spec's tables filled in."""

from __future__ import annotations

import re
from pathlib import Path

from ..crc import crc16
from .schema import FieldSpec, Spec

DOC_PATH = "protocol/PROTOCOL.md"
TEMPLATE_PATH = Path(__file__).resolve().parents[1] / "PROTOCOL.md.in"
PLACEHOLDER = re.compile(r"\{\{(\w+)\}\}")


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _range(f: FieldSpec) -> str:
    if f.kind == "config_value":
        return "the key's range"
    if f.kind.startswith("bits:"):
        return f"bits of `{f.table}` (0..{f.max})"
    if f.kind.startswith("enum:"):
        return f"`{f.table}` ({f.min}..{f.max})" if f.table != "config" else f"config key id ({f.min}..{f.max})"
    return f"{f.min}..{f.max}"


def _fields_table(flds) -> str:
    if not flds:
        return "_none_"
    return _table(
        ["#", "field", "range", "unit", "meaning"],
        [[i, f"`{f.name}`", _range(f), f.unit or "", f.doc] for i, f in enumerate(flds)],
    )


def _example(spec: Spec, names: list[str], flds, seq: int) -> str:
    values = [min(max(0, f.min), f.max) for f in flds]
    body = ",".join([str(seq), *names, *map(str, values)])
    return f"`${body}*{crc16(body.encode()):04X}`"


def _heading(spec: Spec, message) -> list[str]:
    since = f" (since {spec.version[0]}.{message.since})" if message.since else ""
    return [f"### {message.name}{since}", "", message.doc, ""]


def _frame(spec: Spec, label: str, names: list[str], flds, seq: int, record=None, title="fields") -> list[str]:
    shared = f" (the `{record}` record)" if record else ""
    head = f"**{label}**{shared} {_example(spec, names, flds, seq)}"
    if not flds:
        return [f"{head}, no {title}.", ""]
    return [f"{head}, {title}:", "", _fields_table(flds), ""]


def _requests(spec: Spec) -> str:
    out = []
    for i, req in enumerate(spec.requests):
        out += _heading(spec, req) + _frame(spec, "Request", [req.name], req.args, i + 1, title="arguments")
        out += _frame(spec, "ACK", ["ACK", req.name], req.reply, i + 1, req.reply_record)
    return "\n".join(out).rstrip()


def _events(spec: Spec) -> str:
    out = []
    for i, evt in enumerate(spec.events):
        out += _heading(spec, evt) + _frame(spec, "Frame", [evt.name], evt.fields, 40 + i, evt.record)
    return "\n".join(out).rstrip()


def _crc_example() -> str:
    body = "7,PING"
    steps = []
    crc = 0xFFFF
    for ch in body.encode():
        crc = crc16(bytes([ch]), crc)
        steps.append(f"| `{chr(ch)}` | 0x{ch:02X} | 0x{crc:04X} |")
    return "\n".join(
        [
            "| byte | value | CRC after it |",
            "|---|---|---|",
            *steps,
            "",
            f"so the frame is `${body}*{crc:04X}` followed by `\\n`.",
        ]
    )


def values(spec: Spec) -> dict[str, str]:
    """Placeholder name -> text, for PROTOCOL.md.in."""
    entries = lambda rows, key: _table(["name", key, "meaning"], [[f"`{e.name}`", e.value, e.doc] for e in rows])
    bits = lambda rows: _table(
        ["name", "bit", "mask", "meaning"], [[f"`{e.name}`", e.value, f"0x{1 << e.value:X}", e.doc] for e in rows]
    )
    canonical = spec.canonical().splitlines(keepends=True)
    first_line_crc = crc16(canonical[0].encode())
    return {
        "version": f"{spec.version[0]}.{spec.version[1]}",
        "major": str(spec.version[0]),
        "schema_hash": f"0x{spec.schema_hash:04X}",
        "baud": str(spec.baud),
        "framing": spec.framing,
        "max_frame_bytes": str(spec.max_frame_bytes),
        "max_fields": str(spec.max_fields),
        "seq_max": str(spec.seq_max),
        "estop_byte": f"0x{spec.estop_byte:02X}",
        "estop_decimal": str(spec.estop_byte),
        "config_version": str(spec.config_version),
        "crc_name": spec.crc["name"],
        "crc_example": _crc_example(),
        "request_summary": _table(
            ["request", "args", "ACK fields", "what it does"],
            [
                [
                    f"[`{r.name}`](#{r.name.lower()})",
                    ", ".join(f.name for f in r.args) or "-",
                    r.reply_record and f"`{r.reply_record}` record" or (", ".join(f.name for f in r.reply) or "-"),
                    r.doc,
                ]
                for r in spec.requests
            ],
        ),
        "requests": _requests(spec),
        "events": _events(spec),
        "errors": _table(["code", "name", "meaning"], [[e.value, f"`{e.name}`", e.doc] for e in spec.errors]),
        "states": entries(spec.enums["states"], "value"),
        "reasons": entries(spec.enums["reasons"], "value"),
        "config_status": entries(spec.enums["config_status"], "value"),
        "faults": bits(spec.bits["faults"]),
        "flags": bits(spec.bits["flags"]),
        "caps": bits(spec.bits["caps"]),
        "reset_causes": bits(spec.bits["reset_causes"]),
        "config": _table(
            ["id", "key", "unit", "min", "max", "only", "default", "meaning"],
            [
                [
                    k.id,
                    f"`{k.name}`",
                    k.unit,
                    k.min,
                    k.max,
                    (k.values or k.min_nonzero) and k.describe_values() or "",
                    k.default,
                    k.doc,
                ]
                for k in spec.config
            ],
        ),
        "worst_case": _table(
            ["frame", "longest possible, bytes"],
            [[what, n] for what, n in sorted(spec.worst_case_frames(), key=lambda w: -w[1])[:5]],
        ),
        "canonical": spec.canonical(),
        "constants": _table(
            ["constant", "value", "unit", "meaning"], [[f"`{c.name}`", c.value, c.unit, c.doc] for c in spec.constants]
        ),
        **{f"const_{c.name}": str(c.value) for c in spec.constants},
        **{f"cfg_{k.name}_rule": k.describe_values() for k in spec.config},
        "canonical_first_crc": f"0x{first_line_crc:04X}",
    }


def render(spec: Spec) -> str:
    template = TEMPLATE_PATH.read_text(encoding="utf-8")
    table = values(spec)

    def fill(match):
        key = match.group(1)
        if key not in table:
            raise KeyError(f"{TEMPLATE_PATH.name}: unknown placeholder {{{{{key}}}}}")
        return table[key]

    header = (
        "<!-- Generated by protocol/gen from protocol/PROTOCOL.md.in and protocol/spec.toml:"
        " edit those, then run `make protocol`. -->\n"
    )
    return header + PLACEHOLDER.sub(fill, template)
