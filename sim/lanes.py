"""Helpers that let one formula run on a float (one prediction) or a numpy array (many lanes).

numpy is imported only on the array side, so a single prediction (and `rig predict`) never loads it.
"""


def select(mask, a, b):
    """a where mask else b."""
    if isinstance(mask, bool):
        return a if mask else b
    import numpy as np

    return np.where(mask, a, b)


def sign(value):
    """-1, 0 or +1."""
    if isinstance(value, float):
        return (value > 0.0) - (value < 0.0)
    import numpy as np

    return np.sign(value)


def any_of(mask):
    return mask if isinstance(mask, bool) else bool(mask.any())


def all_of(mask):
    return mask if isinstance(mask, bool) else bool(mask.all())


def largest(value):
    return value if isinstance(value, float) else float(value.max())


def at_least(value, low):
    return max(value, low) if isinstance(value, float) else value.clip(min=low)
