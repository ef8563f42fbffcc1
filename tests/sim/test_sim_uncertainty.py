"""Uncertainty (minmax corners, Monte Carlo) and aim (the inverse problem)."""

import subprocess
import sys

import numpy as np
import pytest

from spinrig import sim
from spinrig.sim import essay


def test_minmax_brackets_the_nominal_and_uses_every_corner():
    u = sim.uncertainty(-10, method="minmax", profile="physics")
    assert u.min_m < u.nominal_m < u.max_m
    assert u.n == 2 ** len(u.varied) + 1
    d = [
        sim.predict(
            -10, profile="physics", **{name: sim.PARAMETERS[name].default + sign * pm for name, pm in u.varied.items()}
        ).distance_m
        for sign in (-1, 1)
    ]
    assert u.min_m <= min(d) and max(d) <= u.max_m


def test_minmax_in_essay_mode_is_the_programs_recipe():
    u = sim.uncertainty(4, method="minmax", model="essay")
    _, low, high, half = essay.table1_row(4)
    assert (u.min_m, u.max_m) == (low, high) and u.half_range_m == pytest.approx(half)


def test_monte_carlo_matches_linear_error_propagation():
    """std of the MC sample ~ sqrt(J C J^T) with finite-difference sensitivities J."""
    u = sim.uncertainty(6, method="mc", n=4000, seed=7)
    rig = sim.load_profile("rig")
    spread = rig.plus_minus()
    names = list(spread)
    base = rig.values()
    sens = np.array(
        [
            (
                sim.predict(6, **{k: base[k] + 1e-3 * spread[k]}).distance_m
                - sim.predict(6, **{k: base[k] - 1e-3 * spread[k]}).distance_m
            )
            / (2e-3)
            for k in names
        ]
    )
    corr = np.eye(len(names))
    fitted = [names.index(k) for k in rig.correlation["names"]]
    corr[np.ix_(fitted, fitted)] = rig.correlation["matrix"]
    linear = float(np.sqrt(sens @ corr @ sens))
    assert u.std_m == pytest.approx(linear, rel=0.08)
    assert abs(u.mean_m - u.nominal_m) < 4 * u.std_m / np.sqrt(u.n) + 1e-3
    assert u.ci95_m[0] < u.mean_m < u.ci95_m[1]
    assert u.ci95_m[1] - u.ci95_m[0] == pytest.approx(2 * 1.96 * u.std_m, rel=0.1)


def test_monte_carlo_is_repeatable_with_a_seed():
    a = sim.uncertainty(0, method="mc", n=200, seed=1)
    b = sim.uncertainty(0, method="mc", n=200, seed=1)
    c = sim.uncertainty(0, method="mc", n=200, seed=2)
    assert a == b and a.mean_m != c.mean_m


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="unknown uncertainty method 'exact'; valid: minmax, mc"):
        sim.uncertainty(0, method="exact")


@pytest.mark.parametrize("spin", [-15.3, -4.0, 0.0, 7.7, 16.0])
def test_aim_inverts_predict(spin):
    target = sim.predict(spin).distance_m
    found = sim.aim(target)
    assert found == [pytest.approx(spin, abs=1e-6)]
    assert abs(sim.predict(found[0]).distance_m - target) < 1e-6


def test_aim_returns_every_spin_when_several_land_there():
    """The essay's program peaks near -2 Hz: a distance just below the peak is reached twice.
    (Its result steps by v_x h ~ 5e-5 m as the number of program steps changes.)"""
    found = sim.aim(3.2615, model="essay")
    assert len(found) == 2 and found[0] < -2 < found[1] < 0
    for spin in found:
        assert abs(sim.predict(spin, model="essay").distance_m - 3.2615) < 1e-4


def test_aim_does_not_take_a_jump_for_a_solution():
    with pytest.raises(
        sim.OutOfReach,
        match=r"4.500 m is unreachable; reachable ranges are 3\.\d+\.\.3\.262, "
        r"5\.609\.\.6\.\d+ m",
    ):
        sim.aim(4.5, model="essay")


def test_unreachable_distance_gives_the_reachable_range():
    with pytest.raises(sim.OutOfReach) as err:
        sim.aim(2.0)
    batch = sim.predict_many(np.linspace(-16, 16, 321))
    assert str(err.value) == (
        f"2.000 m is unreachable; reachable range is {batch.distance_m.min():.3f}..{batch.distance_m.max():.3f} m"
    )


def test_the_functions_stay_reachable_after_their_error_and_result_classes():
    """sim.aim / sim.uncertainty share their module's name; a fresh process shows the import order is harmless."""
    code = (
        "from spinrig import sim; sim.OutOfReach; sim.Uncertainty; "
        "print(sim.aim(3.3) == sorted(sim.aim(3.3)), sim.uncertainty(0).method)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["True", "minmax"], out.stderr
