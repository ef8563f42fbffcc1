"""The shot log: campaigns and every shot fired, kept in SQLite in the user's data dir.

Durability rules (why the code looks the way it does):
- WAL journal + synchronous=FULL: a committed shot survives kill -9 and power loss.
- Intent first, one transaction per step: the firing record (status 'firing') is committed
  BEFORE FIRE goes on the wire; the SHOT event completes it ('pending'); its measurement is a
  third transaction ('ok'). A process killed at any moment leaves every ball that flew in the
  log: a 'firing' record is shown on the next run and the operator says whether the ball flew
  ('pending') or not ('not_fired', the slot is offered again). A firing record that cannot be
  committed (disk full, read-only, locked) means nothing is fired.
- Nothing is deleted: a redone firing is kept with status 'redone', a skipped slot as 'skipped'.
- The schema version lives in PRAGMA user_version and only moves forward through MIGRATIONS;
  a file that is not a spinrig log, is damaged, or comes from a newer spinrig raises
  ShotLogError (one line) and is never touched, let alone reset.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import sqlite3
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import spinrig.host.base.folders as folders
import spinrig.host.experiment.limits as limits
from spinrig.host.base.clock import iso_utc
from spinrig.host.base.errors import ShotLogError

# PRAGMA application_id marks the file as ours ("SPIN"), so a foreign SQLite file is refused.
APPLICATION_ID = 0x5350494E
DB_FILENAME = "shots.sqlite3"
SHOT_STATUSES = ("firing", "pending", "ok", "skipped", "redone", "not_fired")
SPIN_SOURCES = ("video", "motors", "setting")


class NoShotLog(ShotLogError):
    """A command that only reads the log (or needs a session in it) found no log file."""

    def __init__(self, path, given):
        self.given = given
        super().__init__(
            f"no shot log at {path}: check --db / RIG_DB (`rig session new` or `rig session import` start one there)"
            if given
            else f"no sessions yet ({path} does not exist): `rig session new NAME --spins ...` or "
            "`rig session import --essay essay`"
        )


class LogNotWritable(ShotLogError):
    """A write the file, its folder or its disk refuses (read-only, full, locked by another process)."""


class SessionExists(ShotLogError):
    """A new session would take the name of one in the log."""

    def __init__(self, name, fix):
        super().__init__(f"session {name!r} already exists: {fix} or see it with `rig session show {name}`")
        self.name = name


def data_dir() -> Path:
    """$XDG_DATA_HOME/spinrig (default ~/.local/share/spinrig) on Linux; the OS's own folder elsewhere."""
    return folders.data_dir()


def default_db_path() -> Path:
    return data_dir() / DB_FILENAME


# ------------------------------------------------------------------------------------ schema
# MIGRATIONS[v] takes a database at user_version v to v + 1. A new file runs them all, so the
# upgrade path is exercised by every fresh log, not only by old files.


def _run_script(db: sqlite3.Connection, script: str) -> None:
    """Run DDL statements inside the caller's transaction (executescript would COMMIT first)."""
    for statement in script.split(";"):
        if statement.strip():
            db.execute(statement)


def _create_v1(db: sqlite3.Connection) -> None:
    _run_script(
        db,
        """
        CREATE TABLE sessions (
            id INTEGER PRIMARY KEY,
            name TEXT NOT NULL UNIQUE,
            created_at TEXT NOT NULL,
            spins_json TEXT NOT NULL,
            trials INTEGER NOT NULL CHECK (trials >= 1),
            order_mode TEXT NOT NULL CHECK (order_mode IN ('as-given', 'random'))
        );
        CREATE TABLE shots (
            id INTEGER PRIMARY KEY,
            session_id INTEGER NOT NULL REFERENCES sessions(id),
            setting_hz REAL NOT NULL,
            trial INTEGER NOT NULL,
            spin_hz REAL,
            distance_m REAL,
            recorded_at TEXT NOT NULL
        );
    """,
    )


