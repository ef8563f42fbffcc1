"""`rig report`: a session's shots per setting (the essay's Table 4), the model beside them, Graph 4.

Per setting, over its measured shots (status 'ok'):
    mean spin and distance                      (Table 4's "average")
    unc = (max - min) / 2                       (the essay's uncertainty)
    std = sample standard deviation (n - 1)
(unc and std are None for a single shot: one shot says nothing about the scatter)
The model is evaluated at the setting's MEAN MEASURED spin, which is how Graph 4 sets each
averaged point against the model curve; residual = measured mean - prediction. The overall
RMS is over the settings' residuals; the per-shot RMS (each shot against the model at its own
measured spin, the quantity `rig calibrate` minimises) is reported beside it. Where shots were
measured from video (`rig measure video`), the 1st bounce's e_y and friction mu are averaged
per setting too (columns e_y, mu, videos; absent when no video measured them). mu averages only
the bounces the ball slid through (`mu_kind` "sliding"): where it stopped sliding, or its spin was
not measured, mu is only a lower bound and is left out (mu_n counts the ones kept).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from decimal import ROUND_HALF_UP, Decimal

from spinrig.host.base.errors import ShotLogError
from spinrig.host.base.text import plural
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
    e_y: float | None = None  # mean over the shots whose video measured the 1st bounce
    mu: float | None = None  # mean over those whose 1st bounce slid throughout (mu_kind "sliding")
    video_n: int = 0
    mu_n: int = 0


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
        bounce = video_bounce(group)
        rows.append(
            SettingSummary(
                setting,
                len(group),
                *spin,
                *distance,
                math.fsum(firsts) / len(firsts) if firsts else None,
                len(firsts),
                e_y=bounce.e_y,
                mu=bounce.mu,
                video_n=bounce.n,
                mu_n=bounce.mu_n,
            )
        )
    return rows


@dataclass(frozen=True)
class VideoBounce:
    """The 1st bounce as a group of shots' videos measured it."""

    e_y: float | None  # mean e_y
    mu: float | None  # mean friction coefficient over the bounces the ball slid through
    n: int  # shots whose video measured the bounce
    mu_n: int  # of them, the ones whose mu is the friction coefficient (mu_kind "sliding")
    mu_left_out: int  # the others with a mu: only a lower bound (stopped sliding, or spin not measured)


def video_bounce(shots: list[ShotRecord]) -> VideoBounce:
    """The 1st bounce over the shots measured from video; mu only where the ball slid throughout."""
    e_ys, mus, left_out, n = [], [], 0, 0
    for shot in shots:
        bounce = ((shot.video() or {}).get("bounces") or [None])[0]
        if not bounce:
            continue
        n += 1
        if bounce.get("e_y") is not None:
            e_ys.append(bounce["e_y"])
        if bounce.get("mu") is not None:
            if bounce.get("mu_kind") == "sliding":
                mus.append(bounce["mu"])
            else:
                left_out += 1
    mean = lambda v: math.fsum(v) / len(v) if v else None  # noqa: E731
    return VideoBounce(mean(e_ys), mean(mus), n, len(mus), left_out)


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
    "first_bounce_n",
    "predicted_m",
    "residual_m",
)


VIDEO_FIELDS = ("e_y", "mu", "video_n", "mu_n")  # only when some shot's video measured them


def _fields(rows: list[SettingSummary]) -> tuple:
    return JSON_FIELDS + (VIDEO_FIELDS if any(r.video_n for r in rows) else ())


def as_records(rows: list[SettingSummary]) -> list[dict]:
    return [{k: getattr(r, k) for k in _fields(rows)} for r in rows]


