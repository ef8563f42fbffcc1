"""`rig report`: a session's shots per setting (the essay's Table 4), the model beside them, Graph 4.

Per setting, over its measured shots (status 'ok'):
    mean spin and distance                      (Table 4's "average")
    unc = (max - min) / 2                       (the essay's uncertainty)
    std = sample standard deviation (n - 1)
(unc and std are None for a single shot: one shot says nothing about the scatter)
The model is evaluated at the setting's MEAN MEASURED spin, which is how Graph 4 sets each
averaged point against the model curve; residual = measured mean - prediction. The overall
RMS is over the settings' residuals; the per-shot RMS (each shot against the model at its own
measured spin, the quantity `rig calibrate` minimises) is reported beside it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

from spinrig.host.base.errors import ShotLogError
from spinrig.host.device.replies import SPIN_LIMIT_HZ
from spinrig.host.experiment.shotlog import Session, ShotLog, ShotRecord
from spinrig.sim.aero import DEFAULT_AERO


@dataclass(frozen=True)
class SettingSummary:
    setting_hz: float
    n: int
    spin_hz: float
    spin_unc_hz: float | None
    spin_std_hz: float | None
    distance_m: float
    distance_unc_m: float | None
    distance_std_m: float | None
    first_bounce_m: float | None
    first_bounce_n: int
    predicted_m: float | None = None
    residual_m: float | None = None


def fixed(value: float | None, places: int, sign: bool = False) -> str:
    """Round half up, as tables are printed by hand (0.715 -> 0.72), not half-even on binary floats."""
    if value is None:
        return ""
    quantum = Decimal(1).scaleb(-places)
    text = str(Decimal(f"{value:.12g}").quantize(quantum, rounding=ROUND_HALF_UP))
    if text.startswith("-") and Decimal(text) == 0:
        text = text[1:]
    return f"+{text}" if sign and not text.startswith("-") else text


def _spread(values: list[float]) -> tuple[float, float | None, float | None]:
    n = len(values)
    mean = math.fsum(values) / n
    if n == 1:
        return mean, None, None
    unc = (max(values) - min(values)) / 2
    std = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1))
    return mean, unc, std


def measured_shots(log: ShotLog, session: Session) -> list[ShotRecord]:
    shots = log.shots(session, statuses=("ok",))
    if not shots:
        raise ShotLogError(
            f"session {session.name!r} has no measured shots yet: `rig session run {session.name}` records some"
        )
    return shots


def summarise(shots: list[ShotRecord]) -> list[SettingSummary]:
    """One summary per spin setting, in ascending spin."""
    by_setting: dict[float, list[ShotRecord]] = {}
    for shot in shots:
        by_setting.setdefault(shot.setting_hz, []).append(shot)
    rows = []
    for setting in sorted(by_setting):
        group = by_setting[setting]
        spin = _spread([s.spin_hz for s in group])
        distance = _spread([s.distance_m for s in group])
        firsts = [s.first_bounce_m for s in group if s.first_bounce_m is not None]
        rows.append(
            SettingSummary(
                setting, len(group), *spin, *distance, math.fsum(firsts) / len(firsts) if firsts else None, len(firsts)
            )
        )
    return rows


def model_label(sim_options) -> str:
    """`slide, profile rig` (+ aero and --set overrides when not the defaults): a curve's legend on the plot."""
    if sim_options.resolved_model() == "essay":
        return "essay program (its Table 1)"
    extra = "" if sim_options.aero == DEFAULT_AERO else f", aero {sim_options.aero}"
    extra += "".join(f", {k}={v:g}" for k, v in sim_options.params.items())
    return f"{sim_options.resolved_model()}, profile {sim_options.profile}{extra}"


def model_distances(spins, sim_options):
    """Predicted distance to the second bounce at each spin (vectorised)."""
    import numpy as np

    from spinrig.sim import predict_many

    return np.asarray(predict_many(np.asarray(spins, dtype=float), **sim_options.kwargs()).distance_m, dtype=float)


