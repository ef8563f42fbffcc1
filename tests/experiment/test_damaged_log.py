"""A damaged shot log, a read-only mount, a full disk, a second run through a symlink: one line each."""

import hashlib
import os
import shutil
import sqlite3
import subprocess
import sys

import pytest
from experiment_support import FIXTURES, one_line_error, rig, rig_json, xdg  # noqa: F401  (fixture)

import spinrig.host.experiment.campaign as campaign
from spinrig.host.experiment import api
from spinrig.host.experiment.shotlog import SCHEMA_VERSION, ShotLog, ShotLogError

UNSHARE = shutil.which("unshare")


def _log_with_a_session(path):
    assert rig("session", "new", "sweep", "--spins", "-4,4", "--trials", "2", "--db", path).exit_code == 0
    with sqlite3.connect(path) as db:  # a clean close folds the WAL back in: one file to compare
        db.execute("PRAGMA journal_mode=DELETE")
    return path


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _damage(path, *statements):
    db = sqlite3.connect(path, isolation_level=None)
    for statement in statements:
        db.execute(statement)
    db.close()


DAMAGES = {
    "user_version below the schema": ("PRAGMA user_version = 1",),
    "shots table dropped": ("DROP TABLE shots",),
    "plan table renamed": ("ALTER TABLE plan RENAME TO plan_old",),
    "a column renamed": ("ALTER TABLE sessions RENAME COLUMN note TO remark",),
}


@pytest.mark.parametrize("damage", DAMAGES, ids=list(DAMAGES))
@pytest.mark.parametrize(
    "command",
    [
        ("session", "new", "other", "--spins", "4"),
        ("session", "list"),
        ("session", "show", "sweep"),
        ("report", "sweep"),
        ("session", "import", "--essay", "essay"),
    ],
    ids=lambda c: " ".join(c[:2]),
)
def test_a_damaged_schema_is_refused_and_left_untouched(xdg, tmp_path, damage, command):
    (tmp_path / "logs").mkdir()
    path = _log_with_a_session(tmp_path / "logs" / "log.sqlite3")
    _damage(path, *DAMAGES[damage])
    before = _digest(path)
    line = one_line_error(rig(*command, "--db", path), 2)
    assert "left untouched" in line or "schema" in line, line
    assert _digest(path) == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["log.sqlite3"]


def test_unreadable_spins_of_a_session_are_one_line_errors(xdg, tmp_path):
    path = _log_with_a_session(tmp_path / "log.sqlite3")
    _damage(path, "UPDATE sessions SET spins_json = 'abc'")
    for command in (("session", "show", "sweep"), ("session", "list"), ("report", "sweep")):
        assert "unreadable spins" in one_line_error(rig(*command, "--db", path), 2)


@pytest.mark.parametrize("device", ["/dev/null", "/dev/zero"])
def test_a_device_as_the_log_is_refused(xdg, device):
    assert "not a regular file" in one_line_error(rig("session", "new", "s", "--spins", "4", "--db", device), 2)
    assert "not a regular file" in one_line_error(rig("session", "list", "--db", device), 2)


