"""Every simulation parameter in one table: name, essay default, its +-, valid range, unit, meaning."""

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Parameter:
    name: str
    default: float
    plus_minus: float  # the essay's uncertainty (Appendix 1); 0 where it gives none
    low: float  # valid range, inclusive: outside it the model is not meaningful
    high: float
    unit: str
    meaning: str


# Defaults: the essay's Appendix 1, except speed (its research question) and angle_deg, e_x,
# launch_vy_per_hz, launch_vy_per_hz2 (added by this project; zero/neutral so `physics` is the
# essay's model).
PARAMETERS = {
    p.name: p
    for p in (
        Parameter("mass", 0.0570, 0.0001, 0.01, 1.0, "kg", "ball mass"),
        Parameter("radius", 0.0325, 0.0001, 0.01, 0.15, "m", "ball radius"),
        Parameter("rho", 1.146, 0.0, 0.0, 2.0, "kg/m^3", "air density (35 C)"),
        Parameter("g", 9.81, 0.0, 1.0, 30.0, "m/s^2", "gravity"),
        Parameter("height", 1.000, 0.001, 0.1, 5.0, "m", "launch height of the ball's centre"),
        Parameter("speed", 5.0, 0.0, 0.5, 30.0, "m/s", "launch speed"),
        Parameter("angle_deg", 0.0, 0.0, -45.0, 45.0, "deg", "launch angle above horizontal"),
        Parameter(
            "launch_vy_per_hz",
            0.0,
            0.0,
            -0.2,
            0.2,
            "m/s/Hz",
            "launcher's vertical kick in proportion to spin: vy0 -= launch_vy_per_hz * spin",
        ),
        Parameter(
            "launch_vy_per_hz2",
            0.0,
            0.0,
            -0.02,
            0.02,
            "m/s/Hz^2",
            "launcher's vertical kick growing as spin squared: vy0 -= launch_vy_per_hz2 * spin * |spin|",
        ),
        Parameter("e_y", 0.604, 0.001, 0.05, 1.0, "", "vertical coefficient of restitution"),
        Parameter("mu", 0.654, 0.030, 0.0, 2.0, "", "coefficient of sliding friction"),
        Parameter("e_x", 0.0, 0.0, 0.0, 1.0, "", "horizontal COR of the `grip` law"),
        Parameter("k", 2.0 / 3.0, 0.0, 0.1, 1.0, "", "moment of inertia factor, I = k m R^2"),
        Parameter("contact_time", 0.004, 0.0, 0.0, 0.05, "s", "bounce duration (normal impulse only)"),
    )
}

NAMES = tuple(PARAMETERS)
DEFAULTS = {name: p.default for name, p in PARAMETERS.items()}
PLUS_MINUS = {name: p.plus_minus for name, p in PARAMETERS.items() if p.plus_minus}


def sense(spin_hz):
    """ "topspin", "backspin" or "no spin" for a signed spin."""
    return "topspin" if spin_hz > 0 else "backspin" if spin_hz < 0 else "no spin"


def unknown_name_message(name):
    return f"unknown parameter {name!r}; valid: {', '.join(NAMES)}"


def require_name(name):
    """`name` if it is a parameter, else ValueError listing the valid names."""
    if name not in PARAMETERS:
        raise ValueError(unknown_name_message(name))
    return name


def check(name, value):
    """`value` as a float (or float array) after checking the name and the range; ValueError if not."""
    p = PARAMETERS[require_name(name)]
    if isinstance(value, (int, float)):
        value = float(value)
        if not (p.low <= value <= p.high) or math.isnan(value):
            raise ValueError(f"{name}={value:g} is out of range {p.low:g}..{p.high:g} {p.unit}".rstrip())
        return value
    import numpy as np

    array = np.asarray(value, dtype=float)
    if not np.all((array >= p.low) & (array <= p.high)):
        bad = array[~((array >= p.low) & (array <= p.high))].flat[0]
        raise ValueError(f"{name}={bad:g} is out of range {p.low:g}..{p.high:g} {p.unit}".rstrip())
    return array


def resolve(base, overrides):
    """Defaults, then `base` (a profile's values, checked when it was loaded), then `overrides`
    (checked here); a new dict."""
    values = {**DEFAULTS, **base}
    for name, value in overrides.items():
        values[name] = check(name, value)
    return values
