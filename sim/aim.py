"""aim(): the spins within a range (the rig's, else the essay's Table 1) that land the second bounce at a distance."""

import numpy as np

from spinrig.sim.model import predict, predict_many

GRID_HZ = 0.1  # scan step; the physics curves change by < 3 mm per step
JUMP_M = 0.05  # a change larger than this between scan points is a discontinuity (essay mode)
TOLERANCE_HZ = 1e-9
MISS_M = 1e-4  # a bisected spin farther than this from the target sat on a jump


class OutOfReach(ValueError):
    """No spin in range lands at the distance; the message gives the reachable range(s)."""

    def __init__(self, distance_m, ranges):
        self.distance_m = distance_m
        self.ranges = ranges
        spans = ", ".join(f"{low:.3f}..{high:.3f}" for low, high in ranges)
        word = "range is" if len(ranges) == 1 else "ranges are"
        super().__init__(f"{distance_m:.3f} m is unreachable; reachable {word} {spans} m")


def aim(distance_m, *, limit_hz=None, **options):
    """Every spin (Hz, ascending) whose predicted distance is `distance_m`, for predict()'s options.

    Scans -limit_hz..limit_hz (the caller's spin range, e.g. the rig's; by default the range of
    the essay's Table 1, over which its program was run), then bisects each sign change of distance - target to 1e-9 Hz. A sign
    change across a jump of the model (the essay's 10 Hz artifact) is not a solution; the essay
    program's own result is a staircase of steps of v_x h ~ 5e-5 m, so a solution may miss the
    target by up to MISS_M.
    """
    target = float(distance_m)
    limit = table1_limit_hz() if limit_hz is None else float(limit_hz)
    spins = np.linspace(-limit, limit, int(round(2 * limit / GRID_HZ)) + 1)
    miss = predict_many(spins, **options).distance_m - target

    def off(spin):
        return predict(spin, **options).distance_m - target

    found = []
    for end in (0, -1):  # a target at either end of the range
        if abs(miss[end]) < MISS_M and abs(off(spins[end])) < MISS_M:
            found.append(float(spins[end]))
    for i in np.nonzero((miss[:-1] < 0) != (miss[1:] < 0))[0]:
        if abs(miss[i + 1] - miss[i]) > JUMP_M:
            continue
        spin = _bisect(off, spins[i], spins[i + 1], miss[i])
        if abs(off(spin)) < MISS_M and all(abs(spin - other) > 1e-6 for other in found):
            found.append(spin)
    if not found:
        raise OutOfReach(target, _ranges(miss + target))
    return sorted(found)


def table1_limit_hz():
    """The largest spin of the essay's Table 1 (its program's output over the rig's range)."""
    from spinrig.sim.datasets import essay_table1

    return max(abs(row.spin_hz) for row in essay_table1())


def _bisect(f, low, high, f_low):
    """Bisection, not scipy.optimize.brentq: importing scipy.optimize costs `rig aim` ~0.3 s, more
    than the ~27 float predictions (~2 ms) this takes; and the essay's curve is a staircase."""
    while high - low > TOLERANCE_HZ:
        middle = 0.5 * (low + high)
        f_middle = f(middle)
        if (f_middle < 0) == (f_low < 0):
            low, f_low = middle, f_middle
        else:
            high = middle
    return float(0.5 * (low + high))


def _ranges(distances):
    """[(min, max)] of each continuous stretch of the scanned curve."""
    cuts = np.nonzero(np.abs(np.diff(distances)) > JUMP_M)[0] + 1
    return [(float(part.min()), float(part.max())) for part in np.split(distances, cuts)]
