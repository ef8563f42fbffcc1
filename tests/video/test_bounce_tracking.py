"""Bounces found through the contact: the ball sitting on the court's edge and the ruler is still tracked.

At the contact the ball's silhouette touches the ruler's and the court's sharp edges, whose
compression shimmer may join it as a thin thread; a frame lost there once hid a bounce, and the
launch and spin were then fitted across two flights. These clips were such cases.
"""

import json
import math
import os
import sys

import numpy as np
import pytest
from conftest import ruler_args

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "experiment"))
from experiment_support import rig  # noqa: E402

from spinrig.host.experiment.video import analysis
from spinrig.host.experiment.video import bounces as bounce_fit

pytestmark = pytest.mark.slow

HD720 = dict(width=1280, height=720)


def measured(truth):
    result = rig("measure", "video", truth["file"], *ruler_args(truth), "--json")
    assert result.exit_code == 0, result.output + result.stderr
    return json.loads(result.stdout)


def assert_both_bounces_and_spins(truth, doc, distance_mm):
    assert doc["first_bounce_m"] is not None and doc["second_bounce_m"] is not None, doc["warnings"]
    assert abs(doc["first_bounce_m"] - truth["first_bounce_m"]) * 1000 < distance_mm
    assert abs(doc["second_bounce_m"] - truth["second_bounce_m"]) * 1000 < distance_mm
    assert abs(doc["spin_hz"] - truth["spin_hz"]) < 0.01 * abs(truth["spin_hz"])
    assert abs(doc["spin_after_hz"] - truth["spin_after_hz"]) < 0.02 * abs(truth["spin_after_hz"])
    assert abs(doc["launch_speed_mps"] / truth["launch_speed_mps"] - 1) < 0.01
    assert not [w for w in doc["warnings"] if "not seen" in w or "not measured" in w or "smooth" in w]


@pytest.mark.parametrize(
    "model, spin_hz, seed",
    [("slide", -14.0, 3), ("slide", -14.0, 8), ("roll", -4.0, 1)],
)
def test_clips_that_lost_the_ball_at_a_contact_give_both_bounces(clip, model, spin_hz, seed):
    truth = clip(f"contact-{model}", model=model, spin_hz=spin_hz, seed=seed)
    assert_both_bounces_and_spins(truth, measured(truth), distance_mm=6.0)


@pytest.mark.parametrize("model, spin_hz", [("slide", -14.0), ("roll", -4.0)])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_seeds_at_720p_all_give_both_bounces(clip, model, spin_hz, seed):
    truth = clip(f"sweep-{model}", model=model, spin_hz=spin_hz, seed=seed, duration_s=1.25, **HD720)
    assert_both_bounces_and_spins(truth, measured(truth), distance_mm=4.0)


def _flights(t, bounce_t=None):
    """Forward and up px from the release of a ball launched level at 5 m/s (200 px/m), bouncing at bounce_t."""
    g = 9.81 * 200
    u = 1000.0 * t
    v = -0.5 * g * t**2
    if bounce_t is not None:
        after = t > bounce_t
        tau = t[after] - bounce_t
        v[after] = -0.5 * g * bounce_t**2 + 0.6 * g * bounce_t * tau - 0.5 * g * tau**2
    return u, v


def test_a_bounce_with_frames_lost_at_its_contact_is_still_found_and_its_gap_measured():
    t = np.arange(0, 0.4, 1 / 240)
    u, v = _flights(t, bounce_t=0.2475)
    keep = np.abs(t - 0.2475) > 1.2 / 240  # the two frames either side of the contact lost
    found = bounce_fit.candidates(t[keep], v[keep], radius_px=6.0)
    assert len(found) == 1 and abs(t[keep][found[0]] - 0.2475) < 2 / 240
    assert bounce_fit.gap_periods(t[keep], found[0]) == pytest.approx(2.0)
    assert bounce_fit.gap_periods(t, int(np.argmin(v))) == pytest.approx(0.0, abs=1e-9)


def test_a_first_flight_holding_an_unfound_bounce_is_not_fitted_as_one_flight():
    t = np.arange(0, 0.4, 1 / 240)
    rng = np.random.default_rng(1)
    u, v = _flights(t, bounce_t=0.2)
    noise = lambda: rng.normal(0, 0.3, t.size)  # noqa: E731
    crossed = analysis._launch(t, u + noise(), v + noise(), 0.0, math.inf, 1 / 240)
    u1, v1 = _flights(t)
    one = analysis._launch(t, u1 + noise(), v1 + noise(), 0.0, math.inf, 1 / 240)
    limit = max(analysis.SMOOTH_FLIGHT_PX, analysis.SMOOTH_FLIGHT_RADII * 6.0)
    assert one[3] < limit < crossed[3]


@pytest.mark.parametrize("e_y", [0.35, 0.38])  # the 2nd bounce rises 2.6 and 3.5 px at 540p
def test_a_shallow_second_bounce_at_540p_is_found(clip, e_y):
    truth = clip("shallow", spin_hz=-9.0, e_y=e_y)
    apex_px = truth["bounces"][1]["vy_out"] ** 2 / (2 * 9.81) * truth["px_per_m"]
    assert apex_px < 4
    doc = measured(truth)
    assert doc["second_bounce_m"] is not None, doc["warnings"]
    assert abs(doc["second_bounce_m"] - truth["second_bounce_m"]) * 1000 < 6.0
    assert abs(doc["first_bounce_m"] - truth["first_bounce_m"]) * 1000 < 6.0
    assert abs(doc["spin_after_hz"] - truth["spin_after_hz"]) < 0.02 * abs(truth["spin_after_hz"])


def test_a_second_bounce_too_shallow_to_see_is_blamed_on_the_resolution(clip):
    truth = clip("shallow", spin_hz=-9.0, e_y=0.3)  # rises 1.4 px
    doc = measured(truth)
    assert doc["second_bounce_m"] is None and doc["first_bounce_m"] is not None
    (why,) = [w for w in doc["warnings"] if "bounce 2" in w]
    assert "too little" in why and "resolution (540 px high)" in why and "record longer" not in why


def test_a_campaign_video_without_its_second_bounce_gives_the_reason(clip):
    from spinrig.host.base.errors import NotMeasured
    from spinrig.host.experiment.video.shots import analyse_shot

    truth = clip("shallow", spin_hz=-9.0, e_y=0.3)
    (x1, y1), (x2, y2) = truth["ruler_px"]
    with pytest.raises(NotMeasured, match=r"bounce 2 not found: .*resolution \(540 px high\)"):
        analyse_shot(truth["file"], {"ruler": (x1, y1, x2, y2), "ruler_m": truth["ruler_m"]}, plot=False)
