"""The generator: validation of the spec, the schema hash, staleness checks and the C header."""

import re
import shutil
import subprocess
import sys

import pytest
from protocol_support import ROOT

import spinrig.protocol as P
from spinrig.protocol import _tables
from spinrig.protocol.gen import generate, schema

SPEC_TEXT = schema.SPEC_PATH.read_text(encoding="utf-8")
HEADER = ROOT / "firmware" / "core" / "protocol_gen.h"


def spec_with(tmp_path, *edits):
    """A copy of the spec with (old, new) text replacements, each required to apply."""
    text = SPEC_TEXT
    for old, new in edits:
        assert old in text, f"test needs {old!r} in spec.toml"
        text = text.replace(old, new, 1)
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return path


def problems(tmp_path, *edits) -> str:
    with pytest.raises(schema.SpecError) as err:
        schema.load(spec_with(tmp_path, *edits))
    return str(err.value)


def test_make_protocol_check_passes_on_the_committed_files():
    out = subprocess.run(["make", "-s", "protocol-check"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr


def test_check_fails_when_the_spec_changes_without_regenerating(tmp_path):
    spec = spec_with(
        tmp_path,
        (
            'name = "arm_ms"\nunit = "ms"\nmin = 500\nmax = 30000',
            'name = "arm_ms"\nunit = "ms"\nmin = 500\nmax = 20000',
        ),
    )
    out = subprocess.run(
        [sys.executable, "-m", "spinrig.protocol.gen", "--check", "--spec", str(spec)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 1
    for rel in generate.OUTPUTS:
        assert f"stale: {rel}" in out.stderr
    assert "run `make protocol`" in out.stderr


def test_a_doc_edit_leaves_the_hash_but_makes_the_document_stale(tmp_path):
    spec = spec_with(tmp_path, ('doc = "ARM window."', 'doc = "How long FIRE stays allowed after ARM."'))
    assert schema.load(spec).schema_hash == P.SCHEMA_HASH
    stale = [rel for rel, _ in generate.stale(spec, ROOT)]
    assert "protocol/PROTOCOL.md" in stale and "protocol/_tables.py" in stale


def test_generation_writes_every_output_and_is_deterministic(tmp_path):
    first = generate.generate(schema.SPEC_PATH, tmp_path / "a")
    generate.generate(schema.SPEC_PATH, tmp_path / "b")
    assert len(first) == len(generate.OUTPUTS)
    for rel in generate.OUTPUTS:
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes() == (ROOT / rel).read_bytes()
    assert generate.generate(schema.SPEC_PATH, tmp_path / "a") == []  # nothing rewritten when unchanged


@pytest.mark.parametrize(
    "edits, expected",
    [
        ([('name = "PING"', 'name = "HELLO"')], "name HELLO is used twice"),
        ([("code = 2\n", "code = 1\n")], "duplicate value 1"),
        ([("default = 1000\n", "default = 50000\n")], "config.lease_ms: default 50000 is outside 100..10000"),
        ([('kind = "enum:reasons"', 'kind = "enum:colours"')], "kind 'enum:colours' is not"),
        ([("max_frame_bytes = 128", "max_frame_bytes = 96")], "ACK COUNTERS can be 122 bytes long, more than 96"),
        ([('max = 2147483647, unit = "ms"', 'max = 4294967295, unit = "ms"')], "4294967295 is outside"),
        ([("default = 20\n", "dfault = 20\n")], "unknown key(s) dfault"),
        ([('fields = "status"', 'fields = "telemetry"')], "no record named 'telemetry'"),
        ([("max_fields = 11", "max_fields = 10")], "requests.HELLO.reply: 11 fields, more than max_fields 10"),
        ([("estop_byte = 0x18", "estop_byte = 0x41")], "must be a control byte"),
        (
            [
                (
                    '{ name = "key", kind = "enum:config", doc = "Config key id." },\n  { name = "value", kind = "config_value"',
                    '{ name = "value", kind = "config_value"',
                )
            ],
            "needs an enum:config field named key before it",
        ),
        ([('name = "ARM"\ndoc', 'name = "NARGS_PING"\ndoc')], "identifier PROTO_REQ_NARGS_PING would be defined twice"),
        ([('name = "STOP"\ndoc', 'name = "Stop"\ndoc')], "must match [A-Z][A-Z0-9_]*"),
        ([('name = "SPIN"\ndoc', 'name = "SPIN"\nsince = 3\ndoc')], "minor 3 is newer than the protocol version"),
        ([("bit = 6\n", "bit = 31\n")], "31 is outside 0..30"),
        ([("values = [0, 8, 11", "values = [0, 11, 8")], "config.valve_pin.values: must be ascending without repeats"),
        ([("values = [0, 8, 11", "values = [0, 8, 40, 11")], "config.valve_pin.values: 40 is outside 0..31"),
        (
            [("14, 15, 16, 17, 18, 19]", "14, 15, 16, 17, 18]")],
            "config.valve_pin.values: must run from min 0 to max 19",
        ),
        (
            [("values = [0, 8,", "values = [1, 8,")],
            "default 0 is outside 1, 8, 11",
        ),
        ([("min_nonzero = 20", "min_nonzero = 6000")], "config.tel_ms.min_nonzero: needs min 0, at most max"),
        (
            [("min_nonzero = 20\ndefault = 100", "min_nonzero = 200\ndefault = 100")],
            "default 100 is outside 0 or 200..5000",
        ),
        ([("manual_fire_ms = { value = 2000,", "manual_fire_ms = { value = -1,")], "constants.manual_fire_ms.value"),
    ],
)
def test_spec_problems_are_reported_by_name(tmp_path, edits, expected):
    assert expected in problems(tmp_path, *edits)


def test_every_problem_is_listed_at_once(tmp_path):
    text = problems(
        tmp_path, ("default = 1000\n", "default = 50000\n"), ("max_frame_bytes = 128", "max_frame_bytes = 96")
    )
    assert "2 problem(s)" in text and "lease_ms" in text and "COUNTERS" in text


def test_generator_exits_2_with_the_problems_on_a_bad_spec(tmp_path):
    spec = spec_with(tmp_path, ("default = 1000\n", "default = 50000\n"))
    out = subprocess.run(
        [sys.executable, "-m", "spinrig.protocol.gen", "--spec", str(spec), "--root", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and "default 50000 is outside" in out.stderr
    assert not (tmp_path / "out").exists()


def test_schema_hash_is_the_crc_of_the_canonical_text_everywhere():
    spec = schema.load()
    assert spec.schema_hash == P.crc16(spec.canonical().encode()) == P.SCHEMA_HASH
    assert re.search(rf"#define PROTO_SCHEMA_HASH\s+0x{P.SCHEMA_HASH:04X}u", HEADER.read_text())
    assert f"**0x{P.SCHEMA_HASH:04X}**" in (ROOT / "protocol" / "PROTOCOL.md").read_text()


def test_schema_hash_follows_the_wire_not_the_docs_or_the_order(tmp_path):
    base = P.SCHEMA_HASH
    doc_only = spec_with(tmp_path, ('doc = "Keepalive: renews', 'doc = "Keep-alive: renews'))
    assert schema.load(doc_only).schema_hash == base
    (tmp_path / "r").mkdir()
    ranged = spec_with(tmp_path / "r", ("min = -16000, max = 16000", "min = -20000, max = 20000"))
    assert schema.load(ranged).schema_hash != base
    # Moving a request within the file changes PROTO_REQ_* indices, not the wire: same hash.
    block = SPEC_TEXT[SPEC_TEXT.index('[[requests]]\nname = "PING"') : SPEC_TEXT.index('[[requests]]\nname = "SPIN"')]
    (tmp_path / "o").mkdir()
    moved = spec_with(
        tmp_path / "o",
        (block, ""),
        (
            "# ---------------------------------------------------------------- shared",
            block + "# ---------------------------------------------------------------- shared",
        ),
    )
    assert schema.load(moved).requests[-1].name == "PING"
    assert schema.load(moved).schema_hash == base


def _defines():
    return dict(re.findall(r"^#define (PROTO_\w+)\s+(.+?)\s*(?://.*)?$", HEADER.read_text(), re.M))


def test_header_constants_match_the_python_tables():
    d = _defines()
    assert (int(d["PROTO_VERSION_MAJOR"]), int(d["PROTO_VERSION_MINOR"])) == P.PROTOCOL_VERSION
    assert int(d["PROTO_MAX_FRAME_BYTES"]) == P.MAX_FRAME_BYTES and int(d["PROTO_SEQ_MAX"]) == P.SEQ_MAX
    assert int(d["PROTO_ESTOP_BYTE"], 16) == P.ESTOP_BYTE and d["PROTO_BAUD"] == f"{P.BAUD}UL"
    for err in P.ERRORS.values():
        assert int(d[f"PROTO_ERR_{err.name}"]) == err.code
    for req in P.REQUESTS.values():
        assert int(d[f"PROTO_REQ_{req.name}"]) == req.index
        assert int(d[f"PROTO_REPLY_NFIELDS_{req.name}"]) == len(req.reply)
    for key in P.CONFIG.values():
        assert int(d[f"PROTO_CFG_{key.name.upper()}"]) == key.id
        assert d[f"PROTO_CFG_{key.name.upper()}_DEFAULT"] == f"{key.default}L"
    for entry in P.FAULTS.entries:
        assert d[f"PROTO_FAULT_{entry.name}"] == f"(1UL << {entry.value})"
    assert int(d["PROTO_CFG_COUNT"]) == len(P.CONFIG)


USE_TABLES = """#include "protocol_gen.h"
#define DEFAULT_IF(id, name, min, max, def) + ((key) == (id) ? (def) : 0)
#define ERROR_ROW(code, name, doc) + (sizeof doc > 1 && (code) == PROTO_ERR_##name)
int check(uint8_t req, uint8_t key) {
  proto_range_t r = proto_req_arg_range(req, 0);
  long def = 0 PROTO_CFG_LIST(DEFAULT_IF);
  int errors = 0 PROTO_ERROR_LIST(ERROR_ROW);
  return (int)(r.min + def) + proto_req_nargs(req) + errors + PROTO_CFG_LEASE_MS_DEFAULT;
}
"""


@pytest.mark.parametrize(
    "compiler, flags, ext",
    [
        ("gcc", ["-std=c99", "-Wpedantic"], "c"),
        ("g++", ["-std=c++11"], "cpp"),
        ("avr-gcc", ["-mmcu=atmega328p", "-Os", "-std=gnu99"], "c"),
        ("avr-g++", ["-mmcu=atmega328p", "-Os"], "cpp"),
    ],
)
def test_header_and_frame_c_compile_warning_free(tmp_path, compiler, flags, ext):
    if shutil.which(compiler) is None:
        pytest.fail(f"{compiler} is not installed (make setup provisions it)")
    src = tmp_path / f"use.{ext}"
    src.write_text(USE_TABLES)
    base = [compiler, *flags, "-Wall", "-Wextra", "-Werror", f"-I{ROOT / 'firmware' / 'core'}", "-c"]
    out = subprocess.run([*base, str(src), "-o", str(tmp_path / "use.o")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    if ext == "c":
        frame_c = ROOT / "firmware" / "core" / "frame.c"
        out = subprocess.run([*base, str(frame_c), "-o", str(tmp_path / "frame.o")], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr


def test_avr_tables_live_in_flash_not_ram(tmp_path):
    obj = tmp_path / "frame.o"
    subprocess.run(
        [
            "avr-gcc",
            "-mmcu=atmega328p",
            "-Os",
            "-std=gnu99",
            f"-I{ROOT / 'firmware' / 'core'}",
            "-c",
            str(ROOT / "firmware" / "core" / "frame.c"),
            "-o",
            str(obj),
        ],
        check=True,
    )
    sections = subprocess.run(["avr-size", "-A", str(obj)], capture_output=True, text=True, check=True).stdout
    sizes = {m[0]: int(m[1]) for m in re.findall(r"^(\.[\w.]+)\s+(\d+)", sections, re.M)}
    assert sizes.get(".data", 0) == 0 and sizes.get(".bss", 0) == 0
    assert sizes[".progmem.data"] > 0


def test_protocol_md_documents_every_message_error_and_key():
    doc = (ROOT / "protocol" / "PROTOCOL.md").read_text()
    for name in [*P.REQUESTS, *P.EVENTS]:
        assert f"### {name}" in doc
    for err in P.ERRORS.values():
        assert f"| {err.code} | `{err.name}` |" in doc
    for key in P.CONFIG.values():
        assert f"| {key.id} | `{key.name}` |" in doc
    for section in ("## Frames", "### CRC", "### Emergency stop", "## Units", "## Versioning", "### Schema hash"):
        assert section in doc
    assert "{{" not in doc


def _compile_commands(tmp_path, spec) -> subprocess.CompletedProcess:
    """firmware/core/commands.cpp checked by g++ against the header generated from `spec`."""
    core = tmp_path / "core"
    shutil.copytree(ROOT / "firmware" / "core", core)
    generate.generate(spec, tmp_path / "out")
    shutil.copy(tmp_path / "out" / generate.c_header.HEADER_PATH, core / "protocol_gen.h")
    return subprocess.run(
        ["g++", "-std=gnu++11", "-fsyntax-only", "-Wall", "-Wextra", "-Werror", f"-I{core}"]
        + [f"-I{ROOT / 'firmware' / 'include'}", str(core / "commands.cpp")],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_handler_table_is_built_from_the_request_list(tmp_path):
    assert _compile_commands(tmp_path, schema.SPEC_PATH).returncode == 0
    # PING moved to the end of the spec: a new PROTO_REQ_* order, and the table follows it.
    block = SPEC_TEXT[SPEC_TEXT.index('[[requests]]\nname = "PING"') : SPEC_TEXT.index('[[requests]]\nname = "SPIN"')]
    (tmp_path / "moved").mkdir()
    shared = "# ---------------------------------------------------------------- shared"
    moved = spec_with(tmp_path / "moved", (block, ""), (shared, block + shared))
    assert _compile_commands(tmp_path / "moved", moved).returncode == 0
    header = (tmp_path / "moved" / "out" / generate.c_header.HEADER_PATH).read_text()
    assert "X(15, PING, ping)" in header and "X(1, SPIN, spin)" in header


def test_a_request_without_its_handler_does_not_compile(tmp_path):
    spec = spec_with(
        tmp_path,
        (
            '[[requests]]\nname = "COUNTERS"',
            '[[requests]]\nname = "NOTHING"\ndoc = "Does nothing."\nargs = []\nreply = []\n\n'
            '[[requests]]\nname = "COUNTERS"',
        ),
    )
    out = _compile_commands(tmp_path, spec)
    assert out.returncode != 0 and "nothing" in out.stderr


def test_the_runtime_does_not_import_the_generators():
    code = "import sys, spinrig.protocol; print(sorted(m for m in sys.modules if m.startswith('spinrig.protocol')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    loaded = eval(out.stdout)
    assert "spinrig.protocol.codec" in loaded
    assert not [m for m in loaded if m.startswith("spinrig.protocol.gen")], loaded


def _canonical_from_the_tables() -> str:
    """The canonical text built as PROTOCOL.md's "Schema hash" describes it, from the runtime tables."""

    def field(role, f):
        return f"{role} {f.name} {f.kind} {f.min} {f.max} {f.unit}".rstrip()

    lines = [
        f"protocol spinrig {P.PROTOCOL_VERSION[0]}.{P.PROTOCOL_VERSION[1]}",
        f"frame {P.BAUD} 8N1 {P.MAX_FRAME_BYTES} {P.MAX_FIELDS} {P.SEQ_MAX} {P.ESTOP_BYTE} CRC-16/CCITT-FALSE",
        *(f"constant {name} {value} {unit}".rstrip() for name, value, unit, _ in _tables.CONSTANTS),
    ]
    for table in ("states", "reasons", "config_status"):
        lines += [f"enum {table} {e.value} {e.name}" for e in sorted(P.ENUMS[table].entries, key=lambda e: e.value)]
    for table in ("faults", "flags", "caps", "reset_causes"):
        lines += [f"bits {table} {e.value} {e.name}" for e in sorted(P.BITS[table].entries, key=lambda e: e.value)]
    lines += [f"error {code} {P.ERRORS[code].name}" for code in sorted(P.ERRORS)]
    for name in sorted(P.REQUESTS):
        req = P.REQUESTS[name]
        lines += [f"request {name} {req.since}", *(field("arg", f) for f in req.args)]
        lines += [field("reply", f) for f in req.reply]
    for name in sorted(P.EVENTS):
        lines += [f"event {name} {P.EVENTS[name].since}", *(field("field", f) for f in P.EVENTS[name].fields)]
    for key_id in sorted(P.CONFIG_BY_ID):
        key = P.CONFIG_BY_ID[key_id]
        lines.append(f"config {key.id} {key.name} {key.min} {key.max} {key.unit}".rstrip())
        if key.values:
            lines.append(f"config_values {key.id} " + " ".join(map(str, key.values)))
        if key.min_nonzero:
            lines.append(f"config_min_nonzero {key.id} {key.min_nonzero}")
    lines.append(f"config_version {_tables.CONFIG_VERSION}")
    return "".join(line + "\n" for line in lines)


def test_the_schema_hash_is_recomputed_from_the_rule_and_the_text_in_protocol_md():
    doc = (ROOT / "protocol" / "PROTOCOL.md").read_text()
    section = doc[doc.index("### Schema hash") : doc.index("## Limits")]
    documented = re.search(r"```\n(protocol spinrig .*?)```", section, re.S).group(1)
    rebuilt = _canonical_from_the_tables()
    assert rebuilt == documented
    assert P.crc16(rebuilt.encode("ascii")) == P.SCHEMA_HASH
    assert f"of the whole text below, 0x{P.SCHEMA_HASH:04X}" in section
    first = rebuilt.splitlines(keepends=True)[0]
    assert f"first line alone with its LF is\n0x{P.crc16(first.encode()):04X}" in section.replace(" 0x", "\n0x")


def test_tel_ms_allows_0_or_its_min_nonzero_up_and_the_header_checks_the_same():
    tel = P.CONFIG["tel_ms"]
    assert tel.min_nonzero == 20 and tel.describe_values() == "0 or 20..5000"
    assert [v for v in (0, 1, 5, 19, 20, 5000, 5001) if tel.allows(v)] == [0, 20, 5000]
    header = HEADER.read_text()
    assert "#define PROTO_CFG_TEL_MS_MIN_NONZERO" in header and "X(23, TEL_MS, 20L)" in header
    assert "#define PROTO_MANUAL_FIRE_MS" in header and _tables.MANUAL_FIRE_MS == 2000
