"""The notation the operator types at `session run` prompts: values, units, video counts, refusals."""

import pytest

from spinrig.host.experiment.measure import EntryError, parse_distance, parse_spin
from spinrig.host.experiment.run import COMMAND_KEYS


@pytest.mark.parametrize(
    "text, metres",
    [
        ("3.31", 3.31),
        (" 3.31 ", 3.31),
        ("3.31m", 3.31),
        ("331cm", 3.31),
        ("3310 mm", 3.31),
        ("px:1490/ruler:45", 1490 / 45 * 0.10),
        ("PX:1490/Ruler:45", 1490 / 45 * 0.10),
        ("3,31", 3.31),
        ("331,5cm", 3.315),
    ],
)
def test_distances_in_metres_units_and_pixels(text, metres):
    assert parse_distance(text) == pytest.approx(metres)


def test_a_decimal_comma_is_a_decimal_point_in_a_single_spin():
    assert parse_spin("-9,6", setting_hz=-10) == pytest.approx(-9.6)


def test_pixel_distances_use_the_ruler_length_given():
    assert parse_distance("px:1490/ruler:90", ruler_m=0.20) == pytest.approx(3.3111, abs=1e-4)


@pytest.mark.parametrize(
    "text, reason",
    [
        ("abc", "not a number"),
        ("", "not a number"),
        ("3,31,4", "not a number"),
        ("3,", "not a number"),
        ("nan", "not a finite"),
        ("-3.3", "cannot be negative"),
        ("0", "more than 0"),
        ("331", "beyond 20 m"),
        ("px:-5/ruler:45", "cannot be negative"),
        ("px:5/ruler:0", "must be positive"),
        ("px:5/ruler:x", "not a number"),
    ],
)
def test_bad_distances_are_refused_with_the_reason(text, reason):
    with pytest.raises(EntryError, match=reason):
        parse_distance(text)


@pytest.mark.parametrize(
    "text, setting, hz",
    [
        ("-9.6", -10, -9.6),
        ("-9.6hz", -10, -9.6),
        ("frames:24", -10, -10.0),
        ("frames:6x4", -10, -10.0),
        ("frames:6x4", 10, 10.0),
        ("frames:28", 10, 240 / 28),
        ("frames:7 x 4", 10, 240 / 28),
        ("240/24", 10, 10.0),
        ("240/24", -10, -10.0),
        ("0", 0, 0.0),
        ("0.3", 0, 0.3),
        ("-0.3", 0, -0.3),
    ],
)
def test_spins_typed_or_from_frame_counts_take_the_settings_sense(text, setting, hz):
    assert parse_spin(text, setting_hz=setting) == pytest.approx(hz)


def test_frame_counts_use_the_frame_rate_given():
    assert parse_spin("frames:12", setting_hz=10, fps=120) == pytest.approx(10.0)


@pytest.mark.parametrize(
    "text, setting, reason",
    [
        ("fast", 10, "not a number"),
        ("20", 10, "out of range"),
        ("-17", -10, "out of range"),
        ("9.8", -10, "wrong sign"),
        ("-9.8", 10, "wrong sign"),
        ("frames:0", 10, "positive"),
        ("frames:1", 10, "out of range"),
        ("frames:6xq", 10, "not a number"),
        ("240/0", 10, "positive"),
        ("frames:-6x4", 10, "positive"),
        ("x/24", 10, "not a number"),
    ],
)
def test_bad_spins_are_refused_with_the_reason(text, setting, reason):
    with pytest.raises(EntryError, match=reason):
        parse_spin(text, setting_hz=setting)


@pytest.mark.parametrize("example", ["3.31", "331cm", "px:1490/ruler:45", "-9.6", "frames:24", "frames:6x4", "240/24"])
def test_no_entry_starts_with_a_prompt_command_key(example):
    """s, r and q act on their first key press, so no notation may begin with them."""
    assert example[0] not in COMMAND_KEYS
