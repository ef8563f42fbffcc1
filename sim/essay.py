"""`model="essay"`: the essay's Appendix 2 program as it actually computes, so Table 1 can be reproduced.

What the program does differently from the physics (sim/bounce.py, sim/flight.py):
  * omega1 = 2 pi |spin| > 0 for both senses; the sense is a separate top/back switch;
  * `cross` coefficients from speed = |v_x| + |v_y| (not the Euclidean norm), held for a whole
    step, and S = R omega1 / speed from the *launch* spin in both flights;
  * a step of h = 1e-5 s: positions by explicit Euler with the old velocities, then velocities by
    a "Runge-Kutta" whose stages shift the horizontal velocity by h/2 and h (a units slip);
  * the loop stops after the step that puts the centre at y <= 0 (not y = radius) and keeps the
    state before that step;
  * its bounce (below) and the choice of the second flight's equations by the sign of omega2,
    one of which has the typo C_L = 1 / (2 (speed / (R omega1))) = S / 2.

Why Table 1 jumps by 3.6 m at 10 Hz (3.168 m at 8 Hz, 6.787 m at 10 Hz): an artifact. For
topspin the program first slides, v_x' = v_x1 - mu D; once v_x' < R omega1 (from 10 Hz on) it
takes its "rolling" branch v_x2 = (v_x1 - k R omega1) / (1 - k) = 3 v_x1 - 2 R omega1, which is
not rolling at all: rolling conserves v_x + k R omega and gives (v_x1 + k R omega1) / (1 + k)
~ 3.6 m/s. At 10 Hz the program's formula gives v_x2 ~ 9.8 m/s, twice the incoming 4.6 m/s,
so the ball leaves the court faster than it arrived. The physics laws here have no such jump
(tests/sim check that distance is continuous in spin).

How it is made fast: 2 x ~45 000 program steps per spin would take 0.2 s in Python. The program
is a first-order one-step method z_{n+1} = z_n + h F(z_n) + h^2 G(z_n) + O(h^3), so by backward
error analysis (Hairer, Lubich & Wanner, Geometric Numerical Integration, ch. IX) its steps lie
on the solution of the modified equation  z' = F + h (G - DF.F / 2) + O(h^2)  (~1e-8 m here).
That smooth ODE is integrated by RK4 in steps of NODE_STEPS program steps, and the program's
exact stopping rule is applied to it: the stop time t* (y = 0) is found by a Henon step, and the
kept state is the one at the last whole program step before it, N = ceil(t*/h) - 1. Table 1 is
reproduced to the printed 0.001 m, and a literal transcription of the program to ~1e-6 m
(tests/sim/sim_essay_program.py).
"""

import math

from spinrig.sim import params as P
from spinrig.sim.aero import AERO, drag_constant, drag_lift

STEP = 1e-5  # the program's StepLength (s)
NODE_STEPS = 400  # program steps per RK4 step of the modified equation (4 ms)
_FD = 1e-4  # time offset (s) of the central difference for the derivative of a along a
CROSS = AERO["cross"]
USED = ("mass", "radius", "rho", "g", "height", "speed", "e_y", "mu", "k", "contact_time")

# Table 1's min/max recipe, from the program's comments: "insert maximum Mass and VerticalDistance,
# minimum CoefficientofRestitution, Radius and CoefficientofFriction" (its mass +-0.001 is its own).
EXTREMES = {
    "max": {"mass": 0.058, "height": 1.001, "e_y": 0.603, "radius": 0.0324, "mu": 0.624},
    "min": {"mass": 0.056, "height": 0.999, "e_y": 0.605, "radius": 0.0326, "mu": 0.684},
}


