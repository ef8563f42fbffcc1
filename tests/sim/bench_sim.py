"""`make bench-sim`: speed and accuracy of spinrig.sim, all measured in one run; last line one JSON object.

single_ms       median wall time of one predict(10) (default model and profile), ms
sweep_10k_s     predict_many over 10 000 spins, s (median of 5)
mc_1k_s         uncertainty(10, method="mc", n=1000), s (median of 7)
cli_predict_s   `rig predict 10 --json` as a process, s (median of 5)
speedup_vs_naive  a student-style per-step Python loop, explicit Euler at dt = 1e-5 s (below), / single_ms
max_error_m     largest |distance - converged reference| over a dense spin grid with jittered
                parameters, every physics model and aero set (sim/reference.py: DOP853, 1e-12)
vacuum_error_m  |first contact - speed sqrt(2 (height - radius) / g)| with rho = 0
naive_error_m   the naive loop's own error at 10 Hz, for scale
"""

import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from spinrig import sim
from spinrig.sim import reference
from spinrig.sim.aero import AERO
from spinrig.sim.params import DEFAULTS


def naive_distance(spin_hz, p, dt=1e-5):
    """The baseline: the loop of a student program, laid out like the essay's own (Appendix 2):
    coefficient and acceleration functions called every step, the state kept in lists, explicit
    Euler at a fixed dt, stop at the first step below the ground; the same physics as `slide`.
    """
    radius, g = p["radius"], p["g"]
    constant = p["rho"] * math.pi * radius**2 / (2 * p["mass"])

    def coefficients(speed, omega):
        s = radius * abs(omega) / speed
        if s == 0:
            return 0.508, 0.0
        return 0.508 + 1 / (22.503 + 4.196 / s**2.5) ** 0.4, 1 / (2.022 + 0.981 / s)

    def acceleration_x(vx, vy, speed, cd, cl, sigma):
        return -constant * speed * (cd * vx + sigma * cl * vy)

    def acceleration_y(vx, vy, speed, cd, cl, sigma):
        return constant * speed * (sigma * cl * vx - cd * vy) - g

    kick = p["launch_vy_per_hz"] * spin_hz + p["launch_vy_per_hz2"] * spin_hz * abs(spin_hz)
    xs, ys, vxs, vys = [0.0], [p["height"]], [p["speed"]], [-kick]
    omega = 2 * math.pi * spin_hz
    for flight in (1, 2):
        while True:
            vx, vy = vxs[-1], vys[-1]
            speed = math.sqrt(vx**2 + vy**2)
            cd, cl = coefficients(speed, omega)
            sigma = 1 if omega < 0 else -1
            xs.append(xs[-1] + vx * dt)
            ys.append(ys[-1] + vy * dt)
            vxs.append(vx + acceleration_x(vx, vy, speed, cd, cl, sigma) * dt)
            vys.append(vy + acceleration_y(vx, vy, speed, cd, cl, sigma) * dt)
            if ys[-1] <= radius and vys[-1] < 0:
                break
        if flight == 1:  # the slide bounce
            vx, vy = vxs[-1], vys[-1]
            jf = p["mu"] * ((1 + p["e_y"]) * abs(vy) + g * p["contact_time"])
            slip = math.copysign(1.0, vx - radius * omega)
            vxs.append(vx - slip * jf)
            vys.append(p["e_y"] * abs(vy))
            omega += slip * jf / (p["k"] * radius)
            xs.append(xs[-1])
            ys.append(ys[-1])
    return xs[-1]


def _median_time(call, repeat, number=1):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            call()
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times)


def accuracy(n=240, seed=2024):
    """Max |error| (m) of predict_many and predict against the reference, jittered parameters."""
    rng = np.random.default_rng(seed)
    spins = np.linspace(-16, 16, n) + rng.uniform(-0.06, 0.06, n)
    jitter = {
        "mass": (0.055, 0.059),
        "radius": (0.032, 0.033),
        "rho": (1.0, 1.25),
        "height": (0.9, 1.1),
        "speed": (4.0, 6.0),
        "angle_deg": (-3.0, 3.0),
        "launch_vy_per_hz": (0.0, 0.06),
        "launch_vy_per_hz2": (0.0, 0.006),
        "e_y": (0.55, 0.65),
        "mu": (0.3, 0.7),
        "e_x": (0.0, 0.5),
        "k": (0.55, 0.67),
    }
    lanes = {k: rng.uniform(a, b, n) for k, (a, b) in jitter.items()}
    worst = 0.0
    for i, model in enumerate(("slide", "roll", "grip")):
        for aero in AERO:
            batch = sim.predict_many(spins, model=model, aero=aero, profile="physics", **lanes)
            for j in range(i, n, 3):  # every third lane per model: all spins, all models
                p = {**DEFAULTS, **{k: float(v[j]) for k, v in lanes.items()}}
                x2 = reference.distance(float(spins[j]), p, model, aero)[1]
                single = sim.predict(float(spins[j]), model=model, aero=aero, profile="physics", **p).distance_m
                worst = max(worst, abs(batch.distance_m[j] - x2), abs(single - x2))
    return worst


def main():
    rig = Path(sys.executable).with_name("rig")
    params = sim.load_profile("rig").values()
    sim.predict(10)
    # single predictions and the naive loop interleaved, so both see the same machine load
    singles, naives = [], []
    for _ in range(5):
        singles += [_median_time(lambda: sim.predict(10), repeat=1, number=100) for _ in range(9)]
        naives.append(_median_time(lambda: naive_distance(10.0, params), repeat=1))
    single_s, naive_s = statistics.median(singles), statistics.median(naives)
    spins = np.linspace(-16, 16, 10_000)
    sim.predict_many(spins)
    sweep_s = _median_time(lambda: sim.predict_many(spins), repeat=5)
    sim.uncertainty(10, method="mc", n=1000, seed=0)
    mc_s = _median_time(lambda: sim.uncertainty(10, method="mc", n=1000, seed=0), repeat=7)
    cli = []
    for _ in range(5):
        start = time.perf_counter()
        subprocess.run([str(rig), "predict", "10", "--json"], check=True, capture_output=True)
        cli.append(time.perf_counter() - start)
    naive = naive_distance(10.0, params)
    exact = reference.distance(10.0, params)[1]
    vacuum = sim.predict(0, profile="physics", rho=0.0).first_bounce_m
    closed = 5.0 * math.sqrt(2 * (1.0 - 0.0325) / 9.81)
    worst = accuracy()
    figures = {
        "single_ms": round(single_s * 1e3, 4),
        "sweep_10k_s": round(sweep_s, 4),
        "mc_1k_s": round(mc_s, 4),
        "cli_predict_s": round(statistics.median(cli), 3),
        "speedup_vs_naive": round(naive_s / single_s),
        "naive_ms": round(naive_s * 1e3, 1),
        "max_error_m": float(f"{worst:.2e}"),
        "vacuum_error_m": float(f"{abs(vacuum - closed):.2e}"),
        "naive_error_m": float(f"{abs(naive - exact):.2e}"),
    }
    for name, value in figures.items():
        print(f"{name:>18} {value}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
