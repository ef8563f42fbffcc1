"""Sessions as files: the JSON document (lossless), CSV (one row per shot), the essay's tables.

The JSON document is what `rig session export --json` writes and `rig session import` reads
back unchanged: {"format": "spinrig-session", "schema": N, "session": {...}, "plan": [...],
"shots": [...]}. CSV carries the shots only; importing it rebuilds the plan from the settings
and trials it contains (in order of first appearance).
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path

import spinrig.host.experiment.limits as limits
from spinrig.host.base.clock import iso_utc
from spinrig.host.experiment.shotlog import (
    SCHEMA_VERSION,
    SHOT_IMPORT_FIELDS,
    SHOT_STATUSES,
    SPIN_SOURCES,
    Session,
    ShotLog,
    ShotLogError,
    Slot,
)

FORMAT = "spinrig-session"
CSV_FIELDS = ("session",) + SHOT_IMPORT_FIELDS


def session_document(log: ShotLog, session: Session) -> dict:
    meta = {k: getattr(session, k) for k in ("name", "created_at", "trials", "order_mode", "seed", "source", "note")}
    meta["spins"] = list(session.spins)
    return {
        "format": FORMAT,
        "schema": SCHEMA_VERSION,
        "session": meta,
        "plan": [{"position": s.position, "setting_hz": s.setting_hz, "trial": s.trial} for s in log.plan(session)],
        "shots": [{k: v for k, v in shot.as_dict().items() if k != "id"} for shot in log.shots(session)],
    }


def backup_before_delete(log: ShotLog, session: Session) -> Path:
    """The session as a re-importable JSON file in a `deleted` folder beside the log; its path."""
    folder = Path(log.path).parent / "deleted"
    folder.mkdir(parents=True, exist_ok=True)
    stamp = iso_utc()[:19].replace(":", "").replace("-", "")
    # a name an older spinrig allowed may hold what a file name cannot ('/', spaces, symbols)
    path = folder / f"{re.sub(r'[^A-Za-z0-9._-]', '_', session.name)[:64] or 'session'}-{stamp}.json"
    path.write_text(json.dumps(session_document(log, session), indent=1) + "\n", encoding="utf-8")
    return path


def shots_csv(log: ShotLog, session: Session) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for shot in log.shots(session):
        row = {k: v for k, v in shot.as_dict().items() if k in CSV_FIELDS}
        writer.writerow({"session": session.name, **row})
    return out.getvalue()


# ------------------------------------------------------------------------------------ import


def _checked_shot(raw, where: str) -> dict:
    return limits.check_shot(raw, where, fields=SHOT_IMPORT_FIELDS, statuses=SHOT_STATUSES, spin_sources=SPIN_SOURCES)


def plan_from_shots(shots: list[dict], *, ascending: bool = False) -> tuple[list[float], int, list[Slot]]:
    """Settings (first-appearance order, or ascending), trials and an as-given plan covering every shot."""
    spins = limits.spins(list(dict.fromkeys(s["setting_hz"] for s in shots)), "setting_hz (the settings)")
    if ascending:
        spins.sort()
    trials = limits.integer(max(s["trial"] for s in shots), "trial (the largest)", 1, limits.MAX_TRIALS)
    slots = [Slot(p, spin, t) for p, (spin, t) in enumerate((s, t) for s in spins for t in range(1, trials + 1))]
    return spins, trials, slots


def _store(log: ShotLog, name: str, shots: list[dict], *, meta: dict, slots: list[Slot]) -> Session:
    return log.create_session(
        name,
        slots,
        spins=meta["spins"],
        trials=meta["trials"],
        order_mode=meta.get("order_mode", "as-given"),
        seed=meta.get("seed"),
        source=meta.get("source", "import"),
        note=meta.get("note", ""),
        created_at=meta.get("created_at"),
        shots=shots,
    )


def _members(value, field: str, kind: type, what: str):
    if not isinstance(value, kind):
        raise limits.refuse(field, f"missing: give {what}" if value is None else f"must be {what}")
    return value


def _plan(raw, origin: str) -> list[Slot]:
    items = _members(raw, f"{origin}: plan", list, "a list of slots")
    if len(items) > limits.MAX_SETTINGS * limits.MAX_TRIALS:
        raise limits.refuse(f"{origin}: plan", f"{len(items)} slots: at most {limits.MAX_SETTINGS * limits.MAX_TRIALS}")
    slots = []
    for i, item in enumerate(items):
        where = f"{origin}: plan[{i}]"
        item = _members(item, where, dict, "an object with position, setting_hz, trial")
        top = limits.MAX_SETTINGS * limits.MAX_TRIALS
        slots.append(
            Slot(
                limits.integer(item.get("position"), f"{where}.position", 0, top),
                limits.spin(item.get("setting_hz"), f"{where}.setting_hz"),
                limits.integer(item.get("trial"), f"{where}.trial", 1, limits.MAX_TRIALS),
            )
        )
    return slots


def import_document(log: ShotLog, doc: dict, *, name: str | None, origin: str) -> Session:
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise limits.refuse(origin, f"not a {FORMAT} document (export one with `rig session export NAME --json`)")
    schema = doc.get("schema")
    if isinstance(schema, int) and not isinstance(schema, bool) and schema > SCHEMA_VERSION:
        raise limits.refuse(
            origin,
            f"written by a newer spinrig (schema {schema}, this one reads up to {SCHEMA_VERSION}): upgrade spinrig",
        )
    limits.integer(schema, f"{origin}: schema", 1, SCHEMA_VERSION)
    meta = dict(_members(doc.get("session"), f"{origin}: session", dict, "an object"))
    raw_shots = _members(doc.get("shots"), f"{origin}: shots", list, "a list of shot records")
    if len(raw_shots) > limits.MAX_SHOTS:
        raise limits.refuse(f"{origin}: shots", f"{len(raw_shots)} shots: at most {limits.MAX_SHOTS}")
    meta["name"] = limits.check_name(meta.get("name") if name is None else name, f"{origin}: session.name")
    meta["spins"] = limits.spins(meta.get("spins"), f"{origin}: session.spins")
    meta["trials"] = limits.integer(meta.get("trials"), f"{origin}: session.trials", 1, limits.MAX_TRIALS)
    meta["order_mode"] = limits.choice(
        meta.get("order_mode", "as-given"), f"{origin}: session.order_mode", limits.ORDER_MODES
    )
    if meta.get("seed") is not None:
        meta["seed"] = limits.integer(meta["seed"], f"{origin}: session.seed", 0, limits.SEED_MAX)
    for key, limit in (("source", limits.MAX_WORD), ("note", limits.MAX_NOTE)):
        limits.text(meta.get(key, ""), f"{origin}: session.{key}", limit)
    if meta.get("created_at") is not None:
        limits.timestamp(meta["created_at"], f"{origin}: session.created_at")
    slots = _plan(doc.get("plan"), origin)
    shots = [_checked_shot(s, f"{origin}: shot {i + 1}") for i, s in enumerate(raw_shots)]
    return _store(log, meta["name"], shots, meta=meta, slots=slots)


def import_csv(log: ShotLog, text: str, *, name: str, origin: str) -> Session:
    name = limits.check_name(name, f"session name (from the file name {Path(origin).name!r}; or give --name NAME)")
    reader = csv.DictReader(io.StringIO(text))
    try:
        if not reader.fieldnames or not {"setting_hz", "trial"} <= set(reader.fieldnames):
            raise limits.refuse(origin, "a shot CSV needs at least the columns setting_hz, trial, distance_m")
        shots = []
        for row in reader:
            where = f"{origin}: line {reader.line_num}"
            if None in row or None in row.values():
                raise limits.refuse(where, f"{'more' if None in row else 'fewer'} cells than the header's columns")
            if len(shots) >= limits.MAX_SHOTS:
                raise limits.refuse(origin, f"more than {limits.MAX_SHOTS} shots")
            shots.append(_checked_shot(row, where))
    except csv.Error as exc:
        raise limits.refuse(f"{origin}: line {reader.line_num}", f"not CSV ({exc})") from None
    if not shots:
        raise limits.refuse(origin, "no shots in the file")
    spins, trials, slots = plan_from_shots(shots)
    source = f"import:{Path(origin).name}"[: limits.MAX_WORD]
    return _store(log, name, shots, meta={"spins": spins, "trials": trials, "source": source}, slots=slots)


def import_file(log: ShotLog, path: Path, *, name: str | None) -> Session:
    try:
        with open(path, "rb") as handle:
            data = handle.read(limits.MAX_IMPORT_BYTES + 1)
    except OSError as exc:
        raise ShotLogError(f"cannot read {path}: {exc.strerror or exc}") from None
    if len(data) > limits.MAX_IMPORT_BYTES:
        raise limits.refuse(str(path), f"larger than {limits.MAX_IMPORT_BYTES // 2**20} MiB: not a session file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise limits.refuse(str(path), f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    if text.lstrip().startswith("{") or path.suffix.lower() == ".json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise limits.refuse(str(path), f"invalid JSON ({exc})") from None
        except (ValueError, RecursionError) as exc:  # a 5000-digit number, nesting deeper than Python's stack
            raise limits.refuse(str(path), f"invalid JSON ({_first_line(exc) or 'nested too deeply'})") from None
        return import_document(log, doc, name=name, origin=str(path))
    return import_csv(log, text, name=name or path.stem, origin=str(path))


def _first_line(exc) -> str:
    return (str(exc).strip().splitlines() or [""])[0]


def import_essay(log: ShotLog, name: str) -> Session:
    """The essay's Tables 2-3 (3 trials at 9 settings, video-measured spins) as a session."""
    from spinrig.sim.datasets import essay_trials

    shots = [
        {
            "setting_hz": float(t.setting_hz),
            "trial": int(t.trial),
            "spin_hz": float(t.spin_hz),
            "spin_source": "video",
            "distance_m": float(t.distance_m),
            "status": "ok",
            "entry": "essay",
        }
        for t in essay_trials()
    ]
    spins, trials, slots = plan_from_shots(shots, ascending=True)
    meta = {
        "spins": spins,
        "trials": trials,
        "source": "essay",
        "note": "The essay's measured Tables 2-3: 240 fps video spins, distance to the second bounce",
    }
    return _store(log, name, shots, meta=meta, slots=slots)
