"""Drag and Magnus acceleration of a spinning ball: the `stepanek` and `cross` coefficient sets.

Every function here is plain arithmetic, so it takes Python floats (fast single predictions) and
numpy arrays (vectorised sweeps) alike.
"""

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Coefficients:
    """C_D = cd0 + (cd_a + cd_b S^-2.5)^-0.4,  C_L = 1 / (cl_a + cl_b / S),  S = R|omega| / v."""

    name: str
    cd0: float
    cd_a: float
    cd_b: float
    cl_a: float
    cl_b: float
    source: str


DEFAULT_AERO = "stepanek"

AERO = {
    c.name: c
    for c in (
        # Stepanek, A. (1988) "The aerodynamics of tennis balls - the topspin lob", Am. J. Phys. 56, 138.
        # The essay prints 2.503 for 22.503 (a dropped digit).
        Coefficients("stepanek", 0.508, 22.503, 4.196, 2.022, 0.981, "Stepanek 1988, wind tunnel"),
        # The rounded form of Cross's trajectory notes, used by the essay's program.
        Coefficients("cross", 0.55, 22.5, 4.2, 2.0, 1.0, "Cross, Ball Trajectories (rounded)"),
    )
}


def coefficients(name):
    try:
        return AERO[name]
    except KeyError:
        raise ValueError(f"unknown aero {name!r}; valid: {', '.join(AERO)}") from None


def drag_lift(s, co):
    """(C_D, signed C_L) at the signed spin ratio s = R omega / v (omega > 0 topspin).

    Rewritten without division by S so that S = 0 gives the limits C_D = cd0, C_L = 0:
    (a + b S^-2.5)^-0.4 = S (a S^2.5 + b)^-0.4   and   1 / (a + b/S) = S / (a S + b).
    """
    a = abs(s)
    return co.cd0 + a * (co.cd_a * a**2.5 + co.cd_b) ** -0.4, s / (co.cl_a * a + co.cl_b)


def acceleration_function(r_omega, c, g, co):
    """accel(vx, vy) -> (a_x, a_y) in flight; r_omega = R omega (m/s, > 0 topspin), c = rho A / (2 m).

        a_x = -c v (C_D v_x + sigma C_L v_y),  a_y = c v (sigma C_L v_x - C_D v_y) - g,
    sigma = +1 for backspin: with the signed lift l = -sigma C_L both are one formula below.
    drag_lift() is inlined: this runs ~120 times per prediction.
    """
    cd0, cd_a, cd_b, cl_a, cl_b = co.cd0, co.cd_a, co.cd_b, co.cl_a, co.cl_b

    def accel(vx, vy):
        v = (vx * vx + vy * vy) ** 0.5
        s = r_omega / v
        a = abs(s)
        cd = cd0 + a * (cd_a * a**2.5 + cd_b) ** -0.4
        lift = s / (cl_a * a + cl_b)
        cv = c * v
        return -cv * (cd * vx - lift * vy), -cv * (lift * vx + cd * vy) - g

    return accel


def drag_constant(rho, radius, mass):
    """c = rho A / (2 m) with A = pi R^2: acceleration per (speed^2 * coefficient)."""
    return rho * math.pi * radius * radius / (2.0 * mass)
