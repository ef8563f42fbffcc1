"""Emits firmware/core/protocol_gen.h: constants, enums, the error table and flash-resident tables."""

from __future__ import annotations

from .schema import Spec

HEADER_PATH = "firmware/core/protocol_gen.h"

BIT_PREFIX = {"faults": "FAULT", "flags": "FLAG", "caps": "CAP", "reset_causes": "RESET"}
ENUM_PREFIX = {"states": "STATE", "reasons": "REASON", "config_status": "CFGSTAT"}


def c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _comment(text: str) -> str:
    return text.replace("*/", "* /").replace("\n", " ")


def defines(spec: Spec) -> list[tuple[str, str, str, str]]:
    """Every #define of the header as (group, identifier, value, comment), in header order."""
    out: list[tuple[str, str, str, str]] = []

    def add(group, name, value, doc=""):
        out.append((group, f"PROTO_{name}", str(value), doc))

    add("const", "VERSION_MAJOR", spec.version[0], "incompatible changes bump it")
    add("const", "VERSION_MINOR", spec.version[1], "additions only")
    add("const", "SCHEMA_HASH", f"0x{spec.schema_hash:04X}u", "CRC-16 of the canonical spec (PROTOCOL.md)")
    add("const", "BAUD", f"{spec.baud}UL", spec.framing)
    add("const", "MAX_FRAME_BYTES", spec.max_frame_bytes, "'$' to '\\n' inclusive (an extra '\\r' is allowed)")
    add("const", "MAX_FIELDS", spec.max_fields, "integer fields after the message name(s)")
    add("const", "SEQ_MAX", spec.seq_max, "sequence numbers run 0..SEQ_MAX and wrap")
    add("const", "ESTOP_BYTE", f"0x{spec.estop_byte:02X}", "acted on at once, even inside a frame")
    add("const", "NAME_MAX", spec.name_max, "longest request or event name")
    add("const", "CONFIG_VERSION", spec.config_version, "EEPROM layout/default set version")
    for c in spec.constants:
        add("const", c.name.upper(), f"{c.value}UL", f"[{c.unit}] {c.doc}")
    for table, entries in spec.enums.items():
        prefix = ENUM_PREFIX[table]
        for e in entries:
            add(prefix, f"{prefix}_{e.name}", e.value, e.doc)
        add(prefix, f"{prefix}_COUNT", len(entries))
    for table, entries in spec.bits.items():
        prefix = BIT_PREFIX[table]
        for e in entries:
            add(prefix, f"{prefix}_{e.name}", f"(1UL << {e.value})", e.doc)
        add(prefix, f"{prefix}_ALL", f"0x{sum(1 << e.value for e in entries):X}UL", "every defined bit")
    for e in spec.errors:
        add("ERR", f"ERR_{e.name}", e.value, e.doc)
    add("ERR", "ERR_COUNT", len(spec.errors))
    for i, req in enumerate(spec.requests):
        add("REQ", f"REQ_{req.name}", i, req.doc)
    add("REQ", "REQ_COUNT", len(spec.requests))
    add("REQ", "REQ_NONE", "0xFF", "no request (unknown name); NAKs show it as '?'")
    for req in spec.requests:
        add("REQFIELDS", f"REQ_NARGS_{req.name}", len(req.args))
        add("REQFIELDS", f"REPLY_NFIELDS_{req.name}", len(req.reply))
        for i, f in enumerate(req.args):
            add("REQFIELDS", f"ARG_{req.name}_{f.name.upper()}", i, f.doc)
        if req.reply_record is None:
            for i, f in enumerate(req.reply):
                add("REQFIELDS", f"REPLY_{req.name}_{f.name.upper()}", i, f.doc)
    for i, evt in enumerate(spec.events):
        add("EVT", f"EVT_{evt.name}", i, evt.doc)
    add("EVT", "EVT_COUNT", len(spec.events))
    for evt in spec.events:
        add("EVTFIELDS", f"EVT_NFIELDS_{evt.name}", len(evt.fields))
        if evt.record is None:
            for i, f in enumerate(evt.fields):
                add("EVTFIELDS", f"EVT_{evt.name}_{f.name.upper()}", i, f.doc)
    for rname, (doc, flds) in spec.records.items():
        add("REC", f"REC_{rname.upper()}_NFIELDS", len(flds), doc)
        for i, f in enumerate(flds):
            add("REC", f"REC_{rname.upper()}_{f.name.upper()}", i, f.doc)
    for key in spec.config:
        name = key.name.upper()
        add("CFG", f"CFG_{name}", key.id, f"[{key.unit}] {key.doc}")
        add("CFG", f"CFG_{name}_MIN", _c_int32(key.min))
        add("CFG", f"CFG_{name}_MAX", _c_int32(key.max))
        add("CFG", f"CFG_{name}_DEFAULT", _c_int32(key.default))
        if key.values:
            add("CFG", f"CFG_{name}_VALUES", _values_mask(key), "bit v set: value v allowed")
        if key.min_nonzero:
            add("CFG", f"CFG_{name}_MIN_NONZERO", _c_int32(key.min_nonzero), "besides 0 (off), only from here to max")
    add("CFG", "CFG_COUNT", len(spec.config))
    return out


