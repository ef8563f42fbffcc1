"""fit_parameters and the shipped `rig` profile it produced."""

import numpy as np
import pytest

from spinrig import sim
from spinrig.sim.fitting import FitError, fit_parameters, fit_rig_profile, rig_profile_text
from spinrig.sim.profiles import DATA_DIR


@pytest.fixture(scope="module")
def rig_fit():
    return fit_rig_profile()


def test_the_shipped_rig_profile_is_the_fit_of_the_essay_data(rig_fit):
    shipped = sim.load_profile("rig")
    for name, value in rig_fit.values.items():
        assert shipped.params[name] == pytest.approx(value, abs=1e-7)
        assert shipped.uncertainty[name] == pytest.approx(rig_fit.standard_errors[name], rel=1e-4)
    assert shipped.provenance["loo_rms_m"] == pytest.approx(rig_fit.loo_rms_m, abs=1e-4)
    assert shipped.model == "slide" and shipped.correlation["names"] == list(rig_fit.names)


def test_the_profile_text_loads_back_as_the_fit(rig_fit, tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(rig_profile_text(rig_fit))
    again = sim.profiles._read(path, "test")
    assert again.params == pytest.approx(rig_fit.params())
    assert (DATA_DIR / "rig.toml").is_file()


def test_the_rig_fit_reports_residuals_and_leave_one_setting_out_rms(rig_fit, show):
    show(
        f"sim rig fit: {rig_fit.values} ± {rig_fit.standard_errors}; RMS {rig_fit.rms_m:.4f} m per shot, "
        f"LOO {rig_fit.loo_rms_m:.4f} m; setting means LOO {rig_fit.loo_setting_rms_m:.4f} m"
    )
    assert rig_fit.n_points == 27 and rig_fit.n_groups == 9
    assert len(rig_fit.residuals_m) == 27
    assert rig_fit.rms_m == pytest.approx(np.sqrt(np.mean(rig_fit.residuals_m**2)))
    assert rig_fit.rms_m < rig_fit.loo_rms_m < 0.12
    assert rig_fit.setting_rms_m < rig_fit.loo_setting_rms_m <= 0.08
    assert abs(rig_fit.correlation[0][1]) < 0.5  # mu and the launcher kick are separable


def test_the_shipped_kick_predicts_left_out_settings_better_than_one_in_proportion_to_spin(rig_fit, show):
    """MODEL.md's comparison: same data and number of parameters, only the kick's form differs."""
    from spinrig.sim.datasets import essay_trials

    trials = essay_trials()
    linear = fit_parameters(
        [t.spin_hz for t in trials],
        [t.distance_m for t in trials],
        ("mu", "launch_vy_per_hz"),
        groups=[t.setting_hz for t in trials],
    )
    show(
        f"sim kick in proportion to spin: {linear.values}; setting means RMS {linear.setting_rms_m:.4f}, "
        f"LOO {linear.loo_setting_rms_m:.4f} m (shipped, spin squared: {rig_fit.loo_setting_rms_m:.4f} m)"
    )
    assert rig_fit.loo_setting_rms_m < linear.loo_setting_rms_m - 0.01
    assert rig_fit.loo_rms_m < linear.loo_rms_m and rig_fit.rms_m < linear.rms_m
    assert linear.loo_setting_rms_m > 0.08  # why the default changed


def test_recovers_known_parameters_from_noise_free_data():
    spins = np.repeat(np.linspace(-12, 12, 7), 2)
    truth = {"mu": 0.5, "launch_vy_per_hz": 0.03}
    distances = sim.predict_many(spins, profile="physics", **truth).distance_m
    fit = fit_parameters(spins, distances, ("mu", "launch_vy_per_hz"), model="slide", base_profile="physics")
    for name, value in truth.items():
        assert fit.values[name] == pytest.approx(value, abs=1e-6)
    assert fit.rms_m < 1e-7 and fit.loo_rms_m < 1e-6


def test_fixed_parameters_are_held_and_other_models_can_be_fitted():
    spins = np.linspace(-12, 12, 9)
    distances = sim.predict_many(spins, model="roll", profile="physics", e_y=0.5, speed=4.8).distance_m
    fit = fit_parameters(spins, distances, ("e_y",), model="roll", base_profile="physics", speed=4.8)
    assert fit.values["e_y"] == pytest.approx(0.5, abs=1e-6)
    assert fit.params()["speed"] == 4.8


def test_refuses_parameters_the_essay_data_cannot_determine():
    from spinrig.sim.datasets import essay_trials

    trials = essay_trials()
    spins = [t.spin_hz for t in trials]
    distances = [t.distance_m for t in trials]
    with pytest.raises(FitError, match=r"do not determine e_y"):
        fit_parameters(spins, distances, ("mu", "e_y", "launch_vy_per_hz"), groups=[t.setting_hz for t in trials])
    with pytest.raises(FitError, match="e_x does not change the predicted distance"):
        fit_parameters(spins, distances, ("mu", "e_x"))


def test_refuses_too_few_points_or_settings():
    with pytest.raises(FitError, match="cannot determine 2 parameters"):
        fit_parameters([0.0, 0.0, 0.0], [3.3, 3.2, 3.4], ("mu", "launch_vy_per_hz"))
    with pytest.raises(FitError, match="one spin per distance"):
        fit_parameters([0.0, 1.0], [3.3], ("mu",))
    with pytest.raises(ValueError, match="unknown parameter"):
        fit_parameters([0.0, 1.0], [3.3, 3.2], ("friction",))
