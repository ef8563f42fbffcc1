"""Generates the protocol's derived files from protocol/spec.toml, or checks that they are current.

python -m spinrig.protocol.gen            # validate the spec, write every generated file
python -m spinrig.protocol.gen --check    # regenerate into a temp dir, fail if any differs
python -m spinrig.protocol.gen --crc BODY # CRC of a frame body (for hand-written vectors)
python -m spinrig.protocol.gen --canonical  # print the text the schema hash is taken of
"""

from __future__ import annotations

import argparse
import difflib
import sys
import tempfile
from pathlib import Path

from ..crc import crc16
from . import c_header, doc, py_tables, schema, vectors

ROOT = Path(__file__).resolve().parents[2]

# repo-relative path -> renderer(spec) -> text
OUTPUTS = {
    c_header.HEADER_PATH: c_header.render,
    py_tables.TABLES_PATH: py_tables.render,
    doc.DOC_PATH: doc.render,
    vectors.VECTORS_PATH: vectors.render,
}


def generate(spec_path: Path, out_root: Path) -> list[Path]:
    """Write every output under out_root; returns the files whose content changed."""
    spec = schema.load(spec_path)
    changed = []
    for rel, render in OUTPUTS.items():
        path = out_root / rel
        text = render(spec)
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            changed.append(path)
    return changed


def stale(spec_path: Path, root: Path) -> list[tuple[str, list[str]]]:
    """(path, unified diff lines) of every committed output that differs from a fresh generation."""
    out = []
    with tempfile.TemporaryDirectory(prefix="spinrig-protocol-") as tmp:
        generate(spec_path, Path(tmp))
        for rel in OUTPUTS:
            fresh = (Path(tmp) / rel).read_text(encoding="utf-8").splitlines(keepends=True)
            committed_path = root / rel
            committed = (
                committed_path.read_text(encoding="utf-8").splitlines(keepends=True) if committed_path.exists() else []
            )
            if fresh != committed:
                out.append(
                    (rel, list(difflib.unified_diff(committed, fresh, f"{rel} (committed)", f"{rel} (from spec)", n=1)))
                )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m spinrig.protocol.gen", description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=schema.SPEC_PATH, help="spec file (default: %(default)s)")
    parser.add_argument("--root", type=Path, default=ROOT, help="repository root to write into or check")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="fail if a generated file is stale")
    mode.add_argument("--crc", metavar="BODY", help="print the CRC of BODY (the bytes between '$' and '*')")
    mode.add_argument("--canonical", action="store_true", help="print the canonical spec text")
    args = parser.parse_args(argv)
    if args.crc is not None:
        body = args.crc.encode("latin-1")
        print(f"${args.crc}*{crc16(body):04X}")
        return 0
    try:
        if args.canonical:
            sys.stdout.write(schema.load(args.spec).canonical())
            return 0
        if args.check:
            problems = stale(args.spec, args.root)
            for rel, diff in problems:
                sys.stderr.write(f"stale: {rel}\n" + "".join(diff[:40]))
            if problems:
                sys.stderr.write("protocol-check: generated files are stale: run `make protocol` and commit\n")
                return 1
            print(f"protocol-check: {len(OUTPUTS)} generated files match {args.spec.name}")
            return 0
        changed = generate(args.spec, args.root)
    except schema.SpecError as exc:
        sys.stderr.write(f"{exc}\n")
        return 2
    for path in changed:
        print(f"wrote {path.relative_to(args.root) if path.is_relative_to(args.root) else path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
