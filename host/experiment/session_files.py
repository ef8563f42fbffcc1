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
import math
from pathlib import Path

from spinrig.host.base.clock import iso_utc
from spinrig.host.device.replies import SPIN_LIMIT_HZ
from spinrig.host.experiment.campaign import ORDER_MODES
from spinrig.host.experiment.measure import MAX_DISTANCE_M, SPIN_RANGE_TEXT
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
_FLOAT_FIELDS = {
    "setting_hz",
    "spin_hz",
    "distance_m",
    "first_bounce_m",
    "target_hz",
    "motor_a_hz",
    "motor_b_hz",
    "opened_a_hz",
    "opened_b_hz",
    "predicted_m",
}
_INT_FIELDS = {"position", "trial", "valve_ms", "device_shot"}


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
    path = folder / f"{session.name}-{stamp}.json"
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


def _bad(where: str, problem: str) -> ShotLogError:
    return ShotLogError(f"{where}: {problem}")


def _checked_shot(raw: dict, where: str) -> dict:
    """A shot record with typed values, refusing what a measurement cannot be."""
    unknown = set(raw) - set(SHOT_IMPORT_FIELDS) - {"session", "id"}
    if unknown:
        raise _bad(where, f"unknown field(s) {', '.join(sorted(unknown))}")
    shot = {}
    for key, value in raw.items():
        if key in ("session", "id") or value is None or value == "":
            continue
        try:
            shot[key] = float(value) if key in _FLOAT_FIELDS else int(value) if key in _INT_FIELDS else str(value)
        except ValueError:
            raise _bad(where, f"{key} = {value!r} is not a number") from None
        if key in _FLOAT_FIELDS and not math.isfinite(shot[key]):
            raise _bad(where, f"{key} = {value!r} is not a finite number")
    for key in ("setting_hz", "trial"):
        if key not in shot:
            raise _bad(where, f"{key} is missing")
    shot.setdefault("status", "ok")
    if shot["status"] not in SHOT_STATUSES:
        raise _bad(where, f"status {shot['status']!r} is not one of {', '.join(SHOT_STATUSES)}")
    for key in ("setting_hz", "spin_hz", "target_hz"):
        if key in shot and abs(shot[key]) > SPIN_LIMIT_HZ:
            raise _bad(where, f"{key} = {shot[key]:g} is out of range: {SPIN_RANGE_TEXT}")
    for key in ("distance_m", "first_bounce_m"):
        if key in shot and not 0 < shot[key] <= MAX_DISTANCE_M:
            raise _bad(where, f"{key} = {shot[key]:g} m is not a distance between 0 and {MAX_DISTANCE_M:g} m")
    if shot["status"] == "ok":
        if "distance_m" not in shot:
            raise _bad(where, "a measured ('ok') shot needs distance_m")
        if "spin_hz" not in shot:
            shot["spin_hz"], shot["spin_source"] = shot["setting_hz"], "setting"
        shot.setdefault("spin_source", "video")
    if shot.get("spin_source") not in (None, *SPIN_SOURCES):
        raise _bad(where, f"spin_source {shot['spin_source']!r} is not one of {', '.join(SPIN_SOURCES)}")
    return shot


def plan_from_shots(shots: list[dict], *, ascending: bool = False) -> tuple[list[float], int, list[Slot]]:
    """Settings (first-appearance order, or ascending), trials and an as-given plan covering every shot."""
    spins = list(dict.fromkeys(s["setting_hz"] for s in shots))
    if ascending:
        spins.sort()
    trials = max(s["trial"] for s in shots)
    slots = [Slot(p, spin, t) for p, (spin, t) in enumerate((s, t) for s in spins for t in range(1, trials + 1))]
    return spins, trials, slots


def _store(log: ShotLog, name: str, shots: list[dict], *, meta: dict, slots: list[Slot]) -> Session:
    return log.create_session(
        name,
        slots,
        spins=meta["spins"],
        trials=int(meta["trials"]),
        order_mode=meta.get("order_mode", "as-given"),
        seed=meta.get("seed"),
        source=meta.get("source", "import"),
        note=meta.get("note", ""),
        created_at=meta.get("created_at"),
        shots=shots,
    )


def import_document(log: ShotLog, doc: dict, *, name: str | None, origin: str) -> Session:
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise _bad(origin, f"not a {FORMAT} document (export one with `rig session export NAME --json`)")
    if not isinstance(doc.get("schema"), int) or doc["schema"] > SCHEMA_VERSION:
        raise _bad(
            origin,
            f"written by a newer spinrig (schema {doc.get('schema')}, this one reads up to "
            f"{SCHEMA_VERSION}): upgrade spinrig",
        )
    try:
        meta = dict(doc["session"])
        slots = [Slot(int(p["position"]), float(p["setting_hz"]), int(p["trial"])) for p in doc["plan"]]
        raw_shots = list(doc["shots"])
    except (KeyError, TypeError, ValueError) as exc:
        raise _bad(origin, f"malformed document ({exc})") from None
    if meta.get("order_mode", "as-given") not in ORDER_MODES:
        raise _bad(origin, f"order_mode {meta['order_mode']!r} is not one of {', '.join(ORDER_MODES)}")
    shots = [_checked_shot(s, f"{origin}: shot {i + 1}") for i, s in enumerate(raw_shots)]
    return _store(log, name or meta["name"], shots, meta=meta, slots=slots)


def import_csv(log: ShotLog, text: str, *, name: str, origin: str) -> Session:
    reader = csv.DictReader(io.StringIO(text))
    if not reader.fieldnames or not {"setting_hz", "trial"} <= set(reader.fieldnames):
        raise _bad(origin, "a shot CSV needs at least the columns setting_hz, trial, distance_m")
    shots = [_checked_shot(row, f"{origin}: line {n + 2}") for n, row in enumerate(reader)]
    if not shots:
        raise _bad(origin, "no shots in the file")
    spins, trials, slots = plan_from_shots(shots)
    return _store(
        log, name, shots, meta={"spins": spins, "trials": trials, "source": f"import:{Path(origin).name}"}, slots=slots
    )


def import_file(log: ShotLog, path: Path, *, name: str | None) -> Session:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ShotLogError(f"cannot read {path}: {exc}") from None
    if text.lstrip().startswith("{") or path.suffix.lower() == ".json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise _bad(str(path), f"invalid JSON ({exc})") from None
        return import_document(log, doc, name=name, origin=str(path))
    return import_csv(log, text, name=name or path.stem, origin=str(path))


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