def _v1_to_v2(db: sqlite3.Connection) -> None:
    """v2: an explicit run order (plan), shot status, the SHOT event and richer measurements."""
    _run_script(
        db,
        """
        ALTER TABLE sessions ADD COLUMN seed INTEGER;
        ALTER TABLE sessions ADD COLUMN source TEXT NOT NULL DEFAULT 'rig';
        ALTER TABLE sessions ADD COLUMN note TEXT NOT NULL DEFAULT '';
        CREATE TABLE plan (
            session_id INTEGER NOT NULL REFERENCES sessions(id),
            position INTEGER NOT NULL,
            setting_hz REAL NOT NULL,
            trial INTEGER NOT NULL,
            PRIMARY KEY (session_id, position),
            UNIQUE (session_id, setting_hz, trial)
        );
        ALTER TABLE shots ADD COLUMN position INTEGER;
        ALTER TABLE shots ADD COLUMN status TEXT NOT NULL DEFAULT 'ok'
            CHECK (status IN ('pending', 'ok', 'skipped', 'redone'));
        ALTER TABLE shots ADD COLUMN spin_source TEXT;
        ALTER TABLE shots ADD COLUMN first_bounce_m REAL;
        ALTER TABLE shots ADD COLUMN target_hz REAL;
        ALTER TABLE shots ADD COLUMN motor_a_hz REAL;
        ALTER TABLE shots ADD COLUMN motor_b_hz REAL;
        ALTER TABLE shots ADD COLUMN valve_ms INTEGER;
        ALTER TABLE shots ADD COLUMN device_shot INTEGER;
        ALTER TABLE shots ADD COLUMN valve_opened_at TEXT;
        ALTER TABLE shots ADD COLUMN opened_a_hz REAL;
        ALTER TABLE shots ADD COLUMN opened_b_hz REAL;
        ALTER TABLE shots ADD COLUMN predicted_m REAL;
        ALTER TABLE shots ADD COLUMN entered_at TEXT;
        ALTER TABLE shots ADD COLUMN entry TEXT NOT NULL DEFAULT '';
        ALTER TABLE shots ADD COLUMN note TEXT NOT NULL DEFAULT '';
        CREATE INDEX shots_by_slot ON shots (session_id, position);
    """,
    )
    # v1 planned "each setting, all its trials" (as-given) in the order the spins were listed;
    # v1 shots were all measured by hand: spin is video-measured where given, else the setting.
    for session_id, spins_json, trials in db.execute("SELECT id, spins_json, trials FROM sessions").fetchall():
        slots = [(s, t) for s in json.loads(spins_json) for t in range(1, trials + 1)]
        db.executemany(
            "INSERT INTO plan VALUES (?, ?, ?, ?)", [(session_id, p, s, t) for p, (s, t) in enumerate(slots)]
        )
        db.execute(
            """UPDATE shots SET position = (SELECT position FROM plan WHERE plan.session_id = shots.session_id
                          AND plan.setting_hz = shots.setting_hz AND plan.trial = shots.trial),
                          entered_at = recorded_at,
                          spin_source = CASE WHEN spin_hz IS NULL THEN 'setting' ELSE 'video' END,
                          spin_hz = COALESCE(spin_hz, setting_hz)
                      WHERE session_id = ?""",
            (session_id,),
        )
    orphans = db.execute("SELECT COUNT(*) FROM shots WHERE position IS NULL").fetchone()[0]
    if orphans:
        raise ShotLogError(f"cannot migrate: {orphans} v1 shot(s) match no planned setting/trial")


def _v2_to_v3(db: sqlite3.Connection) -> None:
    """v3: a shot may carry the video it was measured from and that analysis (JSON)."""
    _run_script(
        db,
        """
        ALTER TABLE shots ADD COLUMN video_path TEXT;
        ALTER TABLE shots ADD COLUMN video_json TEXT;
    """,
    )