def _values_mask(key) -> str:
    return f"0x{sum(1 << v for v in key.values):X}UL"


def c_identifiers(spec: Spec) -> list[str]:
    return [name for _, name, _, _ in defines(spec)]


def _define_lines(items) -> list[str]:
    width = max(len(name) for _, name, _, _ in items) + 1
    lines = []
    for _, name, value, doc in items:
        line = f"#define {name:<{width}} {value}"
        lines.append(f"{line:<60} // {_comment(doc)}" if doc else line)
    return lines


def _x_list(name: str, args: str, rows: list[str]) -> list[str]:
    return (
        [f"// {name}(X) calls X({args}) once per row.", f"#define {name}(X) \\"]
        + [f"  X({row}) \\" for row in rows]
        + ["  /* end */"]
    )


def _range(lo: int, hi: int) -> str:
    return "{" + ", ".join(_c_int32(v) for v in (lo, hi)) + "}"


def _c_int32(value: int) -> str:
    # -2147483648 is not a literal in C: it is unary minus applied to an unsigned/long literal.
    return "(-2147483647L - 1)" if value == -(2**31) else f"{value}L"


def render(spec: Spec) -> str:
    groups: dict[str, list] = {}
    for item in defines(spec):
        groups.setdefault(item[0], []).append(item)
    lines = [
        f"// spinrig protocol {spec.version[0]}.{spec.version[1]} constants and tables "
        f"(schema hash 0x{spec.schema_hash:04X}).",
        "// Generated by protocol/gen from protocol/spec.toml: do not edit, run `make protocol`.",
        "// Tables live in flash (PROGMEM on the AVR); read them through the PROTO_PGM_* macros or the",
        "// inline accessors below. The table definitions are compiled once, in frame.c",
        "// (PROTO_GEN_TABLES). Five X-macro lists: the error table (grbl-style, one row per code), the",
        "// requests in PROTO_REQ_* order (the firmware's handler table is built from it, one handler",
        "// named after each request), the config keys, which the config store expands into flash rows,",
        "// the keys that allow only a set of values within their range (one bit per value), and the",
        "// keys that allow 0 (off) or min_nonzero..max.",
        "#ifndef SPINRIG_PROTOCOL_GEN_H",
        "#define SPINRIG_PROTOCOL_GEN_H",
        "",
        "#include <stdint.h>",
        "#include <string.h>",
        "",
        "#ifdef __AVR__",
        "#include <avr/pgmspace.h>",
        "#define PROTO_PGM PROGMEM",
        "#define PROTO_PGM_READ_BYTE(addr) pgm_read_byte(addr)",
        "#define PROTO_PGM_COPY(dst, src, n) memcpy_P((dst), (src), (n))",
        "#else",
        "#define PROTO_PGM",
        "#define PROTO_PGM_READ_BYTE(addr) (*(const uint8_t *)(addr))",
        "#define PROTO_PGM_COPY(dst, src, n) memcpy((dst), (src), (n))",
        "#endif",
        "",
    ]
    titles = {
        "const": "Wire constants",
        "STATE": "States (enum:states)",
        "REASON": "State-change reasons",
        "CFGSTAT": "Config load status",
        "FAULT": "Fault bits (masks)",
        "FLAG": "Status flag bits (masks)",
        "CAP": "Capability bits (masks)",
        "RESET": "Reset cause bits (masks)",
        "ERR": "Error codes (NAK), one table with PROTO_ERROR_LIST",
        "REQ": "Requests: index into proto_requests",
        "REQFIELDS": "Request argument / reply field counts and indices",
        "EVT": "Events: index into proto_events",
        "EVTFIELDS": "Event field counts and indices",
        "REC": "Shared records (HELLO reply = BOOT, STATUS = TEL)",
        "CFG": "Config keys: wire id, range, default",
    }
    for group, title in titles.items():
        if group in groups:
            lines += [f"// ---- {title}", *_define_lines(groups[group]), ""]
    lines += _x_list(
        "PROTO_ERROR_LIST", "code, NAME, description", [f"{e.value}, {e.name}, {c_string(e.doc)}" for e in spec.errors]
    )
    lines += [""]
    lines += _x_list(
        "PROTO_REQUEST_LIST",
        "index, NAME, name",
        [f"{i}, {r.name}, {r.name.lower()}" for i, r in enumerate(spec.requests)],
    )
    lines += [""]
    lines += _x_list(
        "PROTO_CFG_LIST",
        "id, NAME, min, max, default",
        [f"{k.id}, {k.name.upper()}, {_c_int32(k.min)}, {_c_int32(k.max)}, {_c_int32(k.default)}" for k in spec.config],
    )
    lines += [""]
    lines += _x_list(
        "PROTO_CFG_VALUES_LIST",
        "id, NAME, mask",
        [f"{k.id}, {k.name.upper()}, {_values_mask(k)}" for k in spec.config if k.values],
    )
    lines += [""]
    lines += _x_list(
        "PROTO_CFG_MIN_NONZERO_LIST",
        "id, NAME, min_nonzero",
        [f"{k.id}, {k.name.upper()}, {_c_int32(k.min_nonzero)}" for k in spec.config if k.min_nonzero],
    )
    nargs_total = sum(len(r.args) for r in spec.requests)
    lines += [
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        "typedef struct { int32_t min, max; } proto_range_t;",
        "typedef struct {",
        "  char name[PROTO_NAME_MAX + 1];",
        "  uint8_t nargs;        // request arguments",
        "  uint8_t first_arg;    // index of its first argument in proto_arg_ranges",
        "  uint8_t nreply;       // ACK fields",
        "  uint8_t since_minor;  // protocol minor that added it",
        "} proto_req_t;",
        "typedef struct {",
        "  char name[PROTO_NAME_MAX + 1];",
        "  uint8_t nfields;",
        "  uint8_t since_minor;",
        "} proto_evt_t;",
        "",
        f"#define PROTO_ARG_RANGES_COUNT {max(nargs_total, 1)}",
        "extern const proto_req_t proto_requests[PROTO_REQ_COUNT] PROTO_PGM;",
        "extern const proto_range_t proto_arg_ranges[PROTO_ARG_RANGES_COUNT] PROTO_PGM;",
        "extern const proto_evt_t proto_events[PROTO_EVT_COUNT] PROTO_PGM;",
        "",
        "static inline uint8_t proto_req_nargs(uint8_t req) { return PROTO_PGM_READ_BYTE(&proto_requests[req].nargs); }",
        "static inline uint8_t proto_req_nreply(uint8_t req) { return PROTO_PGM_READ_BYTE(&proto_requests[req].nreply); }",
        "static inline uint8_t proto_evt_nfields(uint8_t evt) { return PROTO_PGM_READ_BYTE(&proto_events[evt].nfields); }",
        "",
        "// Range of argument `arg` of request `req` (both valid indices).",
        "static inline proto_range_t proto_req_arg_range(uint8_t req, uint8_t arg) {",
        "  proto_range_t r;",
        "  PROTO_PGM_COPY(&r, &proto_arg_ranges[PROTO_PGM_READ_BYTE(&proto_requests[req].first_arg) + arg], sizeof r);",
        "  return r;",
        "}",
        "",
        "#ifdef PROTO_GEN_TABLES",
        "const proto_req_t proto_requests[PROTO_REQ_COUNT] PROTO_PGM = {",
    ]
    first = 0
    for req in spec.requests:
        lines.append(f'  {{"{req.name}", {len(req.args)}, {first}, {len(req.reply)}, {req.since}}},')
        first += len(req.args)
    lines += ["};", "const proto_range_t proto_arg_ranges[PROTO_ARG_RANGES_COUNT] PROTO_PGM = {"]
    for req in spec.requests:
        lines += [f"  {_range(f.min, f.max)},  // {req.name}.{f.name}" for f in req.args]
    if not nargs_total:
        lines.append("  {0, 0},  // no request takes arguments")
    lines += ["};", "const proto_evt_t proto_events[PROTO_EVT_COUNT] PROTO_PGM = {"]
    lines += [f'  {{"{e.name}", {len(e.fields)}, {e.since}}},' for e in spec.events]
    lines += [
        "};",
        "#endif  // PROTO_GEN_TABLES",
        "",
        "#ifdef __cplusplus",
        "}",
        "#endif",
        "#endif  // SPINRIG_PROTOCOL_GEN_H",
        "",
    ]
    return "\n".join(lines)
