"""What may enter the shot log, whatever the door (CLI, JSON, CSV): names, ranges, sizes, counts.

Every check raises ShotLogError with one line that names the field, so a refused import or command
stores nothing (ShotLog.create_session runs `check_session` before its transaction opens).
"""

from __future__ import annotations

import json
import math
import re
from datetime import datetime

from spinrig.host.base.errors import ShotLogError
from spinrig.host.device.replies import SPIN_LIMIT_HZ
from spinrig.host.experiment.measure import MAX_DISTANCE_M, SPIN_RANGE_TEXT
from spinrig.protocol import CONFIG, EVENTS


def _field(fields, name):
    return next(f for f in fields if f.name == name)


MOTOR_LIMIT_HZ = _field(EVENTS["SHOT"].fields, "meas_a_mhz").max / 1000.0
DEVICE_SHOT_MAX = _field(EVENTS["SHOT"].fields, "shot").max
VALVE_MS_MAX = CONFIG["valve_ms"].max

ORDER_MODES = ("as-given", "random")  # the shot log's CHECK on sessions.order_mode
NAME_RULE = "letters, digits, '.', '_' or '-' (up to 64, starting with a letter or digit)"
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
MAX_SETTINGS = 100
MAX_TRIALS = 100
MAX_SHOTS = 20 * MAX_SETTINGS * MAX_TRIALS  # every slot fired, redone and skipped many times over
MAX_NOTE = 2000  # characters of free text
MAX_WORD = 200  # characters of a short text field (entry, source, timestamps)
SEED_MAX = 2**63 - 1  # SQLite's INTEGER
MAX_IMPORT_BYTES = 64 * 1024 * 1024
MAX_VIDEO_JSON = 256 * 1024  # characters of a shot's video analysis (a real one is 1-3 kB)
MAX_PATH = 4096  # characters of a video's path


def refuse(field: str, problem: str) -> ShotLogError:
    return ShotLogError(f"{field}: {problem}")


def check_name(value, field: str = "session name") -> str:
    """A session name usable as a file name and on a command line."""
    if not isinstance(value, str) or not _NAME.fullmatch(value):
        shown = repr(value) if not isinstance(value, str) or len(value) <= 80 else repr(value[:77] + "...")
        raise refuse(field, f"{shown} is not a session name: use {NAME_RULE}")
    return value


def valid_name(value) -> bool:
    """Whether `value` passes check_name (a name an older spinrig made may not)."""
    return isinstance(value, str) and bool(_NAME.fullmatch(value))