def _v3_to_v4(db: sqlite3.Connection) -> None:
    """v4: the firing intent ('firing', committed before FIRE) and 'not_fired' in the status CHECK.

    SQLite cannot alter a CHECK constraint: the shots table is rebuilt with the same columns."""
    columns = [row[1] for row in db.execute("PRAGMA table_info(shots)")]
    (create,) = db.execute("SELECT sql FROM sqlite_master WHERE type = 'table' AND name = 'shots'").fetchone()
    old_check = "CHECK (status IN ('pending', 'ok', 'skipped', 'redone'))"
    if old_check not in create:
        raise ShotLogError("cannot migrate: the shots table has no v2 status constraint")
    statuses = ", ".join(f"'{s}'" for s in SHOT_STATUSES)
    create = create.replace(old_check, f"CHECK (status IN ({statuses}))", 1)
    create = create.replace("CREATE TABLE shots", "CREATE TABLE shots_new", 1)
    indexes = [r[0] for r in db.execute("SELECT sql FROM sqlite_master WHERE type = 'index' AND tbl_name = 'shots'")]
    listed = ", ".join(columns)
    _run_script(
        db,
        f"""
        {create};
        INSERT INTO shots_new ({listed}) SELECT {listed} FROM shots;
        DROP TABLE shots;
        ALTER TABLE shots_new RENAME TO shots;
    """,
    )
    for index in filter(None, indexes):  # the table's own indexes, as they were
        db.execute(index)


MIGRATIONS = (_create_v1, _v1_to_v2, _v2_to_v3, _v3_to_v4)
SCHEMA_VERSION = len(MIGRATIONS)


# ------------------------------------------------------------------------------------ records


@dataclass(frozen=True)
class Session:
    id: int
    name: str
    created_at: str
    trials: int
    order_mode: str
    seed: int | None
    source: str
    note: str
    spins: tuple[float, ...]


@dataclass(frozen=True)
class Slot:
    """One planned shot: run-order position, spin setting and trial number."""

    position: int
    setting_hz: float
    trial: int


@dataclass(frozen=True)
class ShotRecord:
    id: int
    position: int
    setting_hz: float
    trial: int
    status: str
    spin_hz: float | None = None
    spin_source: str | None = None
    distance_m: float | None = None
    first_bounce_m: float | None = None
    target_hz: float | None = None
    motor_a_hz: float | None = None
    motor_b_hz: float | None = None
    valve_ms: int | None = None
    device_shot: int | None = None
    valve_opened_at: str | None = None  # manual valve: when the operator said it opened,
    opened_a_hz: float | None = None  # and the motor speeds read at that moment
    opened_b_hz: float | None = None
    predicted_m: float | None = None
    recorded_at: str = ""
    entered_at: str | None = None
    entry: str = ""
    note: str = ""
    video_path: str | None = None  # the video `rig measure video` analysed for this shot
    video_json: str | None = None  # that analysis, as `rig measure video --json` prints it

    def as_dict(self) -> dict:
        return asdict(self)

    def video(self) -> dict | None:
        """The stored video analysis as a dict (None without one)."""
        return json.loads(self.video_json) if self.video_json else None


SHOT_COLUMNS = tuple(f.name for f in fields(ShotRecord))
# Fields an import may carry for a shot (the database assigns ids).
SHOT_IMPORT_FIELDS = tuple(c for c in SHOT_COLUMNS if c != "id")


# ------------------------------------------------------------------------------------ the log


