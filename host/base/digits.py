"""Numbers with their uncertainty as a lab report prints them: the error to two significant digits, the value to match."""

import math


def decimals_for(error, digits=2):
    """Decimal places that keep `digits` significant digits of `error` (0 when it has none to show)."""
    if not error or not math.isfinite(error):
        return None
    return max(0, digits - 1 - math.floor(math.log10(abs(error))))


def with_uncertainty(value, error, unit="", digits=2):
    """`0.00492 ± 0.00048 m/s/Hz^2`: `error` to `digits` significant digits, `value` to the same place."""
    places = decimals_for(error, digits)
    if places is None:
        text = f"{value:.6g}"
    else:
        text = f"{value:.{places}f} ± {error:.{places}f}"
    return f"{text} {unit}".rstrip()
