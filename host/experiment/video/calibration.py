"""Pixels to metres: the scale and the court's horizontal axis from a ruler, a given scale, or the ball itself."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spinrig.host.base.errors import BadInput

CLICK_PX = 0.5  # how well a person places a point on a ruler mark in a still frame (1 sigma)
SILHOUETTE_RADIUS_PX = 0.3  # how well the silhouette's area gives the ball's radius (1 sigma)


@dataclass(frozen=True)
class Calibration:
    """Scale (px/m), the forward and up unit vectors in the image (y down), and how it was found."""

    px_per_m: float
    forward: tuple
    up: tuple
    method: str  # ruler | scale | ball
    rel_unc: float  # relative standard uncertainty of the scale

    def along(self, dx, dy):
        """(forward, up) components in pixels of an image displacement."""
        f, u = self.forward, self.up
        dx, dy = np.asarray(dx, float), np.asarray(dy, float)
        return dx * f[0] + dy * f[1], dx * u[0] + dy * u[1]

    def toward(self, flight_dx):
        """The same calibration with `forward` pointing the way the ball flew (flight_dx: image x travel)."""
        if (flight_dx >= 0) == (self.forward[0] >= 0):
            return self
        f = (-self.forward[0], -self.forward[1])
        return Calibration(self.px_per_m, f, self.up, self.method, self.rel_unc)


def _level(px_per_m, method, rel_unc):
    return Calibration(px_per_m, (1.0, 0.0), (0.0, -1.0), method, rel_unc)


def from_ruler(points, length_m):
    """Two points on the ruler `length_m` apart: scale and the horizontal axis (a rolled camera)."""
    x1, y1, x2, y2 = (float(v) for v in points)
    if not all(math.isfinite(v) for v in (x1, y1, x2, y2)):
        raise BadInput("--ruler: give four finite pixel coordinates X1,Y1,X2,Y2")
    length_px = math.hypot(x2 - x1, y2 - y1)
    if length_px < 1.0:
        raise BadInput("--ruler: the two points are the same pixel (a ruler of zero length): pick two marks apart")
    if not (length_m > 0 and math.isfinite(length_m)):
        raise BadInput("--ruler-m: give the marks' distance in metres, more than 0 (e.g. 3.0)")
    fx, fy = (x2 - x1) / length_px, (y2 - y1) / length_px
    if abs(fy) > abs(fx):
        raise BadInput("--ruler: the points are more vertical than horizontal: pick two marks along the court")
    up = (fy, -fx) if fx > 0 else (-fy, fx)  # perpendicular, toward the top of the picture
    return Calibration(length_px / length_m, (fx, fy), up, "ruler", math.sqrt(2) * CLICK_PX / length_px)


def from_scale(px_per_m):
    if not (px_per_m > 0 and math.isfinite(px_per_m)):
        raise BadInput("--scale: give the pixels per metre, more than 0 (e.g. 435)")
    return _level(px_per_m, "scale", 0.0)


def from_ball(radius_px, radius_m, radius_unc_m):
    """The scale from the ball's silhouette and its known radius (much less certain than a ruler)."""
    rel = math.hypot(SILHOUETTE_RADIUS_PX / radius_px, radius_unc_m / radius_m)
    return _level(radius_px / radius_m, "ball", rel)
