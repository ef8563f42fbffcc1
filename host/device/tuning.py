"""Motor tuning maths for `rig tune`: feed-forward fit, first-order step-response fit, PI gains (pure numpy)."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FeedForward:
    """duty_pm = offset_pm + slope_pm_per_hz * |speed_hz| for one motor and direction."""

    offset_pm: float
    slope_pm_per_hz: float
    rms_pm: float  # residual of the fit, in permille of duty
    points: int


def fit_feedforward(duty_pm, speed_hz, min_speed_hz=0.3):
    """Least-squares line through the steady (|duty|, |speed|) points that actually turned.

    Points below `min_speed_hz` sit inside the static-friction deadband, where speed is not a
    linear function of duty, so they are left out. Needs at least two turning points.
    """
    duty = np.abs(np.asarray(duty_pm, dtype=float))
    speed = np.abs(np.asarray(speed_hz, dtype=float))
    turning = speed >= min_speed_hz
    if np.count_nonzero(turning) < 2:
        raise ValueError("fewer than two duty levels turned the motor: raise the duty levels")
    slope, offset = np.polyfit(speed[turning], duty[turning], 1)
    residual = duty[turning] - (offset + slope * speed[turning])
    return FeedForward(
        float(offset), float(slope), float(np.sqrt(np.mean(residual**2))), int(np.count_nonzero(turning))
    )


@dataclass(frozen=True)
class FirstOrder:
    """Speed response to duty: tau * dy/dt = gain * (u - offset) - y."""

    gain_hz_per_pm: float
    tau_s: float
    offset_pm: float
    rms_hz: float


def fit_first_order(duty_pm, speed_hz, dt_s):
    """Fit a first-order lag to a sampled step response by linear least squares (ARX form).

    With samples every dt, the exact discretisation of tau*y' = K*(u - u0) - y under a
    zero-order hold is  y[k+1] = a*y[k] + b*u[k] + c,  a = exp(-dt/tau), b = K*(1 - a),
    c = -b*u0; so (a, b, c) come from one lstsq and tau = -dt/ln(a), K = b/(1-a), u0 = -c/b.
    The measured duty (not the commanded one) is used as u, so the firmware's slew limit is
    part of the input rather than an error in the model.
    """
    u = np.abs(np.asarray(duty_pm, dtype=float))
    y = np.abs(np.asarray(speed_hz, dtype=float))
    if len(y) < 8:
        raise ValueError("step response too short to fit: record at least 8 samples")
    design = np.column_stack([y[:-1], u[:-1], np.ones(len(y) - 1)])
    (a, b, c), *_ = np.linalg.lstsq(design, y[1:], rcond=None)
    if not 0.0 < a < 1.0 or b <= 0.0:
        raise ValueError("the step response does not look like a first-order lag (no clear rise)")
    residual = y[1:] - design @ np.array([a, b, c])
    return FirstOrder(
        float(b / (1.0 - a)), float(-dt_s / np.log(a)), float(-c / b), float(np.sqrt(np.mean(residual**2)))
    )


def simc_pi(gain_hz_per_pm, tau_s, delay_s, closed_loop_tau_s):
    """PI gains for a first-order-plus-delay plant by Skogestad's SIMC rules.

    S. Skogestad, "Simple analytic rules for model reduction and PID controller tuning",
    J. Process Control 13 (2003) 291-309:  Kc = tau / (K * (tau_c + theta)),
    tau_I = min(tau, 4 * (tau_c + theta)); in the firmware's parallel form kp = Kc and
    ki = Kc / tau_I. With K in Hz per permille, kp is in permille/Hz and ki in permille/(Hz*s).
    """
    kp = tau_s / (gain_hz_per_pm * (closed_loop_tau_s + delay_s))
    tau_i = min(tau_s, 4.0 * (closed_loop_tau_s + delay_s))
    return float(kp), float(kp / tau_i)


def weighted_pi(gain_hz_per_pm, tau_s, delay_s, closed_loop_tau_s, setpoint_weight):
    """PI gains for the firmware's loop: feed-forward + kp on (b*r - y) + ki on (r - y).

    kp is SIMC's (simc_pi). The integral gain must do more than SIMC asks: with setpoint
    weight b < 1 the P term acts on b*r - y, so after a SPIN step it pulls the duty down by
    kp*(1 - b)*r at the target, which only the integrator can make up. For the plant
    tau*y' = K*(u - u0) - y with the feed-forward supplying r's duty, the integral ends at
    ki * integral(e dt) = kp*(1 - b)*r. Making that area r*T, with T = tau / (1 + K*kp) the
    time constant of the loop closed by P (and feed-forward) alone, gives
        ki = kp * (1 - b) * (1 + K*kp) / tau :
    the speed comes in on the P loop's own time scale; less ki leaves a slow creep to the
    target, more overshoots (the error has to turn negative to return the extra area). SIMC's
    kp / tau_I stays the floor (feed-forward error, load; b near 1).
    """
    kp, ki_simc = simc_pi(gain_hz_per_pm, tau_s, delay_s, closed_loop_tau_s)
    loop_tau = tau_s / (1.0 + gain_hz_per_pm * kp)
    return kp, max(ki_simc, kp * (1.0 - setpoint_weight) / loop_tau)


def steady_mean(values, tail_fraction=0.5):
    """Mean and standard deviation of the last `tail_fraction` of a settled recording."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        raise ValueError("no samples recorded: is telemetry on (`rig config get tel_ms`)?")
    tail = values[-max(1, int(round(values.size * tail_fraction))) :]
    return float(np.mean(tail)), float(np.std(tail))