def _in_namespace(script, tmp_path):
    """Run a shell script as root of a private mount namespace (unprivileged user namespace)."""
    probe = subprocess.run([UNSHARE, "-rm", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("no unprivileged mount namespaces here")
    rig_cmd = f"{sys.executable} -m spinrig.host.cli.main"
    return subprocess.run(
        [UNSHARE, "-rm", "sh", "-ec", script.replace("RIG", rig_cmd)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )


@pytest.mark.skipif(UNSHARE is None, reason="needs unshare(1)")
def test_on_a_read_only_mount_readers_work_and_writers_say_read_only(xdg, tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    path = _log_with_a_session(folder / "log.sqlite3")
    _damage(path, "PRAGMA journal_mode=WAL")  # the mode rig leaves a log in, with no -shm beside it
    result = _in_namespace(
        f"mount --bind -o ro {folder} {folder}\n"
        f"RIG session list --db {path}\n"
        f"RIG session show sweep --db {path} >/dev/null\n"
        f"RIG session export sweep --db {path} >/dev/null\n"
        f"RIG session new other --spins 4 --db {path} || echo exit=$?",
        tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert "sweep" in result.stdout and "exit=2" in result.stdout
    assert result.stderr.count("\n") == 1 and "read-only" in result.stderr, result.stderr


@pytest.mark.skipif(UNSHARE is None, reason="needs unshare(1)")
def test_on_a_full_disk_readers_work_and_a_writer_says_the_disk_is_full(xdg, tmp_path):
    folder = tmp_path / "small"
    folder.mkdir()
    seed = _log_with_a_session(tmp_path / "seed.sqlite3")
    result = _in_namespace(
        f"mount -t tmpfs -o size=256k tmpfs {folder}\n"
        f"cp {seed} {folder}/log.sqlite3\n"
        f"RIG session list --db {folder}/log.sqlite3 >/dev/null\n"
        f"dd if=/dev/zero of={folder}/filler bs=4k 2>/dev/null || true\n"
        f"RIG session list --db {folder}/log.sqlite3\n"
        f"RIG session new other --spins -12,-8,-4,0,4,8,12 --trials 100 --db {folder}/log.sqlite3 || echo exit=$?",
        tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert "sweep" in result.stdout and "exit=2" in result.stdout, result.stdout
    assert result.stderr.count("\n") == 1 and "disk is full" in result.stderr, result.stderr


def test_the_run_lock_holds_through_a_symlink_to_the_same_log(xdg, tmp_path):
    path = _log_with_a_session(tmp_path / "log.sqlite3")
    (tmp_path / "alias.sqlite3").symlink_to(path)
    with ShotLog(path) as log, campaign.run_lock(log.path, "sweep"):
        with ShotLog(tmp_path / "alias.sqlite3") as alias:
            with pytest.raises(ShotLogError, match="being run by another process"):
                with campaign.run_lock(alias.path, "sweep"):
                    pass
            with campaign.run_lock(alias.path, "other"):  # another session of that log may run
                pass
    with campaign.run_lock(tmp_path / "alias.sqlite3", "sweep"):  # released with its holder
        pass


def test_the_run_lock_holds_through_a_hard_link_and_for_a_name_no_file_may_have(xdg, tmp_path):
    path = _log_with_a_session(tmp_path / "log.sqlite3")
    twin = tmp_path / "Log-Copy.sqlite3"
    os.link(path, twin)  # another name of the same file, which no path resolution reveals
    for name in ("sweep", "a/b c $(id)\n"):
        with campaign.run_lock(path, name):
            with pytest.raises(ShotLogError, match="being run by another process"):
                with campaign.run_lock(twin, name):
                    pass
        with campaign.run_lock(twin, name):
            pass
    assert all(p.parent == tmp_path for p in tmp_path.glob(".spinrig-*.run-lock"))


def test_readers_never_change_the_file(xdg, tmp_path):
    path = _log_with_a_session(tmp_path / "log.sqlite3")
    before = _digest(path)
    for command in (("session", "list"), ("session", "show", "sweep"), ("session", "export", "sweep")):
        assert rig(*command, "--db", path).exit_code == 0
    assert rig_json("session", "list", "--json", "--db", path)[0]["planned"] == 4
    assert _digest(path) == before


def test_notes_and_names_reach_the_terminal_without_their_escape_codes(xdg, tmp_path):
    path = tmp_path / "log.sqlite3"
    note = "ball 3 \x1b]0;owned\x07 \x1b[2J\u202eevil"
    assert rig("session", "new", "sweep", "--spins", "4", "--note", note, "--db", path).exit_code == 0
    _damage(
        path,
        "INSERT INTO sessions (name, created_at, spins_json, trials, order_mode)"
        " VALUES ('old\x1b[31m', '2026-01-01T00:00:00Z', '[4.0]', 1, 'as-given')",
    )
    shown = rig("session", "show", "sweep", "--db", path).stdout
    listed = rig("session", "list", "--db", path).stdout
    for text in (shown, listed):
        assert "\x1b" not in text and "\x07" not in text and "\u202e" not in text
    assert "note: ball 3 \\x1b]0;owned\\x07 \\x1b[2J\\u202eevil" in shown
    assert "old\\x1b[31m" in listed
    assert rig_json("session", "show", "sweep", "--json", "--db", path)["session"]["note"] == note


def _v1_log(path):
    raw = sqlite3.connect(path)
    raw.executescript((FIXTURES / "shotlog_v1.sql").read_text())
    raw.close()
    return path


def test_readers_upgrade_an_older_writable_log_in_place_as_a_writer_would(xdg, tmp_path):
    path = _v1_log(tmp_path / "old.sqlite3")
    listed = rig_json("session", "list", "--json", "--db", path)
    assert [(r["name"], r["planned"], r["measured"]) for r in listed] == [("court-march", 4, 3)]
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert "court-march" in rig("report", "court-march", "--db", path).stdout


@pytest.mark.skipif(UNSHARE is None, reason="needs unshare(1)")
def test_readers_read_an_older_log_on_a_read_only_mount_from_an_upgraded_copy(xdg, tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    path = _v1_log(folder / "old.sqlite3")
    before = _digest(path)
    api_script = (
        "from spinrig.host.experiment import api\n"
        f"with api.open_log({str(path)!r}) as log: print([s.spin_hz for s in log.shots('court-march')])"
    )
    result = _in_namespace(
        f"mount --bind -o ro {folder} {folder}\n"
        f"RIG session list --db {path}\n"
        f"RIG report court-march --db {path} --format csv\n"
        f'{sys.executable} -c "{api_script}"',
        tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert "court-march" in result.stdout and "3/4" in result.stdout, result.stdout
    assert "\nsetting_hz," in result.stdout, result.stdout
    assert "[-10.0, -8.57, 7.0]" in result.stdout
    assert _digest(path) == before and sorted(p.name for p in folder.iterdir()) == ["old.sqlite3"]


def test_the_python_api_opens_the_log_read_only(xdg, tmp_path):
    path = _v1_log(tmp_path / "old.sqlite3")
    with api.open_log(path) as log:  # an older log is upgraded as by any reader, then read
        assert log.session_names() == ["court-march"]
        with pytest.raises(ShotLogError, match="read-only|readonly"):
            with log._log.transaction() as db:
                db.execute("DELETE FROM shots")
    assert len(rig_json("session", "export", "court-march", "--json", "--db", path)["shots"]) == 3