def _acceleration(u, w, law):
    """The program's (a_x, a_y) and its frozen partials -cV C_D, cV C_L for one equation set.

    law = (c, g, R omega1, lam, typo): lam = +1 backspin equations (3)-(4), -1 topspin (1)-(2).
    """
    c, g, r_omega1, lam, typo = law
    speed = abs(u) + abs(w)
    s = r_omega1 / speed
    cd, cl = drag_lift(s, CROSS)
    if typo:
        cl = 0.5 * s
    cv = c * speed
    return -cv * (cd * u + lam * cl * w), cv * (lam * cl * u - cd * w) - g, cv * cd, cv * cl


def _field(z, law):
    """The modified equation's right-hand side at z = (x, y, u, w).

    The program's step, expanded in h with the coefficients frozen at the step's start:
        x, y:  + h u, + h w                                   (G = 0)
        w:     + h a_y + h^2/2 (B_u + B_w a_y)                (RK4 on w, u shifted by h/2)
        u:     + h a_x + h^2 (A_w a_y + (A_u + A_w a_x)/2)    (uses the new w; w shifted by h/2 k)
    with A_u = B_w = -cV C_D, A_w = -lam cV C_L, B_u = lam cV C_L. The exact flow has h^2/2 dF/dt,
    so the field is F + h (G - dF/dt / 2), with da/dt = (Da) a by a central difference.
    """
    u, w = z[2], z[3]
    ax, ay, cvcd, cvcl = _acceleration(u, w, law)
    lam = law[3]
    g_u = -lam * cvcl * ay + 0.5 * (-cvcd - lam * cvcl * ax)
    g_w = 0.5 * (lam * cvcl - cvcd * ay)
    axp, ayp = _acceleration(u + _FD * ax, w + _FD * ay, law)[:2]
    axm, aym = _acceleration(u - _FD * ax, w - _FD * ay, law)[:2]
    dax, day = (axp - axm) / (2 * _FD), (ayp - aym) / (2 * _FD)
    h = STEP
    return (u - 0.5 * h * ax, w - 0.5 * h * ay, ax + h * (g_u - 0.5 * dax), ay + h * (g_w - 0.5 * day))


def _rk4(z, ds, law, by_height=False):
    """One RK4 step of the modified equation in time, or in height (Henon) when by_height."""

    def rates(state):
        f = _field(state, law)
        return tuple(v / f[1] for v in f) + (1.0 / f[1],) if by_height else f + (1.0,)

    z = tuple(z) + (0.0,)  # the last component is time
    k1 = rates(z)
    k2 = rates(tuple(a + 0.5 * ds * b for a, b in zip(z, k1)))
    k3 = rates(tuple(a + 0.5 * ds * b for a, b in zip(z, k2)))
    k4 = rates(tuple(a + ds * b for a, b in zip(z, k3)))
    out = tuple(a + ds / 6.0 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(z, k1, k2, k3, k4))
    return out[:4], out[4]


def _flight(z, law, path):
    """The program's loop `while y > 0`: returns (its last kept state, its number of steps)."""
    node = 0
    while True:
        nxt, _ = _rk4(z, NODE_STEPS * STEP, law)
        if nxt[1] <= 0.0:
            break
        z, node = nxt, node + NODE_STEPS
        path.append(z[:2])
    _, dt = _rk4(z, -z[1], law, by_height=True)  # t* - t_node, where y = 0
    stop = math.ceil((node * STEP + dt) / STEP) - 1  # the last step with y > 0
    kept, _ = _rk4(z, (stop - node) * STEP, law)
    path.append(kept[:2])
    return kept, stop


