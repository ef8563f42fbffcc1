"""Fuzzing `rig` in-process: generated arguments for every command, generated session files to import.

Every input must end as the CLI promises: exit 0, or one line on stderr with a documented code
(never 1, never a traceback), and an input that is refused writes nothing. Each example runs
in a fresh folder holding a small shot log; device commands meet a port that fails at once.
FUZZ_SCALE=N multiplies the number of examples (the default totals 10,000 inputs).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import click
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spinrig.host.cli.main import cli, main

pytestmark = pytest.mark.slow  # about 1.5 min: `make test-quick` leaves it out

SCALE = float(os.environ.get("FUZZ_SCALE", "1"))
DEAD_PORT = "/nonexistent/rig-fuzz-port"
# `rig emulator` runs the emulated rig in the foreground until told to quit: not a one-shot command
NOT_FUZZED = {("emulator",)}
DOCUMENTED_EXITS = {0, 2, 3, 4, 5}
RUNS = {"inputs": 0, "internal_errors": 0}

INTERESTING = [
    "",
    "-",
    "--",
    "0",
    "-0",
    "1",
    "-1",
    "3",
    "-10",
    "16",
    "-16",
    "16.5",
    "99",
    "1000000000",
    "9" * 30,
    "nan",
    "inf",
    "-inf",
    "1e309",
    "1e-320",
    "1e26",
    "0.001",
    "s1",
    "essay",
    "new-one",
    "../../evil",
    "a/b",
    "\x1b[31mred",
    "\x1b]0;title\x07",
    "new\nline",
    "weird name $(id)",
    "n" * 300,
    "out.png",
    "out.csv",
    "out.svg",
    "missing/x.png",
    "/proc/x.png",
    "/dev/full",
    "/dev/null",
    ".",
    "doc.json",
    "doc.csv",
    "mu=0.4",
    "mu=nan",
    "mu=",
    "x=1",
    "=",
    "-10,10",
    "4,4",
    "1,2,3",
    ",",
    "rig",
    "physics",
    "slide",
    "roll",
    "essay",
    "mc",
    "minmax",
    "valve_ms",
    "enc_ppr",
    "kp",
    "5s",
    "800ms",
    "-5s",
    "200,350,500",
    "500,300",
    "100,100",
    "as-given",
    "random",
    "quarter",
    "rev",
    DEAD_PORT,
    "slide/physics",
    "mu,e_y",
    "é",
    "\x00",
]
WORDS = st.text(alphabet=st.characters(codec="utf-8", exclude_characters=":"), max_size=12)
NUMBERS = st.one_of(
    st.integers(min_value=-(10**40), max_value=10**40).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)
VALUES = st.one_of(st.sampled_from(INTERESTING), WORDS, NUMBERS)


def _leaf_commands(group=cli, path=()):
    ctx = click.Context(group)
    for name in group.list_commands(ctx):
        command = group.get_command(ctx, name)
        if isinstance(command, click.Group):
            yield from _leaf_commands(command, path + (name,))
        elif path + (name,) not in NOT_FUZZED:
            yield path + (name,), command


COMMANDS = sorted(_leaf_commands(), key=lambda item: item[0])


def _option_value(param):
    if isinstance(param.type, click.Choice):
        return st.one_of(st.sampled_from(list(param.type.choices)), VALUES)
    return VALUES


def _arguments(command):
    """Strategy: a list of tokens mixing the command's options (with values) and positionals."""
    pieces = [VALUES.map(lambda v: [v])]
    for param in command.params:
        if param.name == "verbose":  # -v prints the traceback behind an error by design
            continue
        if isinstance(param, click.Option):
            names = st.sampled_from(param.opts + param.secondary_opts)
            if param.is_flag or param.count:
                pieces.append(names.map(lambda n: [n]))
            else:
                pieces.append(st.tuples(names, _option_value(param)).map(list))
        elif isinstance(param, click.Argument) and isinstance(param.type, click.Choice):
            pieces.append(st.sampled_from(list(param.type.choices)).map(lambda v: [v]))
    return st.lists(st.one_of(pieces), max_size=5).map(lambda parts: [t for part in parts for t in part])


GLOBAL = st.lists(
    st.one_of(
        st.just(["--json"]),
        st.tuples(st.just("--port"), st.sampled_from([DEAD_PORT, "", "x", "foo://x", "COM99"])).map(list),
        st.tuples(st.just("--baud"), st.sampled_from(["115200", "0", "x", "9600", "-1"])).map(list),
    ),
    max_size=2,
).map(lambda parts: [t for part in parts for t in part])


# one strategy per command, built once (a flatmap would build and validate them for every example)
ARGVS = st.one_of(
    [
        st.tuples(GLOBAL, _arguments(command)).map(lambda t, path=path: t[0] + list(path) + t[1])
        for path, command in COMMANDS
    ]
)


