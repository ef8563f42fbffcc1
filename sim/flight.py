"""One flight from launch or bounce to the next ground contact: fixed-step Dormand-Prince + an exact end.

The flight is smooth (drag and Magnus vary slowly), so a 5th-order Runge-Kutta (Dormand-Prince)
with a fixed number of steps over the estimated flight time is accurate to ~1e-9 m with 4-5 steps
(MODEL.md shows the convergence; classical RK4 needs ~13 for 1e-8). The contact is then located
exactly: a time step to where constant acceleration would reach the ground, then one RK4 step
with the height as the independent variable (Henon 1982, Physica D 5, 412: "On the numerical
computation of Poincare maps") lands on y = ground to rounding error instead of "the first step
below".

Plain arithmetic throughout: the same code runs on floats (one prediction, ~50 us) and on numpy
arrays (one lane per spin/parameter set; lanes share the step count of the longest flight).
"""

import math

from spinrig.sim.aero import acceleration_function
from spinrig.sim.lanes import all_of, any_of, at_least, largest, select

STEPS = 4  # Dormand-Prince steps per flight at least; the error falls as steps^-5
MAX_STEP_S = 0.12  # at most this long (gravity and lift bend the path)
DRAG_PER_STEP = 0.02  # at most this c * speed * h per step (the drag's relative change)
APEX_STEP = 0.7  # near a slow apex the speed |v| ~ |v_x| turns sharply: h <= APEX_STEP |v_x| / g
MAX_STEPS = 400
MAX_PASSES = 4  # flights whose time estimate was off by more than a step are flown again


# Dormand & Prince (1980), "A family of embedded Runge-Kutta formulae", J. Comput. Appl. Math. 6,
# 19: the 5th-order weights (the embedded 4th-order error estimate is not needed at fixed steps).
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84


def _time_step(t, x, y, vx, vy, h, accel):
    """One Dormand-Prince step in time of d(x, y, vx, vy)/dt = (vx, vy, ax, ay). The acceleration
    depends on velocity only, so the stages are velocities and x, y take their weighted sum."""
    a1x, a1y = accel(vx, vy)
    u2, v2 = vx + h * _A21 * a1x, vy + h * _A21 * a1y
    a2x, a2y = accel(u2, v2)
    u3, v3 = vx + h * (_A31 * a1x + _A32 * a2x), vy + h * (_A31 * a1y + _A32 * a2y)
    a3x, a3y = accel(u3, v3)
    u4 = vx + h * (_A41 * a1x + _A42 * a2x + _A43 * a3x)
    v4 = vy + h * (_A41 * a1y + _A42 * a2y + _A43 * a3y)
    a4x, a4y = accel(u4, v4)
    u5 = vx + h * (_A51 * a1x + _A52 * a2x + _A53 * a3x + _A54 * a4x)
    v5 = vy + h * (_A51 * a1y + _A52 * a2y + _A53 * a3y + _A54 * a4y)
    a5x, a5y = accel(u5, v5)
    u6 = vx + h * (_A61 * a1x + _A62 * a2x + _A63 * a3x + _A64 * a4x + _A65 * a5x)
    v6 = vy + h * (_A61 * a1y + _A62 * a2y + _A63 * a3y + _A64 * a4y + _A65 * a5y)
    a6x, a6y = accel(u6, v6)
    return (
        t + h,
        x + h * (_B1 * vx + _B3 * u3 + _B4 * u4 + _B5 * u5 + _B6 * u6),
        y + h * (_B1 * vy + _B3 * v3 + _B4 * v4 + _B5 * v5 + _B6 * v6),
        vx + h * (_B1 * a1x + _B3 * a3x + _B4 * a4x + _B5 * a5x + _B6 * a6x),
        vy + h * (_B1 * a1y + _B3 * a3y + _B4 * a4y + _B5 * a5y + _B6 * a6y),
    )


def _height_step(t, x, y, vx, vy, dy, accel):
    """RK4 in height (Henon): d(t, x, vx, vy)/dy = (1, vx, ax, ay) / vy, ending exactly at y + dy.
    Only ever a short step (the rest after _time_step to the estimated contact)."""
    half = 0.5 * dy
    a1x, a1y = accel(vx, vy)
    w1 = 1.0 / vy
    u2, v2 = vx + half * a1x * w1, vy + half * a1y * w1
    a2x, a2y = accel(u2, v2)
    w2 = 1.0 / v2
    u3, v3 = vx + half * a2x * w2, vy + half * a2y * w2
    a3x, a3y = accel(u3, v3)
    w3 = 1.0 / v3
    u4, v4 = vx + dy * a3x * w3, vy + dy * a3y * w3
    a4x, a4y = accel(u4, v4)
    w4 = 1.0 / v4
    s = dy / 6.0
    return (
        t + s * (w1 + 2.0 * (w2 + w3) + w4),
        x + s * (vx * w1 + 2.0 * (u2 * w2 + u3 * w3) + u4 * w4),
        y + dy,
        vx + s * (a1x * w1 + 2.0 * (a2x * w2 + a3x * w3) + a4x * w4),
        vy + s * (a1y * w1 + 2.0 * (a2y * w2 + a3y * w3) + a4y * w4),
    )


