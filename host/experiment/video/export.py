"""The per-frame track as CSV (`rig measure video --track`) and the result as one human-readable block."""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from spinrig.sim.params import sense

TRACK_FIELDS = ("frame", "t_s", "x_px", "y_px", "forward_m", "up_m", "radius_px", "partial", "marker_angle_deg")


def track_csv(result):
    """The per-frame track as CSV text (written by the command, so a refused write is one line)."""
    d = result.details
    tr, cal = d["track"], d["calibration"]
    ox, oy = result.origin_px
    angles = {}
    for fit in d["spins"]:
        if fit is not None and fit.hz is not None:
            angles.update(zip(fit.frames.tolist(), np.degrees(fit.angles).tolist()))
    f = io.StringIO(newline="")
    out = csv.writer(f)
    out.writerow(TRACK_FIELDS)
    for i in range(tr.n_frames):
        if not math.isfinite(tr.x[i]):
            continue
        u, v = cal.along(tr.x[i] - ox, tr.y[i] - oy)
        angle = angles.get(i)
        out.writerow(
            [
                i,
                f"{i / result.fps:.6f}",
                f"{tr.x[i]:.3f}",
                f"{tr.y[i]:.3f}",
                f"{float(u) / cal.px_per_m:.5f}",
                f"{float(v) / cal.px_per_m:.5f}",
                f"{math.sqrt(tr.area[i] / math.pi):.2f}",
                int(tr.partial[i]),
                "" if angle is None else f"{angle:.2f}",
            ]
        )
    return f.getvalue()


ORIGIN_TEXT = {
    "rest": "at rest",
    "--origin": "at --origin",
    "frame-0": "in the first frame",
    "first-seen": "first seen",
}


def _pm(value, unc, unit, digits):
    if value is None:
        return "not measured"
    return f"{value:.{digits}f} {unit} ± {unc:.{digits}f}" if unc is not None else f"{value:.{digits}f} {unit}"


def mu_text(bounce):
    """A bounce's mu as a person reads it: "0.389" (the ball slid throughout: the friction
    coefficient), "≥0.362" (it stopped sliding: a lower bound), "0.389?" (not known which), "-"."""
    mu = bounce.get("mu")
    if mu is None:
        return "-"
    kind = bounce.get("mu_kind")
    return f"{mu:.3f}" if kind == "sliding" else f"≥{mu:.3f}" if kind == "lower_bound" else f"{mu:.3f}?"


def summary(result):
    """The short block `rig measure video` prints."""
    r = result
    lines = [
        f"{r.file}: {r.frames} frames at {r.fps:g} fps ({r.fps_source}), {r.width}x{r.height}, "
        f"ball radius {r.ball_radius_px:.1f} px, scale {r.scale_px_per_m:.1f} px/m ({r.scale_source})",
        f"  2nd bounce  {_pm(r.second_bounce_m, r.second_bounce_unc_m, 'm', 4)}   from the ball's centre "
        f"{ORIGIN_TEXT.get(r.origin_source, r.origin_source)}",
        f"  1st bounce  {_pm(r.first_bounce_m, r.first_bounce_unc_m, 'm', 4)}",
    ]
    if r.spin_hz is not None:
        after = (
            f"; after the 1st bounce {r.spin_after_hz:+.2f} ± {r.spin_after_unc_hz:.2f} Hz"
            if r.spin_after_hz is not None
            else ""
        )
        lines.append(f"  spin        {r.spin_hz:+.3f} Hz ± {r.spin_unc_hz:.3f} ({sense(r.spin_hz)}){after}")
    else:
        lines.append("  spin        not measured")
    if r.launch_speed_mps is not None:
        lines.append(
            f"  launch      {r.launch_speed_mps:.3f} m/s at {r.launch_angle_deg:+.2f}° (frame {r.launch_frame})"
        )
    for n, b in enumerate(r.bounces, 1):
        e = f"{b['e_y']:.3f}" if b["e_y"] is not None else "-"
        lines.append(
            f"  bounce {n}    t {b['t_s']:.4f} s   v in ({b['vx_in']:+.2f}, {b['vy_in']:+.2f})  "
            f"out ({b['vx_out']:+.2f}, {b['vy_out']:+.2f}) m/s   e_y {e}   mu {mu_text(b)}"
        )
    lines += [f"  warning: {w}" for w in r.warnings]
    return "\n".join(lines)
