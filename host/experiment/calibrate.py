"""`rig calibrate`: fit simulation parameters to a session's shots, report the fit, save a profile.

Every measured shot is one point at its own measured spin (not the setting's mean), grouped by
setting for the leave-one-setting-out RMS: each setting in turn is predicted by a fit that
never saw it, which is the honest error for a spin not yet measured. The least squares, the
refusals (too few settings, a parameter without effect, parameters the data cannot tell apart
or do not determine) and the standard errors are spinrig.sim.fit_parameters'.
"""

from __future__ import annotations

from spinrig.host.base.clock import iso_utc
from spinrig.host.experiment.report import fixed, measured_shots
from spinrig.host.experiment.shotlog import Session, ShotLog


def video_constants(log: ShotLog, session: Session) -> tuple[dict, str]:
    """e_y and mu as the session's videos measured them at the 1st bounce (means over its shots),
    mu only from the bounces the ball slid through; and a line saying what was held and left out."""
    from spinrig.host.base.errors import BadInput
    from spinrig.host.base.text import plural
    from spinrig.host.experiment.report import video_bounce

    b = video_bounce(measured_shots(log, session))
    if not b.n:
        raise BadInput(
            f"session {session.name!r} has no shot measured from video: `rig session measure {session.name} DIR` adds them"
        )
    held = {k: v for k, v in (("e_y", b.e_y), ("mu", b.mu)) if v is not None}
    parts = [f"e_y {fixed(b.e_y, 3)}"] if b.e_y is not None else []
    if b.mu is not None:
        parts.append(f"mu {fixed(b.mu, 3)} from the {b.mu_n} whose ball slid throughout the 1st bounce")
    else:
        parts.append("mu not held: in none did the ball slide throughout the 1st bounce")
    if b.mu_left_out:
        parts.append(
            f"{b.mu_left_out} left out of mu (the ball stopped sliding or its spin was not measured: a lower bound)"
        )
    return held, f"held at the values of {plural(b.n, 'video')}: " + "; ".join(parts)


def fit_session(log: ShotLog, session: Session, fit, *, model, aero, base_profile, overrides):
    from spinrig.sim import fit_parameters

    shots = measured_shots(log, session)
    return fit_parameters(
        [s.spin_hz for s in shots],
        [s.distance_m for s in shots],
        tuple(fit),
        model=model,
        base_profile=base_profile,
        aero=aero,
        groups=[s.setting_hz for s in shots],
        **overrides,
    )


def provenance(session: Session, result) -> dict:
    """What a saved profile records about where its values come from."""
    return {
        "session": session.name,
        "session_source": session.source,
        "date": iso_utc(),
        "method": (
            f"rig calibrate: scipy.optimize.least_squares over every measured shot at its measured spin, "
            f"model {result.model}, aero {result.aero}, base profile {result.base_profile}; "
            f"fitted {', '.join(result.names)}"
        ),
        "fit": list(result.names),
        "aero": result.aero,
        "n_shots": result.n_points,
        "n_settings": result.n_groups,
        "rms_m": round(result.rms_m, 4),
        "loo_rms_m": round(result.loo_rms_m, 4),
        "setting_rms_m": round(result.setting_rms_m, 4),
        "loo_setting_rms_m": round(result.loo_setting_rms_m, 4),
    }


def save_profile(name: str, session: Session, result, description: str | None = None):
    from spinrig.sim import save_user_profile

    return save_user_profile(
        name,
        result.params(),
        model=result.model,
        provenance=provenance(session, result),
        description=description or f"calibrated on session {session.name} ({', '.join(result.names)} fitted)",
        uncertainty=result.standard_errors,
        correlation={"names": list(result.names), "matrix": result.correlation},
    )


def as_record(session: Session, result) -> dict:
    return {
        "session": session.name,
        "model": result.model,
        "aero": result.aero,
        "base_profile": result.base_profile,
        "fit": list(result.names),
        "values": result.values,
        "standard_errors": result.standard_errors,
        "correlation": result.correlation,
        "rms_m": result.rms_m,
        "loo_rms_m": result.loo_rms_m,
        "setting_rms_m": result.setting_rms_m,
        "loo_setting_rms_m": result.loo_setting_rms_m,
        "n_shots": result.n_points,
        "n_settings": result.n_groups,
        "settings": per_setting(result),
    }


def per_setting(result) -> list[dict]:
    """Mean residual of each setting in the fit and predicted without it (measured - model)."""
    import numpy as np

    rows = []
    for label in sorted(set(result.groups.tolist())):
        held = result.groups == label
        rows.append(
            {
                "setting_hz": float(label),
                "n": int(held.sum()),
                "residual_m": float(np.mean(result.residuals_m[held])),
                "loo_residual_m": float(np.mean(result.loo_residuals_m[held])),
            }
        )
    return rows


def as_text(session: Session, result) -> str:
    from spinrig.host.base.digits import with_uncertainty
    from spinrig.host.base.text import table
    from spinrig.sim.params import PARAMETERS

    names = list(result.names)
    width = max(len(n) for n in names)
    lines = [
        f"calibrate {session.name}: {result.n_points} shots at {result.n_groups} settings, model {result.model}, "
        f"aero {result.aero}, base profile {result.base_profile}",
        "",
    ]
    for name in names:
        value = with_uncertainty(result.values[name], result.standard_errors[name], PARAMETERS[name].unit)
        lines.append(f"  {name:<{width}}  {value}")
    if len(names) > 1:
        lines += ["", "  correlation"]
        lines += [
            f"  {a:<{width}}  " + "  ".join(f"{c:+.3f}" for c in row) for a, row in zip(names, result.correlation)
        ]
    cells = [
        [
            fixed(r["setting_hz"], 2),
            r["n"],
            fixed(r["residual_m"], 3, sign=True),
            fixed(r["loo_residual_m"], 3, sign=True),
        ]
        for r in per_setting(result)
    ]
    lines += [
        "",
        table(cells, ["set Hz", "n", "resid m", "left-out resid m"], align=[">"] * 4),
        "",
        f"RMS {fixed(result.rms_m, 3)} m over {result.n_points} shots; leave-one-setting-out RMS "
        f"{fixed(result.loo_rms_m, 3)} m per shot, {fixed(result.loo_setting_rms_m, 3)} m over setting means",
    ]
    return "\n".join(lines)
