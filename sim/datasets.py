"""The essay's tables shipped as data (sim/data/*.csv, source named in each file's header)."""

import csv
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent / "data"


@dataclass(frozen=True)
class Trial:
    """One shot of Tables 2-3: the intended setting, the trial number, video spin and distance."""

    setting_hz: float
    trial: int
    spin_hz: float
    distance_m: float


@dataclass(frozen=True)
class Average:
    """One row of Table 4: mean spin and distance of a setting with (max - min) / 2 uncertainties."""

    spin_hz: float
    spin_unc_hz: float
    distance_m: float
    distance_unc_m: float


@dataclass(frozen=True)
class Table1Row:
    """One row of Table 1: the essay program's distance and its min/max/uncertainty columns."""

    spin_hz: float
    distance_m: float
    min_m: float
    max_m: float
    uncertainty_m: float


def _rows(name):
    with open(DATA_DIR / name, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(line for line in handle if not line.startswith("#")))


@lru_cache(maxsize=None)
def essay_trials():
    """Tables 2-3: 27 trials (9 settings x 3), ascending setting, negative spin = backspin."""
    return tuple(
        Trial(float(r["setting_hz"]), int(r["trial"]), float(r["spin_hz"]), float(r["distance_m"]))
        for r in _rows("essay_measurements.csv")
    )


@lru_cache(maxsize=None)
def essay_table4():
    """Table 4 as printed (tests check it equals the averages of essay_trials() when rounded)."""
    return tuple(
        Average(*(float(r[k]) for k in ("spin_hz", "spin_unc_hz", "distance_m", "distance_unc_m")))
        for r in _rows("essay_table4.csv")
    )


@lru_cache(maxsize=None)
def essay_table1():
    """Table 1 as printed: the essay program's output, -16..16 Hz in steps of 2."""
    return tuple(
        Table1Row(*(float(r[k]) for k in ("spin_hz", "distance_m", "min_m", "max_m", "uncertainty_m")))
        for r in _rows("essay_table1.csv")
    )


def table4_from_trials(trials=None):
    """Table 4 recomputed: per setting, mean spin and distance with (max - min) / 2 (unrounded)."""
    groups = {}
    for t in trials or essay_trials():
        groups.setdefault(t.setting_hz, []).append(t)
    rows = []
    for setting in sorted(groups):
        spins = [t.spin_hz for t in groups[setting]]
        dists = [t.distance_m for t in groups[setting]]
        rows.append(
            Average(
                sum(spins) / len(spins),
                (max(spins) - min(spins)) / 2,
                sum(dists) / len(dists),
                (max(dists) - min(dists)) / 2,
            )
        )
    return tuple(rows)
