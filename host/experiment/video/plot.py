"""The one picture a person checks a video measurement by: the track on a frame, the fits, the marker's angle."""

from __future__ import annotations

import numpy as np

from spinrig.host.experiment.video import bounces as bounce_fit
from spinrig.host.experiment.video.export import mu_text


def _image_points(cal, origin, u, v):
    f, up = cal.forward, cal.up
    return origin[0] + u * f[0] + v * up[0], origin[1] + u * f[1] + v * up[1]


def plot(result, path):
    """Writes the PNG: the first frame with track, fitted flights and bounces; marker angle with its fit."""
    from spinrig.sim.plots import _pyplot

    plt = _pyplot()
    d = result.details
    tr, cal = d["track"], d["calibration"]
    frame = tr.first_frame[:, :, ::-1]
    h, w = frame.shape[:2]
    total = 12 * h / w * 0.72 + 2.6  # figure height in inches: the frame, then a 2.6 in strip below
    fig = plt.figure(figsize=(12, total), dpi=110)
    ax = fig.add_axes([0.01, 2.7 / total, 0.98, 1 - 3.0 / total])
    ax.imshow(frame)
    ax.set_axis_off()
    origin = result.origin_px
    ax.plot(tr.x, tr.y, ".", ms=2.5, color="#00e5ff", label="track (ball centre per frame)")
    ax.plot(*origin, "+", ms=14, mew=2, color="white", label=f"origin ({result.origin_source})")
    if d["launch"] is not None:
        _, _, (pu, pv, t0, t_end), _ = d["launch"]
        tau = np.linspace(0.0, t_end - t0, 100)
        ax.plot(*_image_points(cal, origin, np.polyval(pu, tau), np.polyval(pv, tau)), "-", lw=1.2, color="#ff9800")
    for n, fit in enumerate(d["fits"], 1):
        if fit is None:
            continue
        ts = np.linspace(fit.t_s - bounce_fit.WINDOW_S, fit.t_s + bounce_fit.WINDOW_S, 120)
        u, v = bounce_fit.evaluate(fit.coef, fit.t_s, ts)
        ax.plot(
            *_image_points(cal, origin, u, v), "-", lw=1.5, color="#ff3d00", label="fitted flights" if n == 1 else None
        )
        bx, by = _image_points(cal, origin, fit.u_px, fit.v_px)
        metres = result.bounces[n - 1]["x_m"]
        ax.plot(bx, by, "o", ms=9, mfc="none", mew=2, color="#ffea00", label="bounce points" if n == 1 else None)
        ax.annotate(
            f"{n}: {metres:.3f} m",
            (bx, by),
            xytext=(0, -28),
            textcoords="offset points",
            ha="center",
            color="#ffea00",
            fontsize=11,
            weight="bold",
        )
    ax.legend(loc="upper right", fontsize=9, framealpha=0.6)
    spin = f"{result.spin_hz:+.2f} ± {result.spin_unc_hz:.2f} Hz" if result.spin_hz is not None else "not measured"
    second = (
        f"{result.second_bounce_m:.4f} ± {result.second_bounce_unc_m:.4f} m" if result.second_bounce_m else "not seen"
    )
    fig.suptitle(f"{result.file}: 2nd bounce {second}, spin {spin}", fontsize=11, y=0.995)

    axa = fig.add_axes([0.07, 0.45 / total, 0.55, 1.9 / total])
    flights = zip(("flight 1", "after bounce 1", "after bounce 2"), d["spins"], ("#1565c0", "#2e7d32", "#ef6c00"))
    for label, fit, colour in flights:
        if fit is None or fit.hz is None:
            continue
        axa.plot(fit.t, np.degrees(fit.angles), ".", ms=3, color=colour)
        axa.plot(
            fit.t,
            np.degrees(fit.slope * fit.t + fit.intercept),
            "-",
            lw=1,
            color=colour,
            label=f"{label}: {fit.hz:+.3f} ± {fit.unc_hz:.3f} Hz",
        )
    axa.set_xlabel("t (s)")
    axa.set_ylabel("marker angle (°)")
    axa.grid(alpha=0.3)
    if axa.get_legend_handles_labels()[0]:
        axa.legend(fontsize=8)
    lines = [
        f"scale {result.scale_px_per_m:.1f} px/m ({result.scale_source})",
        f"fps {result.fps:g} ({result.fps_source})",
    ]
    if result.launch_speed_mps is not None:
        lines.append(f"launch {result.launch_speed_mps:.3f} m/s at {result.launch_angle_deg:+.1f}°")
    for n, b in enumerate(result.bounces, 1):
        e = f"{b['e_y']:.3f}" if b["e_y"] is not None else "-"
        lines.append(f"bounce {n}: e_y {e}, mu {mu_text(b)}")
    fig.text(0.67, 1.9 / total, "\n".join(lines), fontsize=10, va="top", family="monospace")
    fig.savefig(path)
    plt.close(fig)
