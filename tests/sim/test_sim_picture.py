"""The terminal picture of a flight."""

from spinrig import sim
from spinrig.sim.picture import render_trajectory


def test_picture_marks_launch_ground_and_both_bounces_with_distances():
    r = sim.predict(-10, trajectory=True)
    text = render_trajectory(r, width=72, height=14)
    lines = text.splitlines()
    assert len(lines) == 14 and max(len(line) for line in lines) <= 72 + 12
    assert "●" in text and lines[-2].count("×") == 1 and lines[-2].count("✱") == 1
    assert "└" + "─" in lines[-2]
    assert f"{r.first_bounce_m:.2f} m" in lines[-1] and f"{r.distance_m:.2f} m" in lines[-1]
    assert "1.00 m" in text
    # the second bounce is drawn further right than the first, at its scaled position
    assert lines[-2].index("✱") > lines[-2].index("×")


def test_the_path_descends_from_the_launch_point_to_the_first_bounce():
    lines = render_trajectory(sim.predict(0, trajectory=True), width=60, height=12).splitlines()
    launch_row = next(i for i, line in enumerate(lines) if "●" in line)
    first_col = lines[-2].index("×")
    rows_with_path = [i for i, line in enumerate(lines[:-2]) if "·" in line[: first_col + 1]]
    assert rows_with_path[0] <= launch_row + 1 and rows_with_path[-1] == len(lines) - 3


def test_several_flights_get_their_own_glyph_and_a_legend():
    text = render_trajectory([sim.predict(-12), sim.predict(12, model="roll")])
    assert "·" in text and "∘" in text
    assert "-12 Hz backspin, slide/rig" in text and "+12 Hz topspin, roll/rig" in text


def test_ascii_mode_and_a_result_without_its_path():
    r = sim.predict(5, profile="physics")
    assert r.trajectory is None
    text = render_trajectory(r, unicode=False)
    assert text.isascii() and "o" in text and "x" in text and "*" in text
    assert f"{r.distance_m:.2f} m" in text


def test_essay_mode_flights_are_drawn_too():
    r = sim.predict(10, model="essay", trajectory=True)
    assert f"{r.distance_m:.2f} m" in render_trajectory(r)
