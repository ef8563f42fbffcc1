"""Fit effective parameters to measured distances (least squares), with leave-one-setting-out RMS.

`fit_parameters` is what `rig calibrate` runs; `fit_rig_profile` is the fit that produced the
shipped `rig` profile (sim/data/rig.toml) from the essay's Tables 2-3, and
`python -m spinrig.sim.fitting --write` regenerates that file.
"""

import math
from dataclasses import dataclass

import numpy as np

from spinrig.sim import params as P
from spinrig.sim.aero import DEFAULT_AERO
from spinrig.sim.model import predict_many
from spinrig.sim.profiles import DATA_DIR, load_profile, profile_document, write_atomically
from spinrig.sim.tomlwrite import dumps

# The shipped fit: an effective friction and the launcher's kick, vy0 -= launch_vy_per_hz2 spin |spin|.
# The kick growing as spin squared predicts settings left out of the fit better than the kick in
# proportion to spin (0.067 vs 0.085 m) with the same number of parameters; MODEL.md compares
# every candidate. e_y stays at the essay's drop-test value: fitted too, it trades off against mu
# (correlation -0.99) and comes out 0.9 +- 0.8, i.e. these data do not determine it.
RIG_FIT = ("mu", "launch_vy_per_hz2")
MAX_CONDITION = 1e8  # of the column-scaled Jacobian: beyond it the parameters are not separable
UNDETERMINED = 0.1  # a standard error above this fraction of the valid range: not determined


class FitError(ValueError):
    """The data cannot determine the requested parameters; str() says which and why."""


@dataclass(frozen=True)
class FitResult:
    names: tuple
    values: dict  # fitted parameters
    standard_errors: dict  # one standard uncertainty each (from the Jacobian and the residual scatter)
    correlation: list  # matrix in the order of `names`
    residuals_m: np.ndarray  # measured - model, per point
    rms_m: float
    loo_residuals_m: np.ndarray  # each setting predicted by the fit without it
    loo_rms_m: float
    groups: np.ndarray  # the setting of each point
    setting_rms_m: float  # RMS over settings of (mean measured - mean model)
    loo_setting_rms_m: float  # RMS over settings of (mean measured - mean predicted without it)
    n_points: int
    n_groups: int
    model: str
    aero: str
    base_profile: str
    fixed: dict  # the base profile's values plus `fixed` overrides: everything not fitted

    def params(self):
        """The parameters a profile needs: what differs from the defaults, plus everything fitted."""
        values = {**self.fixed, **self.values}
        return {k: v for k, v in values.items() if k in self.values or v != P.DEFAULTS[k]}


def _evaluate(spins, fit, x, model, aero, base, fixed):
    overrides = {**fixed, **dict(zip(fit, x))}
    return predict_many(spins, model=model, aero=aero, profile=base, **overrides).distance_m


def _solve(spins, distances, fit, x0, model, aero, base, fixed):
    from scipy.optimize import least_squares

    low = [P.PARAMETERS[n].low for n in fit]
    high = [P.PARAMETERS[n].high for n in fit]
    x0 = np.clip(x0, low, high)
    return least_squares(
        lambda x: _evaluate(spins, fit, x, model, aero, base, fixed) - distances,
        x0,
        bounds=(low, high),
        x_scale="jac",
        diff_step=1e-6,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=400,
    )


def fit_parameters(
    spins_hz,
    distances_m,
    fit=RIG_FIT,
    model="slide",
    base_profile="physics",
    *,
    aero=DEFAULT_AERO,
    groups=None,
    **fixed,
):
    """Least-squares values of `fit` (parameter names) so that the model matches the distances.

    spins_hz, distances_m: one entry per shot (or per setting average). groups: the setting of
    each point (default: points with equal spin form a setting), used for the leave-one-setting-out
    RMS, the honest figure for predicting a setting not yet measured. Raises FitError when the
    data cannot determine the parameters (too few points or settings, a parameter without effect,
    an ill-conditioned Jacobian).
    """
    fit = tuple(P.require_name(n) for n in fit)
    if not fit or len(set(fit)) != len(fit):
        raise FitError("name each parameter to fit once, e.g. mu,launch_vy_per_hz")
    spins = np.asarray(spins_hz, dtype=float)
    distances = np.asarray(distances_m, dtype=float)
    if spins.shape != distances.shape or spins.ndim != 1:
        raise FitError("give one spin per distance")
    groups = np.asarray(spins if groups is None else groups)
    labels = np.unique(groups)
    if len(distances) <= len(fit) or len(labels) < len(fit):
        raise FitError(
            f"{len(distances)} points at {len(labels)} settings cannot determine {len(fit)} "
            f"parameters ({', '.join(fit)}): measure more settings"
        )
    base = load_profile(base_profile)
    base_values = P.resolve(base.params, fixed)
    fixed = {k: v for k, v in base_values.items() if k not in fit}
    x0 = np.array([base_values[n] for n in fit])
    result = _solve(spins, distances, fit, x0, model, aero, base, fixed)
    jac = result.jac
    scale = np.linalg.norm(jac, axis=0)
    dead = [n for n, s in zip(fit, scale) if not s > 1e-9 * math.sqrt(len(spins))]
    if dead:
        raise FitError(
            f"{', '.join(dead)} does not change the predicted distance with model {model}: it cannot be fitted"
        )
    scaled = jac / scale
    condition = np.linalg.cond(scaled)
    if not condition < MAX_CONDITION:
        raise FitError(
            f"the data cannot tell {', '.join(fit)} apart (condition number {condition:.1e}): fit fewer parameters"
        )
    residuals = -result.fun
    dof = len(distances) - len(fit)
    sigma2 = float(residuals @ residuals) / dof
    cov = np.linalg.inv(scaled.T @ scaled) / np.outer(scale, scale) * sigma2
    err = np.sqrt(np.diag(cov))
    loose = [
        f"{n} = {v:.3g} +- {e:.2g}"
        for n, v, e in zip(fit, result.x, err)
        if e > UNDETERMINED * (P.PARAMETERS[n].high - P.PARAMETERS[n].low)
    ]
    if loose:
        raise FitError(
            f"these data do not determine {'; '.join(loose)}: keep it at its measured value and fit the others"
        )
    loo = np.empty_like(distances)
    for label in labels:
        held = groups == label
        sub = _solve(spins[~held], distances[~held], fit, result.x, model, aero, base, fixed)
        loo[held] = distances[held] - _evaluate(spins[held], fit, sub.x, model, aero, base, fixed)
    return FitResult(
        names=fit,
        values=dict(zip(fit, map(float, result.x))),
        standard_errors=dict(zip(fit, map(float, err))),
        correlation=_correlation(cov, err),
        residuals_m=residuals,
        rms_m=float(np.sqrt(np.mean(residuals**2))),
        loo_residuals_m=loo,
        loo_rms_m=float(np.sqrt(np.mean(loo**2))),
        groups=groups,
        setting_rms_m=_setting_rms(residuals, groups, labels),
        loo_setting_rms_m=_setting_rms(loo, groups, labels),
        n_points=len(distances),
        n_groups=len(labels),
        model=model,
        aero=aero,
        base_profile=base.name,
        fixed=fixed,
    )


