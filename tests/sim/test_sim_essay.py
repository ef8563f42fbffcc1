"""model="essay": Table 1 of the essay, its min/max columns, and the program itself, reproduced."""

import math

import pytest
import sim_essay_program

from spinrig import sim
from spinrig.sim import essay
from spinrig.sim.datasets import essay_table1


def test_reproduces_table_1_to_a_millimetre_including_the_10_hz_jump(show):
    rows = essay_table1()
    got = {row.spin_hz: sim.predict(row.spin_hz, model="essay").distance_m for row in rows}
    lines = [f"{'spin':>5} {'Table 1':>8} {'essay mode':>11}"]
    lines += [f"{row.spin_hz:>5.0f} {row.distance_m:>8.3f} {got[row.spin_hz]:>11.4f}" for row in rows]
    show("essay Table 1 reproduced:\n" + "\n".join(lines))
    assert len(rows) == 17
    for row in rows:
        assert abs(got[row.spin_hz] - row.distance_m) <= 0.001, row
    assert got[10.0] - got[8.0] > 3.5


def test_reproduces_table_1_min_and_max_columns_with_the_programs_recipe():
    for row in essay_table1():
        nominal, low, high, half = essay.table1_row(row.spin_hz)
        assert abs(low - row.min_m) <= 0.0025 and abs(high - row.max_m) <= 0.0025, row
        assert abs(half - row.uncertainty_m) <= 0.0015, row


@pytest.mark.parametrize("spin", [-16.0, -6.0, 0.0, 4.0, 8.0, 10.0, 14.0])
def test_matches_the_transcribed_program_step_for_step(spin):
    first, distance = sim_essay_program.run(abs(spin), spin >= 0)
    r = sim.predict(spin, model="essay")
    assert abs(r.distance_m - distance) < 1e-6
    assert abs(r.first_bounce_m - first) < 1e-6


def test_matches_the_transcribed_program_with_changed_constants():
    recipe = essay.EXTREMES["min"]
    first, distance = sim_essay_program.run(
        4.0,
        True,
        Mass=recipe["mass"],
        Radius=recipe["radius"],
        VerticalDistance=recipe["height"],
        CoefficientofRestitution=recipe["e_y"],
        CoefficientofFriction=recipe["mu"],
    )
    assert abs(sim.predict(4, model="essay", **recipe).distance_m - distance) < 1e-6


def test_the_10_hz_jump_is_the_rolling_formula_throwing_the_ball_faster_than_it_came():
    before, after = sim.predict(8, model="essay"), sim.predict(10, model="essay")
    assert before.bounce_velocity.vx_out < before.bounce_velocity.vx_in
    assert after.bounce_velocity.vx_out > 2 * after.bounce_velocity.vx_in  # ~9.8 vs 4.6 m/s
    radius, k = 0.0325, 2 / 3
    rolling = (after.bounce_velocity.vx_in + k * radius * 2 * math.pi * 10) / (1 + k)
    assert rolling < after.bounce_velocity.vx_in < after.bounce_velocity.vx_out


def test_zero_spin_is_the_limit_of_vanishing_spin():
    assert abs(sim.predict(0, model="essay").distance_m - sim.predict(1e-9, model="essay").distance_m) < 1e-7
    assert abs(sim.predict(-1e-9, model="essay").distance_m - sim.predict(0, model="essay").distance_m) < 1e-7


def test_ignores_what_the_program_does_not_have():
    base = sim.predict(-10, model="essay").distance_m
    assert (
        sim.predict(
            -10,
            model="essay",
            profile="physics",
            aero="stepanek",
            launch_vy_per_hz=0.1,
            launch_vy_per_hz2=0.005,
            angle_deg=10,
            e_x=0.5,
        ).distance_m
        == base
    )
    with pytest.raises(ValueError, match="unknown parameter"):
        sim.predict(-10, model="essay", spin_decay=0.1)