class ShotLog:
    """The open shot log. Use as a context manager; every write is its own transaction.

    create=False is for commands that read the log or need a session already in it: a missing
    file raises NoShotLog instead of leaving a new empty log (and folders) behind a typo in --db.
    readonly=True (implies create=False) opens the file read-only, so listing, showing and
    reporting work on a read-only mount or a full disk and can never change the file.
    """

    def __init__(self, path: Path | str | None = None, *, create: bool = True, readonly: bool = False):
        self.path = Path(path) if path else default_db_path()
        self.readonly = readonly
        create = create and not readonly
        try:
            self.path.stat()
        except FileNotFoundError:
            pass
        except OSError as exc:  # a name too long, a folder that is a file ...
            raise ShotLogError(f"cannot open shot log {self.path}: {_reason(exc)}: choose another with --db") from None
        if self.path.exists() and not self.path.is_file():
            raise ShotLogError(f"{self.path} is not a shot log (not a regular file): choose a file with --db")
        if not create and not self.path.exists():
            raise NoShotLog(self.path, given=bool(path))
        try:
            if create:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            if not readonly:
                self._check_writable()
            self.db = self._connect(readonly)
        except (OSError, sqlite3.Error) as exc:
            raise ShotLogError(f"cannot open shot log {self.path}: {_reason(exc)}") from None
        try:
            self._check_and_migrate()
        except BaseException:
            self.db.close()
            raise

    def _check_writable(self) -> None:
        """A writer needs the file and its folder (SQLite keeps its journal beside the log)."""
        for place in (self.path, self.path.parent):
            if place.exists() and not os.access(place, os.W_OK):
                raise LogNotWritable(
                    f"cannot write to the shot log {self.path}: {place} is read-only (a read-only mount or "
                    "file); reading commands still work, or choose a writable log with --db"
                )

    def _connect(self, readonly: bool) -> sqlite3.Connection:
        # isolation_level=None: no implicit transactions; each write opens BEGIN IMMEDIATE.
        if not readonly:
            return sqlite3.connect(self.path, isolation_level=None, timeout=10.0)
        uri = self.path.resolve().as_uri()
        db = sqlite3.connect(f"{uri}?mode=ro", uri=True, isolation_level=None, timeout=10.0)
        try:
            db.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        except sqlite3.OperationalError as exc:
            if "unable to open" not in str(exc):
                return db  # damage: the checks that follow name it
            # a WAL log on a read-only mount whose -shm cannot be made: nothing can change the
            # file there, so SQLite may read it as immutable
            db.close()
            db = sqlite3.connect(f"{uri}?mode=ro&immutable=1", uri=True, isolation_level=None, timeout=10.0)
        except sqlite3.DatabaseError:
            pass  # not a database at all: the checks that follow say so
        return db

    def __enter__(self) -> ShotLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.db.close()

    # -- opening ---------------------------------------------------------------------------
    def _damaged(self, detail: str) -> ShotLogError:
        return ShotLogError(
            f"{self.path} is not a readable spinrig shot log ({detail}); "
            f"it was left untouched: move it aside or choose another with --db"
        )

    def _check_and_migrate(self) -> None:
        db = self.db
        try:
            app_id = db.execute("PRAGMA application_id").fetchone()[0]
            version = db.execute("PRAGMA user_version").fetchone()[0]
            tables = db.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()[0]
            check = db.execute("PRAGMA quick_check").fetchone()[0]
        except sqlite3.DatabaseError as exc:
            raise self._damaged(str(exc)) from None
        if check != "ok":
            raise self._damaged(f"integrity check: {check}")
        if app_id != APPLICATION_ID and (tables or version):
            raise self._damaged("a SQLite file of another application")
        if version > SCHEMA_VERSION:
            raise ShotLogError(
                f"{self.path} uses shot-log schema v{version}, written by a newer spinrig; "
                f"this one reads up to v{SCHEMA_VERSION}: upgrade spinrig"
            )
        if version == SCHEMA_VERSION:
            self._check_schema()
        elif self.readonly:
            self._upgrade_for_reading()
            return
        if self.readonly:
            return
        db.execute("PRAGMA foreign_keys=ON")
        if version < SCHEMA_VERSION:
            self._migrate(version)
        try:
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=FULL")
        except sqlite3.DatabaseError as exc:
            raise self._write_error(exc) from None

    def _migrate(self, version: int) -> None:
        """Every migration from `version` on and the final check, in one transaction, or nothing."""
        db = self.db
        try:
            with self.transaction():
                for step in range(version, SCHEMA_VERSION):
                    MIGRATIONS[step](db)
                    db.execute(f"PRAGMA user_version = {step + 1}")
                db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                self._check_schema()
        except sqlite3.DatabaseError as exc:
            if _write_refused(exc):
                raise self._write_error(exc) from None
            raise self._damaged(f"schema v{version} does not upgrade: {exc}") from None

    def _upgrade_for_reading(self) -> None:
        """A reader meeting an older schema: the file upgraded in place as a writer would (in the
        writer's transaction) where it may be written, else an upgraded copy in memory, so a
        read-only or full log stays readable and unchanged."""
        may_write = all(os.access(place, os.W_OK) for place in (self.path, self.path.parent))
        if may_write:
            try:
                ShotLog(self.path, create=False).close()
            except LogNotWritable:
                pass  # read-only after all, full, or busy: read a copy
            else:
                self.db.close()
                self.db = self._connect(readonly=True)
                self._check_and_migrate()
                return
        copy = sqlite3.connect(":memory:", isolation_level=None)
        try:
            self.db.backup(copy)
        except sqlite3.DatabaseError as exc:
            copy.close()
            raise self._damaged(str(exc)) from None
        self.db.close()
        self.db = copy
        version = copy.execute("PRAGMA user_version").fetchone()[0]
        self._migrate(version)

    def _check_schema(self) -> None:
        """Every table and column this spinrig uses is there (a hand-edited or half-copied log is not)."""
        try:
            found = _schema_of(self.db)
        except sqlite3.DatabaseError as exc:
            raise self._damaged(str(exc)) from None
        for table, columns in _expected_schema().items():
            if table not in found:
                raise self._damaged(f"table {table} is missing")
            missing = [c for c in columns if c not in found[table]]
            if missing:
                raise self._damaged(f"table {table} lacks column(s) {', '.join(missing)}")

    def _write_error(self, exc: sqlite3.Error) -> ShotLogError:
        """Why a write to the log failed, in words the user can act on."""
        text = str(exc).lower()
        if "full" in text:
            return LogNotWritable(f"cannot write to the shot log {self.path}: the disk is full; free space and retry")
        if "readonly" in text or "read-only" in text:
            return LogNotWritable(
                f"cannot write to the shot log {self.path}: it is read-only (a read-only mount or file); "
                "choose a writable one with --db"
            )
        if "locked" in text or "busy" in text:
            return LogNotWritable(f"the shot log {self.path} is locked by another process: retry when it is done")
        return LogNotWritable(f"cannot write to the shot log {self.path}: {_reason(exc)}")

    def transaction(self):
        return _Transaction(self)

    @property
    def schema_version(self) -> int:
        return self.db.execute("PRAGMA user_version").fetchone()[0]

    # -- sessions --------------------------------------------------------------------------
    def create_session(
        self,
        name: str,
        slots: list[Slot],
        *,
        spins,
        trials: int,
        order_mode: str,
        seed: int | None = None,
        source: str = "rig",
        note: str = "",
        created_at: str | None = None,
        shots: list[dict] = (),
    ) -> Session:
        """A new session with its plan and, when imported, its shots: all or nothing."""
        limits.check_session(
            name,
            slots,
            spins_hz=spins,
            trials=trials,
            order_mode=order_mode,
            seed=seed,
            source=source,
            note=note,
            created_at=created_at,
            shots=shots,
        )
        if self._session_row(name):
            raise SessionExists(name, "choose another name")
        try:
            with self.transaction():
                cur = self.db.execute(
                    "INSERT INTO sessions (name, created_at, spins_json, trials, order_mode, seed, source, note)"
                    " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (name, created_at or iso_utc(), json.dumps(list(spins)), trials, order_mode, seed, source, note),
                )
                self.db.executemany(
                    "INSERT INTO plan VALUES (?, ?, ?, ?)",
                    [(cur.lastrowid, s.position, s.setting_hz, s.trial) for s in slots],
                )
                self._add_shots(cur.lastrowid, name, slots, shots)
        except sqlite3.IntegrityError as exc:
            raise ShotLogError(f"session {name!r} is inconsistent ({exc}): nothing was stored") from None
        return self.session(name)

    def rename_session(self, session: Session, new_name: str) -> Session:
        limits.check_name(new_name, "new name")
        if self._session_row(new_name):
            raise SessionExists(new_name, "choose another name")
        with self.transaction():
            self.db.execute("UPDATE sessions SET name = ? WHERE id = ?", (new_name, session.id))
        return self.session(new_name)

    def delete_session(self, session: Session) -> None:
        """The session, its plan and every shot record of it, in one transaction."""
        with self.transaction():
            self.db.execute("DELETE FROM shots WHERE session_id = ?", (session.id,))
            self.db.execute("DELETE FROM plan WHERE session_id = ?", (session.id,))
            self.db.execute("DELETE FROM sessions WHERE id = ?", (session.id,))

    def _add_shots(self, session_id: int, name: str, slots: list[Slot], shots: list[dict]) -> None:
        by_key = {(s.setting_hz, s.trial): s for s in slots}
        for shot in shots:
            slot = by_key.get((shot["setting_hz"], shot["trial"]))
            if slot is None:
                raise ShotLogError(
                    f"shot at {shot['setting_hz']:g} Hz trial {shot['trial']} is not in the plan "
                    f"of session {name!r}: nothing was stored"
                )
            values = {k: shot.get(k) for k in SHOT_IMPORT_FIELDS if shot.get(k) is not None}
            values["position"] = slot.position
            values.setdefault("recorded_at", iso_utc())
            cols = ["session_id", *values]
            self.db.execute(
                f"INSERT INTO shots ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})",
                (session_id, *values.values()),
            )

    def _session_row(self, name: str):
        return self.db.execute(
            "SELECT id, name, created_at, trials, order_mode, seed, source, note, spins_json"
            " FROM sessions WHERE name = ?",
            (name,),
        ).fetchone()

    def session(self, name: str) -> Session:
        row = self._session_row(name)
        if row is None:
            shown = repr(name) if len(name) <= 80 else repr(name[:77] + "...")
            raise ShotLogError(f"no session named {shown} ({self._unknown_hint(name[:200])})")
        *head, spins_json = row
        try:
            spins = json.loads(spins_json)
            if not isinstance(spins, list) or not all(type(s) in (int, float) for s in spins):
                raise ValueError("not a list of numbers")
        except (TypeError, ValueError, RecursionError) as exc:
            raise self._damaged(f"session {name!r} has unreadable spins ({exc})") from None
        return Session(*head, spins=tuple(spins))

    def _unknown_hint(self, name: str) -> str:
        """The names close to a mistyped one, and where to see them all."""
        import difflib

        known = self.session_names()
        if not known:
            return "there are none yet: `rig session new`"
        close = difflib.get_close_matches(name, known, n=3, cutoff=0.6)
        listed = f"did you mean {' or '.join(repr(c) for c in close)}? " if close else ""
        return f"{listed}`rig session list` shows them all"

    def session_names(self) -> list[str]:
        return [r[0] for r in self.db.execute("SELECT name FROM sessions ORDER BY created_at, id")]

    def sessions(self) -> list[Session]:
        return [self.session(n) for n in self.session_names()]

    def plan(self, session: Session) -> list[Slot]:
        return [
            Slot(*r)
            for r in self.db.execute(
                "SELECT position, setting_hz, trial FROM plan WHERE session_id = ? ORDER BY position", (session.id,)
            )
        ]

    def shots(self, session: Session, statuses=SHOT_STATUSES) -> list[ShotRecord]:
        marks = ",".join("?" * len(statuses))
        rows = self.db.execute(
            f"SELECT {', '.join(SHOT_COLUMNS)} FROM shots WHERE session_id = ? AND status IN ({marks}) ORDER BY id",
            (session.id, *statuses),
        )
        return [ShotRecord(*r) for r in rows]

    # -- writes, one transaction each ------------------------------------------------------
    def _cannot_write(self, exc: Exception, consequence: str) -> ShotLogError:
        """The one line of a refused write (full, read-only, locked) and what it means for the shot."""
        reason = exc if isinstance(exc, ShotLogError) else self._write_error(exc)
        return ShotLogError(f"{reason}: {consequence}")

    def _check(self, shot_id: int, **values) -> None:
        """The import's checks on what a measurement stores: ShotLogError (one line), nothing stored."""
        limits.check_values(values, f"shot {shot_id}", statuses=SHOT_STATUSES, spin_sources=SPIN_SOURCES)

    def _insert_shot(self, session: Session, slot: Slot, **values) -> int:
        values.setdefault("recorded_at", iso_utc())
        cols = ["session_id", "position", "setting_hz", "trial", *values]
        with self.transaction():
            cur = self.db.execute(
                f"INSERT INTO shots ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})",
                (session.id, slot.position, slot.setting_hz, slot.trial, *values.values()),
            )
        return cur.lastrowid

    def _update_firing(self, shot_id: int, **values) -> None:
        """Move a 'firing' record on (its SHOT arrived, or the operator said what happened)."""
        sets = ", ".join(f"{k} = ?" for k in values)
        try:
            with self.transaction():
                changed = self.db.execute(
                    f"UPDATE shots SET {sets} WHERE id = ? AND status = 'firing'", (*values.values(), shot_id)
                ).rowcount
        except (sqlite3.Error, ShotLogError) as exc:
            raise self._cannot_write(
                exc, f"shot record {shot_id} stays 'firing': the next `rig session run` asks whether the ball flew"
            ) from None
        if changed != 1:
            raise ShotLogError(f"shot record {shot_id} is not a firing in progress")

    def record_intent(
        self,
        session: Session,
        slot: Slot,
        *,
        target_hz: float,
        motor_a_hz: float | None,
        motor_b_hz: float | None,
        predicted_m: float | None = None,
    ) -> int:
        """Commit the firing record BEFORE FIRE is sent: ShotLogError (nothing may be fired) if it
        cannot be written."""
        try:
            return self._insert_shot(
                session,
                slot,
                status="firing",
                target_hz=target_hz,
                motor_a_hz=motor_a_hz,
                motor_b_hz=motor_b_hz,
                predicted_m=predicted_m,
            )
        except (sqlite3.Error, ShotLogError) as exc:
            raise self._cannot_write(exc, "nothing was fired") from None

    def record_shot(
        self,
        shot_id: int,
        *,
        motor_a_hz: float | None,
        motor_b_hz: float | None,
        valve_ms: int | None,
        device_shot: int | None,
        predicted_m: float | None,
        valve_opened_at: str | None = None,
        opened_a_hz: float | None = None,
        opened_b_hz: float | None = None,
    ) -> None:
        """Complete a firing record with its SHOT event: the shot now waits for its measurement."""
        speeds = {"motor_a_hz": motor_a_hz, "motor_b_hz": motor_b_hz, "predicted_m": predicted_m}
        self._update_firing(
            shot_id,
            status="pending",
            valve_ms=valve_ms,
            device_shot=device_shot,
            valve_opened_at=valve_opened_at,
            opened_a_hz=opened_a_hz,
            opened_b_hz=opened_b_hz,
            **{k: v for k, v in speeds.items() if v is not None},  # else the intent's own speeds stay
        )

    def confirm_flown(self, shot_id: int, note: str = "") -> None:
        """The operator says the ball of an unfinished firing flew: it waits for its measurement."""
        self._update_firing(shot_id, status="pending", note=note)

    def record_not_fired(self, shot_id: int, note: str) -> None:
        """A firing record whose ball never left (refused, valve not opened): its slot reopens."""
        self._update_firing(shot_id, status="not_fired", note=note, entered_at=iso_utc())

    def record_firing(self, session: Session, slot: Slot, *, target_hz: float, **shot) -> int:
        """A whole firing at once, for records made outside `session run`: its intent, then its
        SHOT (`shot` as record_shot takes it)."""
        speeds = {k: shot.get(k) for k in ("motor_a_hz", "motor_b_hz", "predicted_m")}
        shot_id = self.record_intent(session, slot, target_hz=target_hz, **speeds)
        self.record_shot(shot_id, **shot)
        return shot_id

    def record_measurement(
        self,
        shot_id: int,
        *,
        distance_m: float,
        spin_hz: float,
        spin_source: str,
        first_bounce_m: float | None = None,
        entry: str = "",
        note: str = "",
        video_path: str | None = None,
        video_json: str | None = None,
    ) -> None:
        if spin_source not in SPIN_SOURCES:
            raise ValueError(f"spin_source must be one of {SPIN_SOURCES}")
        self._check(
            shot_id,
            distance_m=distance_m,
            spin_hz=spin_hz,
            first_bounce_m=first_bounce_m,
            entry=entry,
            note=note,
            video_path=video_path,
            video_json=video_json,
        )
        with self.transaction():
            changed = self.db.execute(
                "UPDATE shots SET status = 'ok', distance_m = ?, spin_hz = ?, spin_source = ?, first_bounce_m = ?,"
                " entry = ?, note = ?, entered_at = ?, video_path = COALESCE(?, video_path),"
                " video_json = COALESCE(?, video_json) WHERE id = ? AND status = 'pending'",
                (
                    distance_m,
                    spin_hz,
                    spin_source,
                    first_bounce_m,
                    entry,
                    note,
                    iso_utc(),
                    video_path,
                    video_json,
                    shot_id,
                ),
            ).rowcount
        if changed != 1:
            raise ShotLogError(f"shot {shot_id} is not waiting for a measurement")

    def attach_video(self, shot_id: int, video_path: str, video_json: str, measured: dict | None = None) -> None:
        """Store a measured shot's video and its analysis; `measured` (distance_m, first_bounce_m,
        spin_hz) also replaces the shot's numbers with the video's, spin_source becoming 'video'."""
        self._check(shot_id, video_path=video_path, video_json=video_json)
        if measured:
            self._check(shot_id, **{k: measured.get(k) for k in ("distance_m", "first_bounce_m", "spin_hz")})
        with self.transaction():
            self.db.execute(
                "UPDATE shots SET video_path = ?, video_json = ? WHERE id = ? AND status = 'ok'",
                (video_path, video_json, shot_id),
            )
            if measured:
                self.db.execute(
                    "UPDATE shots SET distance_m = ?, first_bounce_m = COALESCE(?, first_bounce_m),"
                    " spin_hz = COALESCE(?, spin_hz), spin_source = CASE WHEN ? IS NULL THEN spin_source"
                    " ELSE 'video' END WHERE id = ? AND status = 'ok'",
                    (
                        measured["distance_m"],
                        measured.get("first_bounce_m"),
                        measured.get("spin_hz"),
                        measured.get("spin_hz"),
                        shot_id,
                    ),
                )

    def close_firing(self, shot_id: int, status: str, note: str = "") -> None:
        """End a pending firing without a measurement, kept for the record: 'redone' reopens
        its slot for another firing, 'skipped' closes the slot."""
        if status not in ("redone", "skipped"):
            raise ValueError("a firing closes as 'redone' or 'skipped'")
        with self.transaction():
            self.db.execute(
                "UPDATE shots SET status = ?, note = ?, entered_at = ? WHERE id = ? AND status = 'pending'",
                (status, note, iso_utc(), shot_id),
            )

    def record_skip(self, session: Session, slot: Slot, note: str = "") -> int:
        return self._insert_shot(session, slot, status="skipped", note=note, entered_at=iso_utc())


