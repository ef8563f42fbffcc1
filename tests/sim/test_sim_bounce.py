"""The bounce laws: the identities of the physics notes, energy, continuity, the negative-slip branch."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spinrig import sim
from spinrig.sim.bounce import grip, impulses, roll, slide

BALL = dict(mu=0.654, e_y=0.604, k=2 / 3, g=9.81, contact_time=0.004)
LAWS = {"slide": slide, "roll": roll, "grip": grip}

velocity = st.floats(0.2, 15.0)
drop = st.floats(0.2, 10.0)
rim = st.floats(-10.0, 10.0)  # R omega (m/s), > 0 topspin
ball = st.fixed_dictionaries(
    dict(
        mu=st.floats(0.05, 1.5),
        e_y=st.floats(0.1, 1.0),
        k=st.floats(0.3, 1.0),
        g=st.just(9.81),
        contact_time=st.floats(0.0, 0.01),
    )
)


def energy(vx, vy, r_omega, k, horizontal_only=False):
    """Kinetic energy per unit mass; rotational = k (R omega)^2 / 2."""
    return 0.5 * vx * vx + 0.5 * k * r_omega * r_omega + (0.0 if horizontal_only else 0.5 * vy * vy)


@pytest.mark.parametrize("name", LAWS)
@given(vx=velocity, vy=drop, r_omega=rim)
def test_without_friction_only_the_vertical_velocity_changes(name, vx, vy, r_omega):
    vx2, vy2, r_omega2 = LAWS[name](vx, -vy, r_omega, **{**BALL, "mu": 0.0}, e_x=0.5)
    assert float(vx2) == pytest.approx(vx, abs=1e-12) and float(r_omega2) == pytest.approx(r_omega, abs=1e-12)
    assert vy2 == pytest.approx(0.604 * vy)


@given(vx=velocity, vy=drop, r_omega=rim, p=ball)
def test_roll_conserves_angular_momentum_about_the_contact_and_ends_rolling(vx, vy, r_omega, p):
    vx2, _, r_omega2 = roll(vx, -vy, r_omega, **p)
    assert vx2 + p["k"] * r_omega2 == pytest.approx(vx + p["k"] * r_omega, abs=1e-9)
    jf = impulses(-vy, p["mu"], p["e_y"], p["g"], p["contact_time"])[1]
    if abs(vx - r_omega) <= jf * (1 + 1 / p["k"]):
        assert vx2 - r_omega2 == pytest.approx(0.0, abs=1e-9)


@given(vx=velocity, vy=drop, r_omega=rim, p=ball, e_x=st.floats(0.0, 1.0))
def test_grip_leaves_with_the_slip_reversed_by_e_x(vx, vy, r_omega, p, e_x):
    vx2, _, r_omega2 = grip(vx, -vy, r_omega, **p, e_x=e_x)
    u1 = vx - r_omega
    jf = impulses(-vy, p["mu"], p["e_y"], p["g"], p["contact_time"])[1]
    if abs(u1) * (1 + e_x) <= jf * (1 + 1 / p["k"]):
        assert vx2 - r_omega2 == pytest.approx(-e_x * u1, abs=1e-9)
    assert vx2 + p["k"] * r_omega2 == pytest.approx(vx + p["k"] * r_omega, abs=1e-9)


@given(vx=velocity, vy=drop, r_omega=rim, p=ball, e_x=st.floats(0.0, 1.0))
def test_roll_and_grip_never_gain_kinetic_energy(vx, vy, r_omega, p, e_x):
    for law, extra in ((roll, {}), (grip, {"e_x": e_x})):
        vx2, vy2, r_omega2 = law(vx, -vy, r_omega, **p, **extra)
        before = energy(vx, -vy, r_omega, p["k"], horizontal_only=True)
        assert energy(vx2, vy2, r_omega2, p["k"], horizontal_only=True) <= before * (1 + 1e-12) + 1e-12
        assert energy(vx2, vy2, r_omega2, p["k"]) <= energy(vx, -vy, r_omega, p["k"]) * (1 + 1e-12) + 1e-12


@pytest.mark.parametrize("e_x", [0.0, 0.3, 1.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_change_of_law_at_the_sliding_threshold_is_continuous(e_x, sign):
    vy1 = -4.3
    jf = impulses(vy1, **{k: BALL[k] for k in ("mu", "e_y", "g", "contact_time")})[1]
    threshold = jf * (1 + 1 / BALL["k"]) / (1 + e_x)
    r_omega = 1.0
    below = grip(r_omega + sign * threshold * (1 - 1e-9), vy1, r_omega, **BALL, e_x=e_x)
    above = grip(r_omega + sign * threshold * (1 + 1e-9), vy1, r_omega, **BALL, e_x=e_x)
    assert np.allclose(below, above, atol=1e-7)
    slid = slide(r_omega + sign * threshold * (1 + 1e-9), vy1, r_omega, **BALL)
    assert np.allclose(above, slid, atol=1e-12)  # beyond the threshold: sliding throughout


def test_slide_with_positive_slip_slows_the_ball_and_adds_topspin():
    vx2, vy2, r_omega2 = slide(4.7, -4.3, 1.0, **BALL)
    jf = 0.654 * (1.604 * 4.3 + 9.81 * 0.004)
    assert vx2 == pytest.approx(4.7 - jf) and r_omega2 == pytest.approx(1.0 + jf / (2 / 3))
    assert vy2 == pytest.approx(0.604 * 4.3)


def test_slide_with_negative_slip_pushes_the_ball_forward_and_removes_topspin():
    """u1 = v_x - R omega < 0 (more topspin than rolling): friction points forward."""
    vx2, _, r_omega2 = slide(1.0, -4.3, 3.0, **BALL)
    jf = 0.654 * (1.604 * 4.3 + 9.81 * 0.004)
    assert vx2 == pytest.approx(1.0 + jf) and r_omega2 == pytest.approx(3.0 - jf / (2 / 3))


def test_negative_slip_in_a_whole_prediction():
    """A slow launch with strong topspin reaches the court with v_x < R omega."""
    r = sim.predict(16, model="slide", profile="physics", speed=1.5)
    radius = r.params["radius"]
    r_omega_in = radius * 2 * math.pi * 16
    assert r.bounce_velocity.vx_in < r_omega_in
    assert r.bounce_velocity.vx_out > r.bounce_velocity.vx_in
    assert r.spin_after_bounce_hz < 16


def test_slide_gains_energy_at_zero_spin_as_the_physics_notes_warn():
    """Friction acting for the whole contact reverses the slip: 11.5 -> 15.4 J/kg at 0 Hz."""
    r = sim.predict(0, model="slide", profile="physics")
    v, k, radius = r.bounce_velocity, 2 / 3, r.params["radius"]
    before = energy(v.vx_in, 0, 0.0, k, horizontal_only=True)
    after = energy(v.vx_out, 0, r.spin_after_bounce_hz * 2 * math.pi * radius, k, horizontal_only=True)
    assert before == pytest.approx(11.5, abs=0.1) and after == pytest.approx(15.4, abs=0.1)


@settings(max_examples=50)
@given(vx=velocity, vy=drop, r_omega=rim, p=ball, e_x=st.floats(0.0, 1.0))
def test_laws_work_on_arrays_exactly_as_on_floats(vx, vy, r_omega, p, e_x):
    for law in LAWS.values():
        floats = law(vx, -vy, r_omega, **p, e_x=e_x)
        arrays = law(np.array([vx, vx]), np.array([-vy, -vy]), np.array([r_omega, r_omega]), **p, e_x=e_x)
        for a, b in zip(floats, arrays):
            assert np.all(np.asarray(b) == a)
