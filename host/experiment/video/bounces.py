"""Bounce points to a fraction of a frame: the flights before and after fitted together, meeting at the contact.

Near a bounce each flight is a smooth curve (gravity, drag and lift change little in a tenth of
a second), so the centre's forward and up coordinates are fitted with one quadratic on each
side that share their value at the contact time t_b (the bounce is instantaneous in position).
t_b is the time that fits best; the slopes either side are the velocities in and out. Frames
within a frame period of the contact are left out (their exposure may hold the contact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

WINDOW_S = 0.13  # each side of a bounce: long enough to average the noise, short for the model
EXCLUDE_PERIODS = 1.0  # frames this close (in frame periods) to the contact are left out
MIN_SIDE = 5  # frames each side a fit needs


@dataclass(frozen=True)
class BounceFit:
    t_s: float
    u_px: float
    v_px: float
    v_in: tuple  # (forward, up) px/s
    v_out: tuple
    u_unc_px: float  # standard uncertainty of the contact's forward position
    vx_unc: tuple  # standard uncertainties of the forward velocities in and out (px/s)
    coef: tuple  # (u coefficients, v coefficients) of the joint model, for pictures
    frames: np.ndarray


MAX_GAP_PERIODS = 3.0
# the least rise after a lowest point that makes it a bounce (the fall before it must be half a
# radius): a shallow 2nd bounce rises a few pixels at 540p; a track's noise (0.3-0.4 px a frame,
# less in a median of several) and a rolling ball's stay well below it
SHALLOW_RISE_PX = 1.5  # a longer gap in the track at a contact: the bounce is not measured


def candidates(t, v, radius_px, span=4):
    """Frame positions (indices into t) of the lowest points where the ball comes down and goes up again.

    A lowest point: no sample within span frame periods of it is lower, and the samples span to
    3 span periods away lie higher (their median, so one noisy frame at the contact cannot hide
    a bounce): by half a radius before it, by SHALLOW_RISE_PX (or half a radius) after it. Gaps in the track are allowed: `gap_periods`
    tells how long the ball was lost at each.
    """
    period = _period(t)
    found = []
    for j in range(len(v)):
        dt = t - t[j]
        near = np.abs(dt) <= span * period + 1e-9
        if v[j] != v[near].min():
            continue
        before = v[(dt < -span * period + 1e-9) & (dt >= -3 * span * period)]
        after = v[(dt > span * period - 1e-9) & (dt <= 3 * span * period)]
        if len(before) < 2 or len(after) < 2:
            continue
        rise = min(0.5 * radius_px, SHALLOW_RISE_PX)
        if np.median(before) - v[j] > 0.5 * radius_px and np.median(after) - v[j] > rise:
            if not found or t[j] - t[found[-1]] > 2 * span * period:
                found.append(j)
    return found


def landing(t, v, j):
    """When the ball, having risen from the contact at sample j, is back down near it (inf: not
    within WINDOW_S): after a shallow bounce the next comes soon, and no flight is fitted across it."""
    after = (t > t[j]) & (t < t[j] + WINDOW_S)
    if not after.any():
        return math.inf
    ts, vs = t[after], v[after]
    top = int(np.argmax(vs))
    rise = vs[top] - v[j]
    down = np.flatnonzero(vs[top:] < v[j] + 0.1 * rise)
    return float(ts[top + down[0]]) if rise > 0 and len(down) else math.inf


def gap_periods(t, j, span=4):
    """The longest run of frames missing from the track within span frame periods of sample j, in periods."""
    period = _period(t)
    near = t[np.abs(t - t[j]) <= span * period + 1e-9]
    steps = np.diff(np.r_[t[j] - span * period, near, t[j] + span * period]) if len(near) else [2 * span * period]
    return float(max(max(steps) / period - 1.0, 0.0))


def _period(t):
    return float(np.median(np.diff(t))) if len(t) > 1 else 1.0


def _design(tau):
    before, after = np.minimum(tau, 0.0), np.maximum(tau, 0.0)
    return np.stack([np.ones_like(tau), before, before**2, after, after**2], axis=1)


def _solve(t, u, v, tb):
    x = _design(t - tb)
    cu, ru, *_ = np.linalg.lstsq(x, u, rcond=None)
    cv, rv, *_ = np.linalg.lstsq(x, v, rcond=None)
    ssr = float(((x @ cu - u) ** 2).sum() + ((x @ cv - v) ** 2).sum())
    return cu, cv, ssr, x


def fit(t, u, v, j, lo_s, hi_s):
    """BounceFit around track position j, using only samples with lo_s < t < hi_s; None if too few."""
    period = _period(t)
    t_guess = t[j]
    for _ in range(2):
        near = (
            (np.abs(t - t_guess) > EXCLUDE_PERIODS * period)
            & (np.abs(t - t_guess) < WINDOW_S)
            & (t > lo_s)
            & (t < hi_s)
        )
        ts, us, vs = t[near], u[near], v[near]
        if (ts < t_guess).sum() < MIN_SIDE or (ts > t_guess).sum() < MIN_SIDE:
            return None
        best = minimize_scalar(
            lambda tb: _solve(ts, us, vs, tb)[2],
            bounds=(t_guess - 1.0 * period, t_guess + 1.0 * period),
            method="bounded",
            options={"xatol": 1e-7},
        )
        t_guess = float(best.x)
    cu, cv, ssr, x = _solve(ts, us, vs, t_guess)
    dof = max(2 * len(ts) - 10, 1)
    cov = np.linalg.inv(x.T @ x) * (ssr / dof)
    sigma_value = math.sqrt(cov[0, 0])
    vy_in, vy_out = cv[1], cv[3]
    sigma_t = sigma_value / max(0.5 * (abs(vy_in) + abs(vy_out)), 1e-9)
    vx = 0.5 * (cu[1] + cu[3])
    u_unc = math.hypot(sigma_value, vx * sigma_t)
    return BounceFit(
        t_s=t_guess,
        u_px=float(cu[0]),
        v_px=float(cv[0]),
        v_in=(float(cu[1]), float(cv[1])),
        v_out=(float(cu[3]), float(cv[3])),
        u_unc_px=u_unc,
        vx_unc=(math.sqrt(cov[1, 1]), math.sqrt(cov[3, 3])),
        coef=(tuple(cu), tuple(cv)),
        frames=np.flatnonzero(near),
    )


def evaluate(coef, tb, t):
    """The joint model's (u, v) at times t, for drawing the fitted flights."""
    x = _design(np.asarray(t, float) - tb)
    return x @ np.asarray(coef[0]), x @ np.asarray(coef[1])
