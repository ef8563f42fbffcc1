"""Test videos rendered at test time (small and short), shared by the video tests of one run."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from render import Shot, render  # noqa: E402

SMALL = dict(width=960, height=540, duration_s=1.3)


@pytest.fixture(scope="session")
def clip(tmp_path_factory):
    """clip(name, **shot fields) -> truth dict (with "file"); each recipe is rendered once per run."""
    folder = tmp_path_factory.mktemp("videos")
    made = {}

    def make(name, **fields):
        key = (name, tuple(sorted(fields.items())))
        if key not in made:
            shot = Shot(**{**SMALL, **fields})
            suffix = "avi" if shot.codec == "mjpeg" else "mp4"
            made[key] = render(shot, folder / f"{name}-{len(made)}.{suffix}")
        return made[key]

    return make


def ruler_args(truth):
    (x1, y1), (x2, y2) = truth["ruler_px"]
    return ["--ruler", f"{x1:.2f},{y1:.2f},{x2:.2f},{y2:.2f}", "--ruler-m", str(truth["ruler_m"])]
