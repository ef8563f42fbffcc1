"""rig tune's maths: feed-forward line, first-order step-response fit, PI gains (SIMC, setpoint weight)."""

import numpy as np
import pytest

import spinrig.host.device.tuning as tuning


def motor_response(duty_pm, dt, gain, tau, offset):
    """Exact zero-order-hold response of tau*y' = gain*(u - offset) - y, from rest."""
    a = np.exp(-dt / tau)
    speed = np.zeros(len(duty_pm))
    for k in range(len(duty_pm) - 1):
        speed[k + 1] = a * speed[k] + gain * (1 - a) * (max(duty_pm[k], offset) - offset)
    return speed


def test_feedforward_line_through_turning_points_only():
    duty = [40, 200, 350, 500, 650]
    speed = [0.0] + [(d - 60) / 37.6 for d in duty[1:]]  # 40 permille is inside the deadband
    ff = tuning.fit_feedforward(duty, speed)
    assert ff.offset_pm == pytest.approx(60) and ff.slope_pm_per_hz == pytest.approx(37.6)
    assert ff.points == 4 and ff.rms_pm < 1e-9


def test_feedforward_uses_magnitudes_so_both_directions_fit_alike():
    ff = tuning.fit_feedforward([-200, -400, -600], [3.7234, 9.0426, 14.3617])
    assert ff.offset_pm == pytest.approx(60, abs=0.01) and ff.slope_pm_per_hz == pytest.approx(37.6, abs=0.01)


def test_feedforward_needs_two_turning_levels():
    with pytest.raises(ValueError, match="raise the duty levels"):
        tuning.fit_feedforward([20, 40, 300], [0.0, 0.0, 6.4])


def test_first_order_fit_recovers_the_plant_through_a_slewed_input():
    dt = 0.02
    t = np.arange(0, 2.0, dt)
    duty = 200 + np.minimum(5000 * t, 300)  # slew-limited step 200 -> 500
    speed = motor_response(duty, dt, gain=25 / 940, tau=0.25, offset=60)
    noisy = speed + np.random.default_rng(1).normal(0, 0.01, speed.size)
    fit = tuning.fit_first_order(duty, noisy, dt)
    assert fit.tau_s == pytest.approx(0.25, rel=0.03)
    assert fit.gain_hz_per_pm == pytest.approx(25 / 940, rel=0.03)
    assert fit.rms_hz == pytest.approx(0.01, rel=0.3)


def test_first_order_fit_refuses_a_flat_recording():
    flat = np.full(50, 3.0) + np.random.default_rng(2).normal(0, 0.01, 50)
    with pytest.raises(ValueError):
        tuning.fit_first_order(np.full(50, 300.0), flat, 0.02)


def test_simc_pi_by_hand():
    # K = 1/37.6 Hz per permille, tau 0.25 s, delay 0.02 s, wanted closed-loop tau 0.1 s:
    # kp = 0.25 / (K * 0.12) = 78.33 permille/Hz; tau_I = min(0.25, 0.48) = 0.25 s; ki = kp / 0.25
    kp, ki = tuning.simc_pi(1 / 37.6, 0.25, 0.02, 0.1)
    assert kp == pytest.approx(78.333, abs=1e-3) and ki == pytest.approx(313.333, abs=1e-3)
    # a slow plant: the integral time is capped by 4 (tau_c + theta) instead
    kp, ki = tuning.simc_pi(1 / 37.6, 5.0, 0.02, 0.1)
    assert ki == pytest.approx(kp / 0.48)


def test_weighted_pi_lets_the_integrator_make_up_the_setpoint_weight():
    # the emulated plant: K = 1/37.6 Hz per permille, tau 0.25 s; delay 0.02 s, closed-loop tau 0.1 s.
    # kp = 78.33 (SIMC); the P loop's time constant T = 0.25 / (1 + 78.33/37.6) = 0.0811 s;
    # b = 0.5: ki = kp * 0.5 / T = 483.1, above SIMC's 313.3 -- near the firmware's tuned 80 / 500
    kp, ki = tuning.weighted_pi(1 / 37.6, 0.25, 0.02, 0.1, 0.5)
    assert kp == pytest.approx(0.25 * 37.6 / 0.12)
    assert ki == pytest.approx(kp * 0.5 * (1 + kp / 37.6) / 0.25)
    assert ki == pytest.approx(483.1, abs=0.1)
    # no setpoint weighting (b = 1): nothing to make up, SIMC's integral gain stands
    assert tuning.weighted_pi(1 / 37.6, 0.25, 0.02, 0.1, 1.0) == tuning.simc_pi(1 / 37.6, 0.25, 0.02, 0.1)
    # a stiffer loop needs the deficit made up faster
    assert tuning.weighted_pi(1 / 37.6, 0.25, 0.02, 0.05, 0.5)[1] > 2 * ki


def test_steady_mean_uses_the_tail():
    values = [0, 0, 0, 0, 5, 5, 5, 5]
    assert tuning.steady_mean(values, tail_fraction=0.5) == (5.0, 0.0)


def test_tune_measures_at_the_fastest_telemetry_the_protocol_tables_allow():
    from spinrig.host.base.units import s_to_ms
    from spinrig.host.cli.tune import TUNE_TEL_S
    from spinrig.protocol import CONFIG

    tel_ms = CONFIG["tel_ms"]
    assert tel_ms.allows(s_to_ms(TUNE_TEL_S)) and not tel_ms.allows(s_to_ms(TUNE_TEL_S) - 1)
    assert TUNE_TEL_S == 0.02  # the fit's sample time, as the gains were tuned with
