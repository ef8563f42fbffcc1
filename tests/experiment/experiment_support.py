"""Shared pieces of the experiment-workflow tests: private XDG dirs and running `rig` in-process."""

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

FIXTURES = Path(__file__).resolve().parent / "fixtures"


@pytest.fixture
def xdg(tmp_path, monkeypatch):
    """Private data/config/cache dirs, so no test touches the user's shot log or profiles."""
    dirs = {name: tmp_path / name for name in ("data", "config", "cache")}
    for name, path in dirs.items():
        path.mkdir()
        monkeypatch.setenv(f"XDG_{name.upper()}_HOME", str(path))
    for name in ("RIG_DB", "RIG_JSON", "RIG_PORT", "RIG_BAUD", "RIG_VERBOSE", "RIG_MODEL", "RIG_AERO", "RIG_PROFILE"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.delenv("RIG_VIEW", raising=False)  # no test serves a page it did not ask for
    return dirs


def rig(*args):
    """Run `rig ARGS...` in-process as the console script would; returns click's Result."""
    from spinrig.host.cli.main import main

    return CliRunner().invoke(main, [str(a) for a in args], prog_name="rig")


def rig_json(*args):
    result = rig(*args)
    assert result.exit_code == 0, result.output + result.stderr
    return json.loads(result.stdout)


def one_line_error(result, code):
    """The documented failure shape: exit `code`, one line on stderr, nothing on stdout."""
    assert result.exit_code == code, (result.exit_code, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]