def with_predictions(rows: list[SettingSummary], sim_options) -> list[SettingSummary]:
    predicted = model_distances([r.spin_hz for r in rows], sim_options)
    return [
        SettingSummary(**{**asdict(r), "predicted_m": float(p), "residual_m": r.distance_m - float(p)})
        for r, p in zip(rows, predicted)
    ]


def rms(values) -> float:
    values = list(values)
    return math.sqrt(math.fsum(v * v for v in values) / len(values))


def shot_rms(shots: list[ShotRecord], sim_options) -> float:
    predicted = model_distances([s.spin_hz for s in shots], sim_options)
    return rms(s.distance_m - float(p) for s, p in zip(shots, predicted))


# ------------------------------------------------------------------------------------ output

JSON_FIELDS = (
    "setting_hz",
    "n",
    "spin_hz",
    "spin_unc_hz",
    "spin_std_hz",
    "distance_m",
    "distance_unc_m",
    "distance_std_m",
    "first_bounce_m",
    "predicted_m",
    "residual_m",
)


def as_records(rows: list[SettingSummary]) -> list[dict]:
    return [{k: getattr(r, k) for k in JSON_FIELDS} for r in rows]


def as_text(session: Session, rows: list[SettingSummary], sim_options, n_shots: int, per_shot_rms: float) -> str:
    from spinrig.host.base.text import plural, table

    first = any(r.first_bounce_m is not None for r in rows)
    cells = [
        [
            fixed(r.setting_hz, 2),
            r.n,
            fixed(r.spin_hz, 2),
            fixed(r.spin_unc_hz, 2),
            fixed(r.spin_std_hz, 2),
            fixed(r.distance_m, 3),
            fixed(r.distance_unc_m, 3),
            fixed(r.distance_std_m, 3),
        ]
        + ([fixed(r.first_bounce_m, 3)] if first else [])
        + [fixed(r.predicted_m, 3), fixed(r.residual_m, 3, sign=True)]
        for r in rows
    ]
    headers = (
        ["set Hz", "n", "spin Hz", "± Hz", "std Hz", "dist m", "± m", "std m"]
        + (["1st m"] if first else [])
        + ["model m", "resid m"]
    )
    setting_rms = rms(r.residual_m for r in rows)
    return "\n".join(
        [
            f"session {session.name}: {plural(n_shots, 'measured shot')} at {plural(len(rows), 'setting')}; "
            f"{sim_options.heading()} at each setting's mean measured spin",
            "± = (max - min) / 2 as in the essay's Table 4; std = sample standard deviation (blank for one shot)",
            "",
            table(cells, headers, align=[">"] * len(headers)),
            "",
            f"RMS residual {fixed(setting_rms, 3)} m over {plural(len(rows), 'setting')} "
            f"({fixed(per_shot_rms, 3)} m over {plural(n_shots, 'shot')} at their own measured spin)",
        ]
    )


def as_csv(rows: list[SettingSummary]) -> str:
    import csv
    import io

    out = io.StringIO()
    writer = csv.DictWriter(out, JSON_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(as_records(rows))
    return out.getvalue()


# ------------------------------------------------------------------------------------ Graph 4

CURVE_SPINS = (-SPIN_LIMIT_HZ, SPIN_LIMIT_HZ, 0.25)


def plot_graph4(path, session: Session, rows: list[SettingSummary], shots: list[ShotRecord], curves: list) -> Path:
    """The essay's Graph 4 for a session (spinrig.sim.plots draws it): every shot (faint), each
    setting's mean with its (max - min)/2 error bars, and one curve per (label, SimOptions)."""
    import numpy as np

    from spinrig.sim.plots import plot_graph4 as draw

    start, stop, step = CURVE_SPINS
    spins = np.arange(start, stop + step / 2, step)
    drawn = {label: (spins, model_distances(spins, sim_options)) for label, sim_options in curves}
    draw(
        drawn,
        path,
        measured=rows,
        shots=shots,
        measured_label=f"session {session.name}",
        title=f"Session {session.name}: {len(shots)} shots at {len(rows)} settings (small dots: single shots)",
    )
    return Path(path)
