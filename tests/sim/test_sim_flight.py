"""Flight and whole predictions: closed forms, a converged reference, symmetry, continuity in spin."""

import math
import zlib

import numpy as np
import pytest

from spinrig import sim
from spinrig.sim import reference
from spinrig.sim.aero import AERO, acceleration_function, drag_constant, drag_lift
from spinrig.sim.params import DEFAULTS

VACUUM = dict(profile="physics", rho=0.0)


def test_vacuum_first_contact_matches_the_closed_form():
    r = sim.predict(0, **VACUUM)
    x1 = 5.0 * math.sqrt(2 * (1.0 - 0.0325) / 9.81)
    assert r.first_bounce_m == pytest.approx(2.22063, abs=1e-5)
    assert abs(r.first_bounce_m - x1) < 1e-9


@pytest.mark.parametrize("angle, speed, height", [(0, 5, 1.0), (30, 4, 0.6), (-20, 12, 2.5)])
def test_vacuum_launch_at_an_angle_matches_the_ballistic_formula(angle, speed, height):
    r = sim.predict(3, angle_deg=angle, speed=speed, height=height, **VACUUM)
    vx, vy = speed * math.cos(math.radians(angle)), speed * math.sin(math.radians(angle))
    t = (vy + math.sqrt(vy * vy + 2 * 9.81 * (height - 0.0325))) / 9.81
    assert abs(r.first_bounce_m - vx * t) < 1e-9
    assert abs(r.flight_times_s[0] - t) < 1e-12


@pytest.mark.parametrize(
    "model, vx2, x2", [("roll", 3.000, 3.8301), ("grip", 3.000, 3.8301), ("slide", 0.4039, 2.4373)]
)
def test_vacuum_second_contact_follows_from_the_bounce_velocities(model, vx2, x2):
    r = sim.predict(0, model=model, **VACUUM)
    v = r.bounce_velocity
    assert v.vx_out == pytest.approx(vx2, abs=1e-4)
    assert v.vy_out == pytest.approx(2.6316, abs=1e-4)
    assert abs(r.distance_m - (r.first_bounce_m + 2 * v.vy_out * v.vx_out / 9.81)) < 1e-9
    assert r.distance_m == pytest.approx(x2, abs=1e-4)


JITTER = dict(
    mass=(0.05, 0.065),
    radius=(0.03, 0.035),
    rho=(0.9, 1.3),
    height=(0.5, 2.0),
    speed=(2.0, 15.0),
    angle_deg=(-10.0, 20.0),
    launch_vy_per_hz=(-0.1, 0.1),
    launch_vy_per_hz2=(-0.006, 0.006),
    e_y=(0.4, 0.9),
    mu=(0.1, 1.0),
    e_x=(0.0, 1.0),
    k=(0.4, 0.8),
    contact_time=(0.0, 0.01),
)


@pytest.mark.parametrize("model", ["slide", "roll", "grip"])
@pytest.mark.parametrize("aero", ["stepanek", "cross"])
def test_agrees_with_a_converged_reference_over_spins_and_jittered_parameters(model, aero, show):
    rng = np.random.default_rng(zlib.crc32(f"{model}/{aero}".encode()))  # hash() differs per process
    n = 48
    spins = np.linspace(-16, 16, n) + rng.uniform(-0.3, 0.3, n)
    jitter = {k: rng.uniform(a, b, n) for k, (a, b) in JITTER.items()}
    batch = sim.predict_many(spins, model=model, aero=aero, profile="physics", **jitter)
    worst = 0.0
    for i in range(n):
        p = {**DEFAULTS, **{k: float(v[i]) for k, v in jitter.items()}}
        x1, x2 = reference.distance(float(spins[i]), p, model, aero)
        single = sim.predict(float(spins[i]), model=model, aero=aero, profile="physics", **p)
        worst = max(
            worst,
            abs(batch.distance_m[i] - x2),
            abs(single.distance_m - x2),
            abs(batch.first_bounce_m[i] - x1),
            abs(single.first_bounce_m - x1),
        )
    show(f"sim accuracy vs DOP853 reference, {model}/{aero}, {n} jittered cases: max |error| {worst:.1e} m")
    assert worst <= 1e-6


def test_default_spin_grid_agrees_with_the_reference_to_1e_7():
    for spin in np.linspace(-16, 16, 33):
        for model in ("slide", "roll"):
            x1, x2 = reference.distance(float(spin), DEFAULTS, model)
            assert abs(sim.predict(spin, model=model, profile="physics").distance_m - x2) < 1e-7


def test_contact_is_located_on_the_ground_not_at_the_first_step_below():
    r = sim.predict(-7, trajectory=True)
    path = r.trajectory
    radius = r.params["radius"]
    assert path.y[path.bounce_index] == radius and path.y[-1] == radius
    assert path.x[path.bounce_index] == r.first_bounce_m and path.x[-1] == r.distance_m
    assert min(path.y) >= radius - 1e-12


def test_scalar_and_vector_paths_agree_to_the_integration_accuracy():
    spins = np.linspace(-16, 16, 41)
    batch = sim.predict_many(spins)  # lanes share the step count of the longest flight
    small = sim.predict_many(spins[:8])  # a small batch runs as a loop over floats
    for i, spin in enumerate(spins):
        one = sim.predict(spin)
        assert abs(one.distance_m - batch.distance_m[i]) < 5e-8
        assert abs(one.first_bounce_m - batch.first_bounce_m[i]) < 5e-8
        assert abs(one.spin_after_bounce_hz - batch.spin_after_bounce_hz[i]) < 1e-6
        if i < 8:
            assert one.distance_m == small.distance_m[i]