@pytest.fixture(scope="module")
def seed_folder(tmp_path_factory):
    """A folder with a shot log holding session s1 (two settings x two trials) and two files to import.

    In memory where the OS offers it (/dev/shm): the log's fsyncs then cost nothing, and ten
    thousand runs take seconds of disk time instead of minutes on a busy machine."""
    memory = Path("/dev/shm")
    if memory.is_dir() and os.access(memory, os.W_OK):
        base = Path(tempfile.mkdtemp(prefix="rig-fuzz-", dir=memory))
        folder = base / "seed"
        folder.mkdir()
    else:
        base, folder = None, tmp_path_factory.mktemp("fuzz-seed")
    with _inside(folder):
        assert main(["session", "new", "s1", "--spins", "-4,4", "--trials", "2"]) == 0
        doc = {
            "format": "spinrig-session",
            "schema": 2,
            "session": {"name": "x", "spins": [4.0], "trials": 1},
            "plan": [{"position": 0, "setting_hz": 4.0, "trial": 1}],
            "shots": [{"setting_hz": 4.0, "trial": 1, "distance_m": 3.1}],
        }
        (folder / "doc.json").write_text(json.dumps(doc))
        (folder / "doc.csv").write_text("setting_hz,trial,distance_m\n4,1,3.1\n")
    yield folder
    if base is not None:
        shutil.rmtree(base, ignore_errors=True)


def _tree(folder):
    """Every file under `folder` with its size and time; SQLite's empty -wal and its -shm index,
    which a reader of a WAL log leaves beside it, are bookkeeping, not data."""
    tree = {}
    for path in sorted(folder.rglob("*")):
        info = path.stat()
        name = str(path.relative_to(folder))
        if name.endswith("-shm") or (name.endswith("-wal") and info.st_size == 0):
            continue
        tree[name] = "folder" if path.is_dir() else (info.st_size, info.st_mtime_ns)
    return tree


@contextlib.contextmanager
def _inside(folder):
    """Run with `folder` as working dir, XDG home and shot log; stdin at EOF; the port dead."""
    saved_env, saved_cwd, saved_stdin = dict(os.environ), os.getcwd(), sys.stdin
    for name in ("RIG_DB", "RIG_JSON", "RIG_VERBOSE", "RIG_MODEL", "RIG_AERO", "RIG_PROFILE", "RIG_BAUD"):
        os.environ.pop(name, None)
    os.environ.update(
        XDG_DATA_HOME=str(folder / "data"),
        XDG_CONFIG_HOME=str(folder / "config"),
        XDG_CACHE_HOME=str(folder / "cache"),
        RIG_PORT=DEAD_PORT,
        COLUMNS="80",
        MPLCONFIGDIR=str(folder.parent / "matplotlib"),  # the library's own font cache
    )
    os.chdir(folder)
    with open(os.devnull) as stdin:
        sys.stdin = stdin
        try:
            yield
        finally:
            sys.stdin = saved_stdin
            os.chdir(saved_cwd)
            os.environ.clear()
            os.environ.update(saved_env)


class Workspace:
    """One folder reused by every example: restored from the seed only after a run changed it."""

    def __init__(self, seed):
        self.seed, self.folder = seed, seed.parent / f"{seed.name}-work"
        self.reset()

    def reset(self):
        shutil.rmtree(self.folder, ignore_errors=True)
        shutil.copytree(self.seed, self.folder)
        self.tree = _tree(self.folder)

    def run(self, argv, files=None):
        """`rig ARGV` here: (exit code, stdout, stderr, whether it changed any file)."""
        for name, data in (files or {}).items():
            (self.folder / name).write_bytes(data)
        before = _tree(self.folder)
        out, err = io.StringIO(), io.StringIO()
        with _inside(self.folder), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
        after = _tree(self.folder)
        changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
        return code, out.getvalue(), err.getvalue(), changed

    def clean(self):
        if _tree(self.folder) != self.tree:
            self.reset()


@pytest.fixture(scope="module")
def workspace(seed_folder):
    return Workspace(seed_folder)


def check_outcome(argv, code, stdout, stderr, changed):
    RUNS["inputs"] += 1
    if code == 1 or "Traceback" in stderr or "internal error" in stderr:
        RUNS["internal_errors"] += 1
    assert code in DOCUMENTED_EXITS, (argv, code, stderr)
    assert "Traceback" not in stderr and "internal error" not in stderr, (argv, stderr)
    if code != 0:
        # the live view's address (--view) is printed when it starts, before the rig is reached
        error_lines = [line for line in stderr.strip().splitlines() if not line.startswith("live view: ")]
        assert len(error_lines) == 1, (argv, stderr)
        assert "\x1b" not in stderr, (argv, stderr)
        assert not changed, (argv, "a refused input wrote files", changed, stderr)


def fuzz(examples):
    return settings(
        max_examples=max(1, int(examples * SCALE)),
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.data_too_large],
    )


@fuzz(6500)
@given(argv=ARGVS)
def test_every_command_answers_any_arguments_with_a_documented_outcome(workspace, argv):
    try:
        check_outcome(argv, *workspace.run(argv))
    finally:
        workspace.clean()


