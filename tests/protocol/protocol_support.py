"""Helpers of the protocol tests: the vector files and native (gcc) builds of frame.c."""

import json
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VECTOR_DIR = ROOT / "protocol" / "vectors"


def load_vectors():
    """(file stem, vector) for every vector of every file in protocol/vectors."""
    out = []
    for path in sorted(VECTOR_DIR.glob("*.json")):
        out += [(path.stem, v) for v in json.loads(path.read_text(encoding="utf-8"))["vectors"]]
    return out


def vector_bytes(vector) -> bytes:
    """Vector inputs are JSON strings holding one byte per character (latin-1)."""
    return vector["input"].encode("latin-1")


def build_native(target: str) -> Path:
    """Builds build/protocol/<target> through protocol/protocol.mk (a no-op when up to date)."""
    out = subprocess.run(["make", "-s", f"build/protocol/{target}"], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        pytest.fail(f"building {target} failed:\n{out.stdout}{out.stderr}")
    return ROOT / "build" / "protocol" / target
