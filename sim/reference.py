"""A converged reference for validating the fast models: the same physics, written independently.

Straight from the physics notes (sim/PHYSICS.md) and sharing no code with the fast path: the published coefficient
formulas, if/else bounce laws, scipy's DOP853 at rtol = atol = 1e-12 with event location for the
ground. ~2 ms per prediction; used by tests/sim and `make bench-sim`, never by predict().
"""

import math

from spinrig.sim.aero import DEFAULT_AERO  # a name only: the coefficients below are written out again

COEFFICIENTS = {"stepanek": (0.508, 22.503, 4.196, 2.022, 0.981), "cross": (0.55, 22.5, 4.2, 2.0, 1.0)}


def coefficients(spin_ratio, aero):
    cd0, a, b, la, lb = COEFFICIENTS[aero]
    if spin_ratio == 0:
        return cd0, 0.0
    return cd0 + 1.0 / (a + b / spin_ratio**2.5) ** 0.4, 1.0 / (la + lb / spin_ratio)


def flight(x, y, vx, vy, omega, p, aero):
    """Integrate to the first return of the centre to y = radius; (x, vx, vy, t) there."""
    area = math.pi * p["radius"] ** 2
    c = p["rho"] * area / (2 * p["mass"])
    sigma = 1.0 if omega < 0 else -1.0  # +1 backspin: lift up when moving forward

    def rhs(t, z):
        _, _, u, w = z
        v = math.hypot(u, w)
        cd, cl = coefficients(p["radius"] * abs(omega) / v, aero)
        return [u, w, -c * v * (cd * u + sigma * cl * w), c * v * (sigma * cl * u - cd * w) - p["g"]]

    def ground(t, z):  # falling through y = radius (the second flight starts there, rising)
        return z[1] - p["radius"]

    ground.terminal, ground.direction = True, -1
    from scipy.integrate import solve_ivp

    sol = solve_ivp(rhs, (0.0, 20.0), [x, y, vx, vy], method="DOP853", rtol=1e-12, atol=1e-12, events=ground)
    z = sol.y_events[0][0]
    return float(z[0]), float(z[2]), float(z[3]), float(sol.t_events[0][0])


def bounce(vx1, vy1, omega1, p, model):
    R, k, mu = p["radius"], p["k"], p["mu"]
    jn = (1 + p["e_y"]) * abs(vy1) + p["g"] * p["contact_time"]
    jf = mu * jn
    vy2 = p["e_y"] * abs(vy1)
    u1 = vx1 - R * omega1
    s = (u1 > 0) - (u1 < 0)
    slide = (vx1 - s * jf, omega1 + s * jf / (k * R))
    if model == "slide":
        return slide[0], vy2, slide[1]
    e_x = p["e_x"] if model == "grip" else 0.0
    if abs(u1) > jf * (1 + 1 / k) / (1 + e_x):
        return slide[0], vy2, slide[1]
    vx2 = ((1 - k * e_x) * vx1 + k * (1 + e_x) * R * omega1) / (1 + k)
    omega2 = ((1 + e_x) * vx1 + (k - e_x) * R * omega1) / (1 + k) / R
    return vx2, vy2, omega2


def distance(spin_hz, p, model="slide", aero=DEFAULT_AERO):
    """(first contact x, second contact x) for the parameter dict p (every name given)."""
    spin_hz, p = float(spin_hz), {k: float(v) for k, v in p.items()}
    omega = 2 * math.pi * spin_hz
    angle = math.radians(p["angle_deg"])
    vx0 = p["speed"] * math.cos(angle)
    kick = p["launch_vy_per_hz"] * spin_hz + p["launch_vy_per_hz2"] * spin_hz * abs(spin_hz)
    vy0 = p["speed"] * math.sin(angle) - kick
    x1, vx1, vy1, _ = flight(0.0, p["height"], vx0, vy0, omega, p, aero)
    vx2, vy2, omega2 = bounce(vx1, vy1, omega, p, model)
    x2, _, _, _ = flight(x1, p["radius"], vx2, vy2, omega2, p, aero)
    return x1, x2
