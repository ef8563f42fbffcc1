"""Spin from the marker line's rotation, fitted over many frames (not counted).

The spin axis points at the camera, so the ball's texture turns rigidly in the picture: the
marker great circle (its plane holds the axis) shows as a dark line through the centre whose
angle grows at 2 pi spin. The line is picked out by a black-hat filter (dark and thin against
its surroundings), which ignores the ball's fixed, smooth shading; its angle is the principal
axis of the filtered image's second moments about the silhouette's centre. The angle is known
modulo pi and unwrapped about a line (the rate from the median turn between consecutive frames,
unambiguous below fps/4 Hz; each frame's angle taken within a quarter turn of the line, so one
bad frame cannot shift the rest by half a turn), and a straight line fitted to it gives the rate;
the fit's residuals give its uncertainty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spinrig.host.experiment.video.decode import cv2_module

MIN_ELONGATION = 0.45  # below this the dark texture is no line (no marker visible)
MIN_FRAMES = 8
COVERAGE = 2.0  # the reported uncertainty in standard errors (about 95 % for independent residuals)
# Motion blur widens the line along the flight, pulling its angle toward the direction of flight,
# which turns by some 45 degrees over a flight: a drift of up to ~0.01 Hz the residuals cannot show.
SYSTEMATIC_HZ = 0.01


@dataclass(frozen=True)
class SpinFit:
    hz: float | None
    unc_hz: float | None
    frames: np.ndarray  # frame indices used
    angles: np.ndarray  # unwrapped image angle (rad), the fitted line is slope * t + intercept
    t: np.ndarray
    slope: float | None
    intercept: float | None
    why: str | None = None  # the reason hz is None


def marker_angle(pixels, centre, radius_px):
    """(angle in rad modulo pi, image y down; elongation 0..1) of the dark line on the ball in a crop."""
    cv2 = cv2_module()
    gray = cv2.cvtColor(pixels, cv2.COLOR_BGR2GRAY).astype(np.float32)
    size = max(3, int(round(0.5 * radius_px)) | 1)
    hat = cv2.morphologyEx(gray, cv2.MORPH_BLACKHAT, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
    yy, xx = np.mgrid[0 : gray.shape[0], 0 : gray.shape[1]].astype(np.float32)
    dx, dy = xx - centre[0], yy - centre[1]
    dist = np.sqrt(dx * dx + dy * dy)
    inner = np.clip((0.78 * radius_px - dist) / (0.12 * radius_px), 0.0, 1.0)
    inside = hat[inner > 0]
    if inside.size < 10:
        return None, 0.0
    w = np.clip(hat - np.median(inside), 0.0, None) ** 2 * inner
    total = float(w.sum())
    if total <= 0:
        return None, 0.0
    m20, m02, m11 = float((w * dx * dx).sum()), float((w * dy * dy).sum()), float((w * dx * dy).sum())
    spread = math.hypot(m20 - m02, 2 * m11)
    return 0.5 * math.atan2(2 * m11, m20 - m02), spread / (m20 + m02) if m20 + m02 > 0 else 0.0


def _wrap(angle):
    """Into [-pi/2, pi/2): an angle known modulo pi, as near zero as it goes."""
    return (np.asarray(angle) + math.pi / 2) % math.pi - math.pi / 2


def _unwrap(t, raw):
    """Angles known modulo pi made continuous about the line they turn along."""
    dt = np.diff(t)
    consecutive = dt < 1.5 * dt.min()
    slope = float(np.median(_wrap(np.diff(raw)[consecutive]) / dt[consecutive]))
    intercept = 0.5 * float(np.angle(np.exp(2j * (raw - slope * t)).mean()))
    for _ in range(3):
        line = slope * t + intercept
        unwrapped = line + _wrap(raw - line)
        slope, intercept = np.polyfit(t, unwrapped, 1)
    return unwrapped


def fit_rate(frames, t, angles, elongations, forward_sign):
    """SpinFit from per-frame marker angles; forward_sign is +1 when the ball flies to the image's right."""
    keep = [i for i, e in enumerate(elongations) if e is not None and e >= MIN_ELONGATION and angles[i] is not None]
    if len(keep) < MIN_FRAMES:
        why = "no marker line visible on the ball" if len(frames) >= MIN_FRAMES else "too few frames of flight"
        return SpinFit(None, None, np.array([], int), np.array([]), np.array([]), None, None, why)
    f = np.asarray(frames)[keep]
    tt = np.asarray(t, float)[keep]
    a = _unwrap(tt, np.asarray([angles[i] for i in keep], float))
    use = np.ones(len(a), bool)
    for _ in range(3):  # drop frames whose angle the fit does not explain (a smeared or hidden line)
        slope, intercept = np.polyfit(tt[use], a[use], 1)
        resid = a - (slope * tt + intercept)
        scale = 1.4826 * np.median(np.abs(resid[use])) + 1e-6
        new = np.abs(resid) < 4.0 * scale
        if new.sum() < MIN_FRAMES or (new == use).all():
            break
        use = new
    tt, a, f = tt[use], a[use], f[use]
    slope, intercept = np.polyfit(tt, a, 1)
    resid = a - (slope * tt + intercept)
    n = len(a)
    sxx = float(((tt - tt.mean()) ** 2).sum())
    se = math.sqrt(float((resid**2).sum()) / max(n - 2, 1) / sxx) if sxx > 0 else float("inf")
    if n > 3:
        r = np.corrcoef(resid[:-1], resid[1:])[0, 1]
        if math.isfinite(r) and r > 0:
            se *= math.sqrt((1 + r) / (1 - min(r, 0.9)))
    hz = forward_sign * slope / (2 * math.pi)
    unc = math.hypot(COVERAGE * se / (2 * math.pi), SYSTEMATIC_HZ)
    return SpinFit(float(hz), float(unc), f, a, tt, float(slope), float(intercept))