# ------------------------------------------------------------------------------ session import

JSON_VALUES = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(min_value=-(10**30), max_value=10**30),
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from(INTERESTING),
        WORDS,
    ),
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(WORDS, inner, max_size=3)),
    max_leaves=6,
)
SESSION_KEYS = ["name", "created_at", "trials", "order_mode", "seed", "source", "note", "spins"]
SHOT_KEYS = ["setting_hz", "trial", "status", "spin_hz", "spin_source", "distance_m", "first_bounce_m", "note"]


def _base_document():
    return {
        "format": "spinrig-session",
        "schema": 2,
        "session": {"name": "imp", "trials": 1, "order_mode": "as-given", "spins": [4.0], "note": ""},
        "plan": [{"position": 0, "setting_hz": 4.0, "trial": 1}],
        "shots": [{"setting_hz": 4.0, "trial": 1, "status": "ok", "distance_m": 3.1, "spin_hz": 4.0}],
    }


def _part(doc, where):
    """The object of a document that a mutation changes (None when an earlier one took it away)."""
    if where == "top":
        return doc, ["format", "schema", "session", "plan", "shots"]
    if where == "session":
        return doc.get("session"), SESSION_KEYS
    items = doc.get("plan" if where == "plan" else "shots")
    first = items[0] if isinstance(items, list) and items else None
    return first, (["position", "setting_hz", "trial"] if where == "plan" else SHOT_KEYS)


@st.composite
def documents(draw):
    doc = _base_document()
    for _ in range(draw(st.integers(1, 4))):
        where = draw(st.sampled_from(["top", "session", "plan", "shot"]))
        target, keys = _part(doc, where)
        if not isinstance(target, dict):
            continue
        key = draw(st.one_of(st.sampled_from(keys), WORDS))
        if draw(st.booleans()):
            target.pop(key, None)
        else:
            target[key] = draw(JSON_VALUES)
    text = json.dumps(doc, allow_nan=True)
    if draw(st.integers(0, 9)) == 0:  # now and then a document cut short or wrapped deeply
        text = draw(st.sampled_from([text[: len(text) // 2], "[" * 50_000 + text + "]" * 50_000]))
    return text.encode("utf-8")


CELLS = st.one_of(st.sampled_from(INTERESTING), WORDS, NUMBERS).filter(lambda c: "\x00" not in c)


@st.composite
def csv_files(draw):
    columns = draw(
        st.lists(st.sampled_from(["setting_hz", "trial", "distance_m", "spin_hz", "status", "note"]), min_size=1).map(
            lambda cs: list(dict.fromkeys(["setting_hz", "trial", *cs]))
        )
    )
    rows = draw(st.lists(st.lists(CELLS, max_size=len(columns) + 1), max_size=4))
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(columns)
    writer.writerows(rows)
    return out.getvalue().encode("utf-8")


def _check_import(workspace, name, data, extra):
    argv = ["session", "import", name, *extra]
    try:
        code, stdout, stderr, changed = workspace.run(argv, {name: data})
        check_outcome(argv, code, stdout, stderr, changed)
        if code == 0:  # whatever entered the log can be shown, exported and reported
            listing = io.StringIO()
            with (
                _inside(workspace.folder),
                contextlib.redirect_stdout(listing),
                contextlib.redirect_stderr(io.StringIO()),
            ):
                assert main(["--json", "session", "list"]) == 0, argv
            listed = [s["name"] for s in json.loads(listing.getvalue())]
            with (
                _inside(workspace.folder),
                contextlib.redirect_stdout(io.StringIO()),
                contextlib.redirect_stderr(io.StringIO()),
            ):
                names = [s for s in listed if main(["session", "show", s]) == 0]
                assert names, (argv, "an imported session cannot be shown")
                for command in (["session", "export", names[0]], ["session", "export", names[0], "--json"]):
                    assert main(command) == 0, (argv, command)
                assert main(["report", names[0]]) in (0, 2), argv
    finally:
        (workspace.folder / name).unlink(missing_ok=True)
        workspace.clean()


@fuzz(1800)
@given(data=documents(), extra=st.sampled_from([[], ["--name", "custom"], ["--name", "s1"]]))
def test_any_json_document_imports_whole_or_not_at_all(workspace, data, extra):
    _check_import(workspace, "imp.json", data, extra)


@fuzz(1700)
@given(data=csv_files(), extra=st.sampled_from([[], ["--name", "custom"]]))
def test_any_csv_file_imports_whole_or_not_at_all(workspace, data, extra):
    _check_import(workspace, "shots.csv", data, extra)


def test_fuzz_figures(capsys):
    """The running totals of this module's fuzz tests (shown with -s; the tests above assert)."""
    with capsys.disabled():
        print(f"\nfuzz: {RUNS['inputs']} inputs, {RUNS['internal_errors']} internal errors")
    assert RUNS["internal_errors"] == 0