def as_text(session: Session, rows: list[SettingSummary], sim_options, n_shots: int, per_shot_rms: float) -> str:
    from spinrig.host.base.text import table, wrap

    first = any(r.first_bounce_m is not None for r in rows)
    video = any(r.video_n for r in rows)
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
        + ([fixed(r.first_bounce_m, 3), r.first_bounce_n] if first else [])
        + [fixed(r.predicted_m, 3), fixed(r.residual_m, 3, sign=True)]
        + ([fixed(r.e_y, 3), fixed(r.mu, 3), r.mu_n if r.video_n else "", r.video_n or ""] if video else [])
        for r in rows
    ]
    headers = (
        ["set Hz", "n", "spin Hz", "± Hz", "std Hz", "dist m", "± m", "std m"]
        + (["1st m", "1st n"] if first else [])
        + ["model m", "resid m"]
        + (["e_y", "mu", "mu n", "videos"] if video else [])
    )
    setting_rms = rms(r.residual_m for r in rows)
    videos, sliding = sum(r.video_n for r in rows), sum(r.mu_n for r in rows)
    friction = [
        "",
        wrap(
            f"e_y and mu at the 1st bounce from {plural(videos, 'video')}; mu only from the {sliding} whose ball slid "
            f"throughout the bounce (mu n): {videos - sliding} left out, where the ball stopped sliding (rolled or "
            "gripped) or its spin was not measured, since their mu is only a lower bound"
        ),
    ]
    return "\n".join(
        [
            wrap(
                f"session {session.name}: {plural(n_shots, 'measured shot')} at {plural(len(rows), 'setting')}; "
                f"{sim_options.heading()} at each setting's mean measured spin\n"
                "± = (max - min) / 2 as in the essay's Table 4; std = sample standard deviation (blank for one shot); "
                "n = shots behind spin and distance, 1st n = shots whose 1st bounce was measured"
            ),
            "",
            table(cells, headers, align=[">"] * len(headers)),
            "",
            wrap(
                f"RMS residual {fixed(setting_rms, 3)} m over {plural(len(rows), 'setting')} "
                f"({fixed(per_shot_rms, 3)} m over {plural(n_shots, 'shot')} at their own measured spin)"
            ),
        ]
        + (friction if video else [])
    )


def as_csv(rows: list[SettingSummary]) -> str:
    import csv
    import io

    out = io.StringIO()
    writer = csv.DictWriter(out, _fields(rows), lineterminator="\n")
    writer.writeheader()
    writer.writerows(as_records(rows))
    return out.getvalue()


# ------------------------------------------------------------------------------------ Graph 4

CURVE_SPINS = (-SPIN_LIMIT_HZ, SPIN_LIMIT_HZ, 0.25)
BAND_STEP_HZ = 1.0  # the model's spread is smooth in spin: a coarser grid draws the same band


def model_band(sim_options):
    """(spins, low, high, label): the minmax spread of the model from its parameters' ±, or None
    where the profile gives no ± (the essay model, a profile without uncertainties)."""
    import numpy as np

    from spinrig.sim import uncertainty

    start, stop, _ = CURVE_SPINS
    spins = np.arange(start, stop + BAND_STEP_HZ / 2, BAND_STEP_HZ)
    try:
        spreads = [uncertainty(float(s), method="minmax", **sim_options.kwargs()) for s in spins]
    except ValueError:
        return None
    if not any(u.max_m > u.min_m for u in spreads):
        return None
    return spins, [u.min_m for u in spreads], [u.max_m for u in spreads], "model's spread (minmax of the parameters' ±)"


def graph4_caption(rows: list[SettingSummary], band) -> str:
    singles = sum(1 for r in rows if r.n == 1)
    text = (
        "Error bars: (max - min)/2 of each setting's trials, in spin and in distance (the essay's uncertainty); "
        "small dots: single shots."
    )
    if singles:
        text += f" {plural(singles, 'setting')} with one shot: no bar."
    if band is not None:
        text += " Shaded: the model's spread from its parameters' uncertainties."
    return text + " Lower panel: residual = measured mean - model at the setting's mean measured spin."


def plot_graph4(
    path,
    session: Session,
    rows: list[SettingSummary],
    shots: list[ShotRecord],
    curves: list,
    title=None,
    size=None,
    dpi=None,
):
    """The essay's Graph 4 for a session (spinrig.sim.plots draws it): every shot (faint), each
    setting's mean with its (max - min)/2 error bars, one curve per (label, SimOptions), the
    first model's spread shaded, a residual panel, and a caption saying what the bars are. Returns `path` (a file name or an open binary file)."""
    import numpy as np

    from spinrig.sim.plots import plot_graph4 as draw

    start, stop, step = CURVE_SPINS
    spins = np.arange(start, stop + step / 2, step)
    drawn = {label: (spins, model_distances(spins, sim_options)) for label, sim_options in curves}
    band = model_band(curves[0][1])
    draw(
        drawn,
        path,
        measured=rows,
        shots=shots,
        measured_label=f"session {session.name}",
        title=title or f"Session {session.name}: {len(shots)} shots at {len(rows)} settings",
        band=band,
        caption=graph4_caption(rows, band),
        size=size or (10, 7),
        dpi=dpi or 130,
    )
    return path