def number(value, field: str) -> float:
    """A finite number from JSON (int/float) or CSV (text); bools, lists and objects are refused."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise refuse(field, f"{short(value)} is not a number")
    try:
        result = float(value)
    except (ValueError, OverflowError):
        raise refuse(field, f"{short(value)} is not a number") from None
    if not math.isfinite(result):
        raise refuse(field, f"{short(value)} is not a finite number")
    return result


def integer(value, field: str, low: int, high: int) -> int:
    """A whole number within [low, high] (1.0 and "1" are 1; 1.5 and "1e9" are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise refuse(field, f"{short(value)} is not a whole number")
    if isinstance(value, str):
        text = value.strip()
        if not re.fullmatch(r"[-+]?\d{1,20}", text):
            raise refuse(field, f"{short(value)} is not a whole number")
        value = int(text)
    elif isinstance(value, float):
        if not value.is_integer():
            raise refuse(field, f"{short(value)} is not a whole number")
        value = int(value)
    if not low <= value <= high:
        raise refuse(field, f"{short(value)} is out of range: give {low} to {high}")
    return value


def spin(value, field: str) -> float:
    hz = number(value, field)
    if abs(hz) > SPIN_LIMIT_HZ:
        raise refuse(field, f"{hz:g} Hz is out of range: {SPIN_RANGE_TEXT}")
    return hz


def text(value, field: str, limit: int = MAX_WORD) -> str:
    if not isinstance(value, str):
        raise refuse(field, f"{short(value)} is not text")
    if len(value) > limit:
        raise refuse(field, f"{len(value)} characters is too long: at most {limit}")
    return value


def timestamp(value, field: str) -> str:
    text(value, field)
    try:
        datetime.fromisoformat(value.replace("Z", "+00:00"))
    except ValueError:
        raise refuse(field, f"{short(value)} is not a time (ISO 8601, e.g. 2026-05-01T12:00:00Z)") from None
    return value


def choice(value, field: str, allowed) -> str:
    if value not in allowed:
        raise refuse(field, f"{short(value)} is not one of {', '.join(allowed)}")
    return value


def spins(values, field: str = "spins") -> list[float]:
    """The campaign's settings: 1..MAX_SETTINGS distinct spins in the rig's range."""
    if not isinstance(values, (list, tuple)):
        raise refuse(field, f"{short(values)} is not a list of spins in Hz")
    if not 1 <= len(values) <= MAX_SETTINGS:
        raise refuse(field, f"{len(values)} settings: give 1 to {MAX_SETTINGS}")
    checked = [spin(v, f"{field}[{i}]") for i, v in enumerate(values)]
    if len(set(checked)) != len(checked):
        raise refuse(field, "a spin is listed twice: list each setting once and use trials for repeats")
    return checked


def check_session(name, slots, *, spins_hz, trials, order_mode, seed, source, note, created_at, shots):
    """Everything a new session brings into the log, checked before anything is stored."""
    check_name(name)
    spins_hz = spins(spins_hz)
    trials = integer(trials, "trials", 1, MAX_TRIALS)
    choice(order_mode, "order_mode", ORDER_MODES)
    if seed is not None:
        integer(seed, "seed", 0, SEED_MAX)
    text(source, "source")
    text(note, "note", MAX_NOTE)
    if created_at is not None:
        timestamp(created_at, "created_at")
    expected = {(s, t) for s in spins_hz for t in range(1, trials + 1)}
    if len(slots) != len(expected):
        raise refuse("plan", f"{len(slots)} slots for {len(spins_hz)} settings x {trials} trials: give every one once")
    positions = sorted(s.position for s in slots)
    if positions != list(range(len(slots))) or {(s.setting_hz, s.trial) for s in slots} != expected:
        raise refuse("plan", "positions must run 0..N-1 over every setting and trial exactly once")
    if len(shots) > MAX_SHOTS:
        raise refuse("shots", f"{len(shots)} shots: at most {MAX_SHOTS}")


# A shot record's fields by kind; everything else about a shot is refused by name.
_SPINS = ("setting_hz", "spin_hz", "target_hz")
_DISTANCES = ("distance_m", "first_bounce_m")
_MOTOR_SPEEDS = ("motor_a_hz", "motor_b_hz", "opened_a_hz", "opened_b_hz")
_TIMES = ("recorded_at", "entered_at", "valve_opened_at")
_WHOLE = {"position": (0, MAX_SETTINGS * MAX_TRIALS), "trial": (1, MAX_TRIALS), "valve_ms": (0, VALVE_MS_MAX)}
_WHOLE["device_shot"] = (0, DEVICE_SHOT_MAX)


def video_analysis(value, field: str) -> str:
    """A shot's stored video analysis: the JSON object `rig measure video --json` prints."""
    text(value, field, MAX_VIDEO_JSON)
    try:
        doc = json.loads(value)
    except (ValueError, RecursionError):
        raise refuse(field, "not a JSON document (the analysis `rig measure video --json` prints)") from None
    if not isinstance(doc, dict):
        raise refuse(field, f"{short(doc)} is not a video analysis (a JSON object)")
    return value


def shot_value(key: str, value, field: str, *, statuses, spin_sources):
    """One field of a shot record, typed and range-checked by its kind."""
    if key in _SPINS:
        return spin(value, field)
    if key in _DISTANCES:
        metres = number(value, field)
        if not 0 < metres <= MAX_DISTANCE_M:
            raise refuse(field, f"{metres:g} m is not a distance between 0 and {MAX_DISTANCE_M:g} m")
        return metres
    if key in _MOTOR_SPEEDS:
        hz = number(value, field)
        if abs(hz) > MOTOR_LIMIT_HZ:
            raise refuse(field, f"{hz:g} Hz is beyond the motors' {MOTOR_LIMIT_HZ:g} Hz")
        return hz
    if key == "predicted_m":
        metres = number(value, field)
        if not 0 <= metres <= 10 * MAX_DISTANCE_M:
            raise refuse(field, f"{metres:g} m is not a predicted distance")
        return metres
    if key in _WHOLE:
        return integer(value, field, *_WHOLE[key])
    if key in _TIMES:
        return timestamp(value, field)
    if key == "status":
        return choice(value, field, statuses)
    if key == "spin_source":
        return choice(value, field, spin_sources)
    if key == "video_json":
        return video_analysis(value, field)
    if key == "video_path":
        return text(value, field, MAX_PATH)
    return text(value, field, MAX_NOTE)


def check_values(values: dict, where: str, *, statuses, spin_sources) -> None:
    """What a write method of the shot log stores, checked as an import would check it (so every
    record the log holds exports and imports again); None leaves a field as it is."""
    for key, value in values.items():
        if value is not None:
            shot_value(key, value, f"{where}: {key}", statuses=statuses, spin_sources=spin_sources)


def check_shot(raw, where: str, *, fields, statuses, spin_sources) -> dict:
    """One imported shot record with typed values, refusing what a measurement cannot be."""
    if not isinstance(raw, dict):
        raise refuse(where, f"{short(raw)} is not a shot record")
    unknown = [str(k) for k in raw if k not in fields and k not in ("session", "id")]
    if unknown:
        raise refuse(where, f"unknown field(s) {short(', '.join(sorted(unknown)))}")
    shot = {}
    for key, value in raw.items():
        if key in ("session", "id") or value is None or value == "":
            continue
        shot[key] = shot_value(key, value, f"{where}: {key}", statuses=statuses, spin_sources=spin_sources)
    for key in ("setting_hz", "trial"):
        if key not in shot:
            raise refuse(where, f"{key} is missing")
    shot.setdefault("status", "ok")
    if shot["status"] == "ok":
        if "distance_m" not in shot:
            raise refuse(where, "a measured ('ok') shot needs distance_m")
        if "spin_hz" not in shot:
            shot["spin_hz"], shot["spin_source"] = shot["setting_hz"], "setting"
        shot.setdefault("spin_source", "video")
    return shot


def short(value) -> str:
    shown = repr(value)
    return shown if len(shown) <= 40 else shown[:37] + "..."