def _time_estimate(y, vy, ay, ground):
    """Time to fall from y to ground under the constant acceleration ay < 0; NaN if it never does."""
    down = -ay
    if isinstance(down, float):
        square = vy * vy + 2.0 * down * (y - ground)
        return (vy + math.sqrt(square)) / down if down > 0.0 and square >= 0.0 else math.nan
    import numpy as np

    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(down > 0.0, (vy + np.sqrt(vy * vy + 2.0 * down * (y - ground))) / down, np.nan)


def _step_count(duration, vx, vy, c, g, least):
    """Steps for a flight of `duration`: at least `least`, then the limits above (for all lanes)."""
    longest = largest(duration)
    if math.isnan(longest):  # a ball that never comes down
        return least
    apex = select(vy > 0.0, duration * g / (APEX_STEP * at_least(abs(vx), 1e-6)), 0.0)
    return min(
        MAX_STEPS,
        max(
            least,
            math.ceil(largest(c * (vx * vx + vy * vy) ** 0.5 * duration) / DRAG_PER_STEP),
            math.ceil(longest / MAX_STEP_S),
            math.ceil(largest(apex)),
        ),
    )


def fly(x, y, vx, vy, r_omega, c, g, co, ground, steps=STEPS, nodes=None):
    """Integrate from (x, y, vx, vy) until the centre is back at height `ground`.

    r_omega = R omega (constant in flight), c = rho A / (2 m), co = aero.Coefficients.
    Returns (x, vx, vy, t) at contact; `nodes`, a list, collects (t, x, y, vx, vy) at every
    step (for drawing). The flight time is first estimated from the launch acceleration; a lane
    whose last steps had to span more than a time step is flown again with the time it found
    (long, steep, high-drag flights need this). A ball that never comes down gives NaN.
    """
    accel = acceleration_function(r_omega, c, g, co)
    duration = _time_estimate(y, vy, accel(vx, vy)[1], ground)
    for _ in range(MAX_PASSES):
        if nodes is not None:
            nodes.clear()
        n = _step_count(duration, vx, vy, c, g, steps)
        h = duration / n
        state = (0.0 * h, x, y, vx, vy)
        if nodes is None:
            for _ in range(n):
                state = _time_step(*state, h, accel)
        else:
            nodes.append(state)
            for _ in range(n):
                state = _time_step(*state, h, accel)
                nodes.append(state)
        # the last steps: in time to where constant acceleration would meet the ground, then in
        # height for the small rest (in height, gravity's change of 1/vy limits RK4's accuracy)
        to_ground = _time_estimate(state[2], state[4], accel(state[3], state[4])[1], ground)
        state = _time_step(*state, to_ground, accel)
        t, x_end, _, vx_end, vy_end = _height_step(*state, ground - state[2], accel)
        off = abs(to_ground) > h
        if not any_of(off):
            break
        duration = select(off, t, duration)
    if nodes is not None:
        nodes.append((t, x_end, ground, vx_end, vy_end))
    falling = vy_end < 0.0
    if not all_of(falling):
        nan = float("nan")
        return tuple(select(falling, value, nan) for value in (x_end, vx_end, vy_end, t))
    return x_end, vx_end, vy_end, t


def sample(nodes, points_per_step=16):
    """Dense (x, y) along a flight from its step nodes: cubic Hermite in t with (vx, vy) slopes."""
    xs, ys = [nodes[0][1]], [nodes[0][2]]
    for (t0, x0, y0, u0, v0), (t1, x1, y1, u1, v1) in zip(nodes, nodes[1:]):
        dt = t1 - t0
        for i in range(1, points_per_step + 1):
            s = i / points_per_step
            h00, h10, h01, h11 = (2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2)
            xs.append(h00 * x0 + h10 * dt * u0 + h01 * x1 + h11 * dt * u1)
            ys.append(h00 * y0 + h10 * dt * v0 + h01 * y1 + h11 * dt * v1)
    return xs, ys
