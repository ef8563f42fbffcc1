"""The essay's measured Tables 2-4 as data, and every model against them."""

import numpy as np
import pytest

from spinrig import sim
from spinrig.sim.datasets import essay_table4, essay_trials, table4_from_trials
from spinrig.sim.profiles import MODELS


def test_the_dataset_holds_27_trials_at_9_settings():
    trials = essay_trials()
    assert len(trials) == 27
    assert sorted({t.setting_hz for t in trials}) == [-12, -10, -7, -4, 0, 4, 7, 10, 12]
    assert all(np.sign(t.spin_hz) == np.sign(t.setting_hz) for t in trials)


def test_table_4_as_printed_equals_the_averages_of_the_trials():
    for printed, derived in zip(essay_table4(), table4_from_trials()):
        assert abs(printed.spin_hz - derived.spin_hz) <= 0.005 + 1e-9
        assert abs(printed.spin_unc_hz - derived.spin_unc_hz) <= 0.005 + 1e-9
        assert abs(printed.distance_m - derived.distance_m) <= 0.0005 + 1e-9
        assert abs(printed.distance_unc_m - derived.distance_unc_m) <= 0.0005 + 1e-9


def _rms(model, profile):
    table = essay_table4()
    spins = np.array([m.spin_hz for m in table])
    measured = np.array([m.distance_m for m in table])
    predicted = sim.predict_many(spins, model=model, profile=profile).distance_m
    return float(np.sqrt(np.mean((measured - predicted) ** 2)))


def test_every_model_against_table_4(show):
    rms = {(model, profile): _rms(model, profile) for model in MODELS for profile in ("physics", "rig")}
    show("sim RMS vs essay Table 4 (m): " + ", ".join(f"{m}/{p} {v:.3f}" for (m, p), v in rms.items()))
    assert rms["slide", "rig"] < 0.07  # the fitted default is within the scatter
    assert rms["slide", "rig"] == min(rms.values())
    assert rms["slide", "physics"] > 0.9  # mu = 0.654 lands ~1 m short
    assert rms["essay", "physics"] > 1.0  # the 10 Hz artifact


def test_with_the_essays_constants_slide_lands_a_metre_short_of_the_rig():
    assert sim.predict(0, profile="physics").distance_m == pytest.approx(2.33, abs=0.05)
    assert essay_table4()[4].distance_m == pytest.approx(3.30, abs=0.01)


def test_roll_and_grip_predict_topspin_further_but_the_rig_measured_the_opposite():
    for model in ("roll", "grip"):
        assert (
            sim.predict(12, model=model, profile="physics").distance_m
            > sim.predict(-12, model=model, profile="physics").distance_m
        )
    table = essay_table4()
    assert table[-1].distance_m < table[0].distance_m


def test_the_fitted_launcher_kick_matches_the_essays_estimate():
    """The essay adds 0.45 m/s at 10 Hz and 0.55 m/s at 12 Hz; the fitted kick grows as spin squared."""
    rig = sim.load_profile("rig")
    per_hz2, se = rig.params["launch_vy_per_hz2"], rig.uncertainty["launch_vy_per_hz2"]
    for spin, essay_m_s in ((10, 0.45), (12, 0.55)):
        assert abs(per_hz2 * spin**2 - essay_m_s) < 2 * se * spin**2
    assert rig.params["mu"] < 0.654  # an effective friction, below the sliding one
    assert rig.provenance["loo_setting_rms_m"] <= 0.08  # the target