def _correlation(cov, err):
    scale = np.outer(err, err)
    corr = np.divide(cov, scale, out=np.zeros_like(cov), where=scale > 0)
    np.fill_diagonal(corr, 1.0)
    return corr.tolist()


def _setting_rms(residuals, groups, labels):
    means = [residuals[groups == label].mean() for label in labels]
    return float(np.sqrt(np.mean(np.square(means))))


def fit_rig_profile():
    """The shipped `rig` fit: RIG_FIT with `slide` on every trial of the essay's Tables 2-3."""
    from spinrig.sim.datasets import essay_trials

    trials = essay_trials()
    return fit_parameters(
        [t.spin_hz for t in trials],
        [t.distance_m for t in trials],
        RIG_FIT,
        model="slide",
        base_profile="physics",
        groups=[t.setting_hz for t in trials],
    )


def rig_profile_text(result=None):
    """The text of sim/data/rig.toml: the fit's values, standard errors, correlation, residuals."""
    from spinrig.sim.datasets import essay_trials

    r = result or fit_rig_profile()
    trials = essay_trials()
    spins = np.array([t.spin_hz for t in trials])
    measured = np.array([t.distance_m for t in trials])
    model = measured - r.residuals_m
    labels = sorted(set(r.groups.tolist()))

    def per_setting(values):
        return [round(float(values[r.groups == label].mean()), 4) for label in labels]

    within = measured - np.array([measured[r.groups == g].mean() for g in r.groups])
    provenance = {
        "source": "the essay's Tables 2-3, sim/data/essay_measurements.csv",
        "method": (
            f"scipy.optimize.least_squares over every trial, model {r.model}, aero {r.aero}, "
            f"base profile {r.base_profile}; fitted {', '.join(r.names)}; e_y kept at the drop-test 0.604"
        ),
        "generated_by": "python -m spinrig.sim.fitting --write",
        "n_shots": r.n_points,
        "n_settings": r.n_groups,
        "rms_m": round(r.rms_m, 4),
        "loo_rms_m": round(r.loo_rms_m, 4),
        "setting_rms_m": round(r.setting_rms_m, 4),
        "loo_setting_rms_m": round(r.loo_setting_rms_m, 4),
        "within_setting_sd_m": round(float(np.sqrt(within @ within / (r.n_points - r.n_groups))), 4),
        "residuals": {
            "setting_hz": labels,
            "mean_spin_hz": per_setting(spins),
            "measured_m": per_setting(measured),
            "model_m": per_setting(model),
            "residual_m": per_setting(r.residuals_m),
            "loo_residual_m": per_setting(r.loo_residuals_m),
        },
    }
    doc = profile_document(
        "rig",
        r.params(),
        description=(
            "fitted to the essay's rig (Tables 2-3): effective friction of the slide law and the "
            "launcher's vertical kick, growing as spin squared"
        ),
        model=r.model,
        provenance=provenance,
        uncertainty=r.standard_errors,
        correlation={"names": list(r.names), "matrix": r.correlation},
    )
    return dumps(
        doc,
        header="Built-in profile `rig`: generated by `python -m spinrig.sim.fitting --write`; "
        "do not edit by hand.\nResiduals are measured - model (m).",
    )


def main(argv=None):
    import argparse

    parser = argparse.ArgumentParser(prog="python -m spinrig.sim.fitting", description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="write sim/data/rig.toml (else print it)")
    args = parser.parse_args(argv)
    text = rig_profile_text()
    if args.write:
        print(write_atomically(DATA_DIR / "rig.toml", text))
    else:
        print(text, end="")


if __name__ == "__main__":
    main()
