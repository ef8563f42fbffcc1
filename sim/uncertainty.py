"""Uncertainty of a prediction: `minmax` (the essay's parameter extremes) or `mc` (Monte Carlo)."""

import itertools
from dataclasses import asdict, dataclass

import numpy as np

from spinrig.sim import params as P
from spinrig.sim.aero import DEFAULT_AERO
from spinrig.sim.model import model_name, predict, predict_many
from spinrig.sim.profiles import DEFAULT_PROFILE, load_profile

METHODS = ("minmax", "mc")


@dataclass(frozen=True)
class Uncertainty:
    """The spread of the distance to the second bounce (m) at one spin."""

    spin_hz: float
    method: str
    model: str
    profile: str
    nominal_m: float
    min_m: float
    max_m: float
    mean_m: float | None = None  # mc only
    std_m: float | None = None  # mc only
    ci95_m: tuple | None = None  # mc only: 2.5 % and 97.5 % quantiles
    n: int = 0  # predictions evaluated
    varied: dict | None = None  # parameter -> +- used

    @property
    def half_range_m(self):
        """(max - min) / 2, the essay's uncertainty column."""
        return (self.max_m - self.min_m) / 2

    def to_dict(self):
        doc = asdict(self)
        doc["half_range_m"] = self.half_range_m
        if self.ci95_m is not None:
            doc["ci95_m"] = list(self.ci95_m)
        return doc


def uncertainty(
    spin_hz, method="minmax", n=1000, seed=None, *, model=None, aero=DEFAULT_AERO, profile=DEFAULT_PROFILE, **params
):
    """The distance's spread at `spin_hz` from the parameters' +- (the profile's, else the essay's).

    minmax: every corner of the +- box (2^k predictions for k uncertain parameters; the essay
    pushed each parameter to the end that lengthens the flight, which is one of these corners).
    With model="essay" it is the essay program's own recipe (essay.EXTREMES), as in Table 1.
    mc: n samples, each parameter normal with sigma = its +-, jointly normal where the profile
    has a fit's correlation matrix, clipped to the valid range; mean, std and 95 % interval.
    """
    if method not in METHODS:
        raise ValueError(f"unknown uncertainty method {method!r}; valid: {', '.join(METHODS)}")
    prof = load_profile(profile)
    law = model_name(model, prof)
    options = dict(model=law, aero=aero, profile=prof)
    nominal = predict(spin_hz, **options, **params).distance_m
    if law == "essay":
        prof = load_profile("physics")
    values = P.resolve({} if law == "essay" else prof.params, params)
    spread = prof.plus_minus()
    common = dict(spin_hz=float(spin_hz), method=method, model=law, profile=prof.name, nominal_m=nominal, varied=spread)
    if method == "minmax":
        if law == "essay":
            from spinrig.sim.essay import EXTREMES

            ends = [predict(spin_hz, **options, **{**params, **EXTREMES[end]}).distance_m for end in ("min", "max")]
            return Uncertainty(**{**common, "varied": None}, min_m=min(ends), max_m=max(ends), n=3)
        names = list(spread)
        corners = np.array(list(itertools.product((-1.0, 1.0), repeat=len(names))))
        lanes = {name: _clip(name, values[name] + corners[:, i] * spread[name]) for i, name in enumerate(names)}
        d = predict_many(spin_hz, **options, **{**params, **lanes}).distance_m
        return Uncertainty(**common, min_m=float(np.nanmin(d)), max_m=float(np.nanmax(d)), n=len(d) + 1)
    samples = _samples(prof, spread, values, int(n), np.random.default_rng(seed))
    d = predict_many(spin_hz, **options, **{**params, **samples}).distance_m
    d = d[np.isfinite(d)]
    low, high = np.quantile(d, [0.025, 0.975])
    return Uncertainty(
        **common,
        min_m=float(d.min()),
        max_m=float(d.max()),
        mean_m=float(d.mean()),
        std_m=float(d.std(ddof=1)),
        ci95_m=(float(low), float(high)),
        n=len(d),
    )


def _clip(name, value):
    p = P.PARAMETERS[name]
    return np.clip(value, p.low, p.high)


def _samples(prof, spread, values, n, rng):
    """n parameter sets: independent normals, except the profile's correlated (fitted) group."""
    names = list(spread)
    sigma = np.array([spread[k] for k in names])
    corr = np.eye(len(names))
    if prof.correlation:
        group = [k for k in prof.correlation["names"] if k in spread]
        matrix = np.asarray(prof.correlation["matrix"], dtype=float)
        where = [prof.correlation["names"].index(k) for k in group]
        at = [names.index(k) for k in group]
        corr[np.ix_(at, at)] = matrix[np.ix_(where, where)]
    draws = rng.multivariate_normal(np.zeros(len(names)), corr * np.outer(sigma, sigma), size=n)
    return {k: _clip(k, values[k] + draws[:, i]) for i, k in enumerate(names)}