def test_predict_many_broadcasts_spins_against_parameter_arrays():
    batch = sim.predict_many([[-10.0], [10.0]], mu=np.array([0.3, 0.4, 0.5]))
    assert batch.distance_m.shape == (2, 3)
    assert batch.distance_m[0, 1] == pytest.approx(sim.predict(-10, mu=0.4).distance_m, abs=1e-10)
    assert np.all(np.diff(batch.distance_m, axis=1) < 0)  # more friction, shorter second flight


def test_zero_spin_takes_the_coefficient_limits_without_dividing_by_zero():
    for co in AERO.values():
        cd, cl = drag_lift(0.0, co)
        assert (cd, cl) == (co.cd0, 0.0)
        near = drag_lift(1e-12, co)
        assert near[0] == pytest.approx(co.cd0, abs=1e-9) and abs(near[1]) < 1e-11


@pytest.mark.parametrize("s", [0.01, 0.1, 0.3, 0.8, 2.0])
def test_rewritten_coefficients_equal_the_published_forms(s):
    for co in AERO.values():
        cd, cl = drag_lift(-s, co)
        assert cd == pytest.approx(co.cd0 + 1 / (co.cd_a + co.cd_b * s**-2.5) ** 0.4, rel=1e-13)
        assert -cl == pytest.approx(1 / (co.cl_a + co.cl_b / s), rel=1e-13)  # backspin: signed lift < 0


def test_magnus_force_is_antisymmetric_in_spin_and_perpendicular_to_the_velocity():
    c = drag_constant(1.146, 0.0325, 0.057)
    vx, vy = 4.0, -2.5
    v = math.hypot(vx, vy)
    back = acceleration_function(-1.5, c, 9.81, AERO["stepanek"])(vx, vy)
    top = acceleration_function(1.5, c, 9.81, AERO["stepanek"])(vx, vy)
    lift = ((back[0] - top[0]) / 2, (back[1] - top[1]) / 2)  # backspin lift = + half the difference
    drag = ((back[0] + top[0]) / 2, (back[1] + top[1]) / 2 + 9.81)
    assert abs(lift[0] * vx + lift[1] * vy) < 1e-12  # perpendicular to the motion
    assert lift[1] > 0  # backspin lifts a forward-moving ball
    cd, cl = drag_lift(1.5 / v, AERO["stepanek"])
    assert math.hypot(*lift) == pytest.approx(c * v * v * cl, rel=1e-12)
    assert abs(drag[0] * vy - drag[1] * vx) < 1e-12 and drag[0] < 0  # antiparallel to the motion
    assert math.hypot(*drag) == pytest.approx(c * v * v * cd, rel=1e-12)


def test_in_vacuum_the_first_flight_does_not_depend_on_spin():
    batch = sim.predict_many(np.linspace(-16, 16, 9), **VACUUM)
    assert np.ptp(batch.first_bounce_m) < 1e-12


def test_without_air_and_friction_spin_changes_nothing():
    batch = sim.predict_many(np.linspace(-16, 16, 9), mu=0.0, **VACUUM)
    assert np.ptp(batch.distance_m) < 1e-12


def test_backspin_flies_further_than_topspin_before_the_first_bounce():
    batch = sim.predict_many(np.linspace(-16, 16, 65), profile="physics")
    assert np.all(np.diff(batch.first_bounce_m) < 0)


@pytest.mark.parametrize("model", ["slide", "roll", "grip"])
@pytest.mark.parametrize("profile", ["physics", "rig"])
def test_physics_models_are_continuous_in_spin(model, profile):
    spins = np.linspace(-16, 16, 641)  # 0.05 Hz apart
    d = sim.predict_many(spins, model=model, profile=profile, e_x=0.3).distance_m
    assert np.all(np.isfinite(d))
    assert np.max(np.abs(np.diff(d))) < 0.005  # the essay's program jumps 3.6 m at 10 Hz


@pytest.mark.parametrize("profile", ["physics", "rig"])
def test_slide_is_smooth_in_spin_except_for_the_drag_formulas_kink_at_zero(profile):
    """C_D depends on |S| with a non-zero slope at S = 0, so d(spin) has a corner at 0 Hz only.
    (roll and grip also have corners where the law changes from sliding to gripping.)"""
    spins = np.linspace(-16, 16, 641)
    curvature = np.abs(np.diff(sim.predict_many(spins, profile=profile).distance_m, 2))
    at_zero = np.abs(spins[1:-1]) < 0.06
    assert np.max(curvature[~at_zero]) < 2e-5 < np.max(curvature[at_zero])


def test_rig_profile_distance_falls_steadily_from_backspin_to_topspin():
    d = sim.predict_many(np.linspace(-16, 16, 321)).distance_m
    assert np.all(np.diff(d) < 0)


@pytest.mark.parametrize("profile", ["physics", "rig"])
def test_after_a_slide_bounce_the_ball_has_topspin_for_every_spin_in_range(profile):
    batch = sim.predict_many(np.linspace(-16, 16, 65), model="slide", profile=profile)
    assert np.all(batch.spin_after_bounce_hz > 0)


def test_a_ball_that_does_not_come_down_is_a_clear_error():
    with pytest.raises(ValueError, match="does not come down"):
        sim.predict(-16, profile="physics", mass=0.01, radius=0.15, rho=2.0, speed=30.0)


def test_unknown_parameter_names_are_refused_with_the_valid_ones():
    with pytest.raises(ValueError, match=r"unknown parameter 'mue'; valid: mass, radius, .*contact_time"):
        sim.predict(0, mue=0.5)
    with pytest.raises(ValueError, match="out of range"):
        sim.predict(0, e_y=1.5)
    with pytest.raises(ValueError, match="unknown model"):
        sim.predict(0, model="bounce")
    with pytest.raises(ValueError, match="unknown aero"):
        sim.predict(0, aero="magnus")