def _bounce(u1, w1, r_omega1, topspin, p):
    """The program's bounce, in its convention (omega > 0 always means "in the launch's sense")."""
    e, mu, k, radius = p["e_y"], p["mu"], p["k"], p["radius"]
    g_tau = p["g"] * p["contact_time"]
    vy2 = e * abs(w1)
    omega1 = r_omega1 / radius
    slid_u = u1 - mu * (e * (1 + e) * abs(w1) - g_tau)
    slid_omega = omega1 - (mu / (k * radius)) * e * (1 + e) * abs(w1) + g_tau

    def rolling(u):  # the essay's eqs. (8)-(9), with the new v_x in (9)
        u2 = (u - k * r_omega1) / (1 - k)
        return u2, radius * (u2 - k * r_omega1) / (1 - k)

    if topspin and u1 > r_omega1 and slid_u < r_omega1:
        return (rolling(u1)[0], vy2, rolling(u1)[1])
    if topspin and u1 < r_omega1:  # friction pushes forward (not reached up to 16 Hz)
        pushed_u = u1 + mu * (1 + e) * vy2 - g_tau
        pushed_omega = omega1 + (mu / (k * radius)) * (1 + e) * vy2 - g_tau
        return (rolling(u1)[0], vy2, rolling(u1)[1]) if pushed_u > r_omega1 else (pushed_u, vy2, pushed_omega)
    if topspin and u1 == r_omega1:  # already rolling: unchanged
        return u1, vy2, omega1
    return slid_u, vy2, slid_omega


def constants(**params):
    """The program's constants (= the physics defaults), with any of USED replaced."""
    values = P.resolve({}, params)
    return {name: values[name] for name in USED}


def predict(spin_hz, *, trajectory=False, **params):
    """The essay program's result at `spin_hz` (negative = backspin) as a sim Prediction.

    Only the program's inputs count (USED: mass, radius, rho, g, height, speed, e_y, mu, k,
    contact_time, on top of the essay's values); profiles, aero, angle_deg, e_x and the launch
    kicks launch_vy_per_hz(2) do not exist in the program and are ignored. At 0 Hz, where the program
    divides by zero, it gives the limit of vanishing spin (C_L = 0, C_D = 0.55, slide bounce).
    """
    from spinrig.sim.model import BounceVelocity, Prediction, Trajectory

    for name in params:
        P.require_name(name)
    p = constants(**{k: v for k, v in params.items() if k in USED})
    radius = p["radius"]
    c, g = drag_constant(p["rho"], radius, p["mass"]), p["g"]
    topspin = spin_hz >= 0
    r_omega1 = radius * 2 * math.pi * abs(spin_hz)
    path = [(0.0, p["height"])]
    kept1, n1 = _flight((0.0, p["height"], p["speed"], 0.0), (c, g, r_omega1, -1 if topspin else 1, False), path)
    x1, y1, u1, w1 = kept1
    u2, vy2, omega2 = _bounce(u1, w1, r_omega1, topspin, p)
    bounce_index = len(path) - 1
    turned = omega2 < 0  # the program's four loops after the bounce
    lam = (1 if turned else -1) if topspin else (-1 if turned else 1)
    kept2, n2 = _flight((x1, y1, u2, vy2), (c, g, r_omega1, lam, topspin and turned), path)
    sense = 1.0 if topspin else -1.0
    return Prediction(
        spin_hz=float(spin_hz),
        model="essay",
        aero="cross",
        profile="physics",
        params=p,
        distance_m=kept2[0],
        first_bounce_m=x1,
        flight_times_s=(n1 * STEP, n2 * STEP),
        bounce_velocity=BounceVelocity(u1, w1, u2, vy2),
        spin_after_bounce_hz=sense * omega2 / (2 * math.pi),
        trajectory=Trajectory(x=[q[0] for q in path], y=[q[1] for q in path], bounce_index=bounce_index)
        if trajectory
        else None,
    )


def table1_row(spin_hz, **params):
    """(theoretical, minimum, maximum, uncertainty) as in Table 1: the program at its nominal
    constants and at the EXTREMES recipe; uncertainty = (max - min) / 2."""
    nominal = predict(spin_hz, **params).distance_m
    low = predict(spin_hz, **{**params, **EXTREMES["min"]}).distance_m
    high = predict(spin_hz, **{**params, **EXTREMES["max"]}).distance_m
    return nominal, low, high, (high - low) / 2