class _Transaction:
    """BEGIN IMMEDIATE ... COMMIT, rolled back on any exception (nothing half-written); a write
    the disk or the mount refuses becomes one line saying so."""

    def __init__(self, log: ShotLog):
        self.log, self.db = log, log.db

    def __enter__(self):
        try:
            self.db.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as exc:
            raise self.log._write_error(exc) from None
        return self.db

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            with contextlib.suppress(sqlite3.Error):
                self.db.execute("ROLLBACK")
            if isinstance(exc, sqlite3.OperationalError) and _write_refused(exc):
                raise self.log._write_error(exc) from None
            return False
        try:
            self.db.execute("COMMIT")
        except sqlite3.OperationalError as exc:
            with contextlib.suppress(sqlite3.Error):
                self.db.execute("ROLLBACK")
            raise self.log._write_error(exc) from None
        return False


def _write_refused(exc: sqlite3.Error) -> bool:
    text = str(exc).lower()
    return any(word in text for word in ("full", "readonly", "read-only", "locked", "busy", "disk i/o"))


def _reason(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or str(exc) or type(exc).__name__


def _schema_of(db: sqlite3.Connection) -> dict[str, set[str]]:
    names = [r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
    return {t: {r[1] for r in db.execute(f'PRAGMA table_info("{t}")')} for t in names}


@functools.cache
def _expected_schema() -> dict[str, set[str]]:
    """The tables and columns that running every migration on an empty database makes."""
    db = sqlite3.connect(":memory:", isolation_level=None)
    try:
        for migrate in MIGRATIONS:
            migrate(db)
        return _schema_of(db)
    finally:
        db.close()
