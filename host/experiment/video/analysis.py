"""`analyse(path)`: one shot's video in, distance to the 2nd bounce, bounces and spin out (a plain result)."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from spinrig.host.base.errors import BadInput, NotMeasured
from spinrig.host.experiment.video import bounces as bounce_fit
from spinrig.host.experiment.video import calibration
from spinrig.host.experiment.video.decode import PHONE_FPS_BELOW, cv2_module, open_video, refuse_still
from spinrig.host.experiment.video.spin import COVERAGE as SPIN_COVERAGE
from spinrig.host.experiment.video.spin import fit_rate, marker_angle
from spinrig.host.experiment.video.track import track
from spinrig.sim.params import DEFAULTS, PLUS_MINUS

BALL_RADIUS_M = DEFAULTS["radius"]  # the sim's ball and its uncertainty
BALL_RADIUS_UNC_M = PLUS_MINUS["radius"]
G = DEFAULTS["g"]
CONTACT_TIME_S = DEFAULTS["contact_time"]  # gravity's share of the normal impulse
ORIGIN_REST_PX = 0.1  # the resting ball's centroid, averaged over its whole silhouette
ORIGIN_GIVEN_PX = 0.5  # a clicked --origin
ORIGIN_SEEN_PX = 2.0  # a moving ball's fitted place (and, on top, a frame's flight for the release)
# the first flight's rms distance from its fitted curve beyond which it holds a bounce (a good track: 0.3-0.4 px)
SMOOTH_FLIGHT_PX = 1.5
SMOOTH_FLIGHT_RADII = 0.3
ROLLING_SLIP_MPS = 0.1  # slower slip after a bounce: the ball reached rolling, friction is a lower bound


@dataclass
class VideoResult:
    """Everything measured from one video; None where it could not be measured (see warnings)."""

    file: str
    fps: float
    fps_source: str  # container | --fps
    frames: int
    width: int
    height: int
    scale_px_per_m: float
    scale_source: str  # ruler | scale | ball
    ball_radius_px: float
    origin_px: list
    origin_source: str  # rest | --origin | frame-0 (moving from the first frame) | first-seen
    launch_frame: int | None
    launch_speed_mps: float | None
    launch_angle_deg: float | None
    spin_hz: float | None
    spin_unc_hz: float | None
    spin_after_hz: float | None
    spin_after_unc_hz: float | None
    first_bounce_m: float | None
    first_bounce_unc_m: float | None
    second_bounce_m: float | None
    second_bounce_unc_m: float | None
    bounces: list
    warnings: list
    analysis_s: float
    details: dict = field(default_factory=dict, repr=False)  # arrays for --plot and --track, not in JSON

    def to_dict(self):
        doc = asdict(self)
        doc.pop("details")
        return doc


def _fps(info, fps, warnings):
    if fps is not None:
        if not (fps > 0 and math.isfinite(fps)):
            raise BadInput("--fps: give the camera's frame rate, more than 0 (e.g. 240)")
        return float(fps), "--fps"
    rate = info.container_fps
    if not (rate > 0 and math.isfinite(rate)):
        raise BadInput(f"{info.path}: the file gives no frame rate: give the camera's with --fps (e.g. --fps 240)")
    if rate < PHONE_FPS_BELOW:
        warnings.append(
            f"the file says {rate:g} fps: a phone's slow motion is often stored so; "
            "give the capture rate with --fps (e.g. --fps 240) or every speed and spin is off"
        )
    return rate, "container"


def _calibration(ruler, ruler_m, scale, radius_px, warnings):
    if ruler is not None:
        return calibration.from_ruler(ruler, ruler_m)
    if scale is not None:
        return calibration.from_scale(scale)
    cal = calibration.from_ball(radius_px, BALL_RADIUS_M, BALL_RADIUS_UNC_M)
    warnings.append(
        f"no --ruler or --scale: the scale ({cal.px_per_m:.1f} px/m) is estimated from the ball's "
        f"{2 * BALL_RADIUS_M * 1000:.0f} mm diameter, +-{100 * cal.rel_unc:.1f} %: give --ruler for millimetres"
    )
    return cal


def _launch(t, u, v, t_first, t_end, period):
    """(t0, (u', v') px/s at t0, (u poly, v poly in t - t0, t0, last time), rms residual px): the release.

    Cubics in time through the whole first flight (drag and lift bend it slowly) that both pass
    through the origin at the same release time, the time that fits best.
    """
    pick = (t > t_first) & (t < t_end)
    if pick.sum() < 8:
        return None
    ts, us, vs = t[pick], u[pick], v[pick]

    def solve(t0):
        tau = ts - t0
        x = np.stack([tau, tau**2, tau**3], axis=1)
        cu, *_ = np.linalg.lstsq(x, us, rcond=None)
        cv, *_ = np.linalg.lstsq(x, vs, rcond=None)
        return cu, cv, float(((x @ cu - us) ** 2).sum() + ((x @ cv - vs) ** 2).sum())

    best = minimize_scalar(lambda t0: solve(t0)[2], bounds=(t_first - 3.0 * period, ts[0]), method="bounded")
    t0 = float(best.x)
    cu, cv, ssr = solve(t0)
    rms = math.sqrt(ssr / len(ts))
    # as polynomials in (t - t0), highest power first, for drawing
    pu, pv = np.r_[cu[::-1], 0.0], np.r_[cv[::-1], 0.0]
    return t0, (cu[0], cv[0]), (pu, pv, t0, ts[-1]), rms


def _moving_origin(t, u, v, t_bounce, first_seen, period):
    """((du, dv) px, uncertainty px, source) of the origin for a ball never seen at rest.

    The ball already moving in the first frame (which is the scene, so it is first seen in the
    next): its place in that first frame, from cubics through the first flight (u, v are from
    where it was first seen); seen first later: its fitted place then. The release may have been
    up to a frame before, so the uncertainty is at least one frame's flight. None when the first
    flight has too few frames to fit.
    """
    pick = t < t_bounce - 2 * period
    if pick.sum() < 8:
        return None
    t_origin = 0.0 if first_seen <= 1 else first_seen * period
    pu, pv = np.polyfit(t[pick], u[pick], 3), np.polyfit(t[pick], v[pick], 3)
    speed = math.hypot(np.polyval(np.polyder(pu), t_origin), np.polyval(np.polyder(pv), t_origin))
    unc = math.hypot(ORIGIN_SEEN_PX, speed * period)
    shift = (float(np.polyval(pu, t_origin)), float(np.polyval(pv, t_origin)))
    return shift, unc, "frame-0" if first_seen <= 1 else "first-seen"


def _back_down(t, v, found, n, period):
    """When the ball, after bounce n - 1 (found), was back down at its contact level with the clip
    going on a few frames more (a bounce there too shallow to find); None otherwise."""
    if n < 2 or len(found) < n - 1:
        return None
    j = found[n - 2]
    after = t > t[j] + 4 * period
    if not after.any():
        return None
    top = int(np.argmax(np.where(after, v, -np.inf)))
    down = np.flatnonzero((t > t[top]) & (v < v[j] + 1.0))
    if v[top] - v[j] < 2.0 or not len(down) or t[-1] - t[down[0]] < 4 * period:
        return None
    return float(t[down[0]])


def _spin(tr, frames_idx, t, radius_px, forward_sign):
    angles, elong = [], []
    for i in frames_idx:
        crop, _ = tr.crops[i]
        centre = (tr.x[i] - crop.box[0], tr.y[i] - crop.box[1])
        a, e = marker_angle(crop.pixels, centre, radius_px)
        angles.append(a)
        elong.append(e)
    return fit_rate(frames_idx, t, angles, elong, forward_sign)


def _slip(vx, vx_unc, spin):
    """(u, standard uncertainty) of the contact point's speed u = v_x - R omega (m/s, omega > 0
    topspin); (None, None) without the spin. vx_unc holds the fit's and the scale's share."""
    if spin is None or spin.hz is None:
        return None, None
    r_omega = 2 * math.pi * BALL_RADIUS_M
    return vx - r_omega * spin.hz, math.hypot(vx_unc, r_omega * spin.unc_hz / SPIN_COVERAGE)


def mu_kind(mu, slip_in, slip_out):
    """What mu = |dv_x| / (dv_y + g t_contact) is, from the slips (u, uncertainty) before and after.

    "sliding": the slip kept its sign and stayed clear of zero (ROLLING_SLIP_MPS and twice its
    uncertainty), so friction acted throughout the contact and mu is the friction coefficient;
    "lower_bound": the contact point stopped (the ball rolled or gripped, or its slip reversed),
    so friction stopped early and the coefficient is at least mu; "unknown": a spin before or
    after the bounce was not measured.
    """
    if mu is None or slip_in[0] is None or slip_out[0] is None:
        return "unknown"
    clear = lambda u, unc: abs(u) > max(ROLLING_SLIP_MPS, SPIN_COVERAGE * unc)  # noqa: E731
    if clear(*slip_in) and clear(*slip_out) and (slip_in[0] > 0) == (slip_out[0] > 0):
        return "sliding"
    return "lower_bound"


def _bounce_doc(fit, cal, spin_in, spin_out, number, warnings):
    s = cal.px_per_m
    vx_in, vy_in = fit.v_in[0] / s, fit.v_in[1] / s
    vx_out, vy_out = fit.v_out[0] / s, fit.v_out[1] / s
    e_y = -vy_out / vy_in if vy_in < 0 else None
    mu = abs(vx_out - vx_in) / (vy_out - vy_in + G * CONTACT_TIME_S) if vy_out > vy_in else None
    vx_unc = [math.hypot(fit.vx_unc[n] / s, vx * cal.rel_unc) for n, vx in enumerate((vx_in, vx_out))]
    slip_in, slip_out = _slip(vx_in, vx_unc[0], spin_in), _slip(vx_out, vx_unc[1], spin_out)
    kind = mu_kind(mu, slip_in, slip_out)
    if kind == "lower_bound":
        warnings.append(
            f"bounce {number}: the ball stopped sliding (slip {slip_in[0]:+.2f} m/s in, {slip_out[0]:+.2f} out), "
            f"so friction stopped early: mu >= {mu:.3f}, a lower bound"
        )
    elif kind == "unknown" and mu is not None and slip_in[0] is not None:
        warnings.append(
            f"bounce {number}: the spin after it was not measured, so mu {mu:.3f} may be a lower bound "
            "(it is the friction coefficient only if the ball slid throughout)"
        )
    return dict(
        t_s=fit.t_s,
        x_m=None,
        vx_in=vx_in,
        vy_in=vy_in,
        vx_out=vx_out,
        vy_out=vy_out,
        e_y=e_y,
        mu=mu,
        mu_kind=kind,
        spin_out_hz=spin_out.hz if spin_out else None,
        slip_in_mps=slip_in[0],
        slip_out_mps=slip_out[0],
        unc_m=None,
    )


def analyse(path, *, fps=None, ruler=None, ruler_m=None, scale=None, origin=None) -> VideoResult:
    """Measures one shot's video (see host/EXPERIMENT.md, "Measuring a shot from video")."""
    cv2 = cv2_module()
    threads = cv2.getNumThreads()
    # OpenCV's own threads only cost on these small images, and the decoder's threads want the cores
    cv2.setNumThreads(1)
    try:
        return _analyse(path, fps=fps, ruler=ruler, ruler_m=ruler_m, scale=scale, origin=origin)
    finally:
        cv2.setNumThreads(threads)


def _analyse(path, *, fps, ruler, ruler_m, scale, origin) -> VideoResult:
    start = time.perf_counter()
    warnings = []
    if ruler is not None and scale is not None:
        raise BadInput("give either --ruler (with --ruler-m) or --scale, not both")
    if ruler is not None:  # refuse a bad calibration before decoding anything
        if ruler_m is None:
            raise BadInput("--ruler needs --ruler-m: the distance in metres between the two points")
        calibration.from_ruler(ruler, ruler_m)
    if scale is not None:
        calibration.from_scale(scale)
    cap, info, first = open_video(path)
    try:
        rate, fps_source = _fps(info, fps, warnings)
        tr = track(cap, first)
    finally:
        cap.release()
    refuse_still(info.path, tr.n_frames)
    seen = np.isfinite(tr.x)
    if not seen.any():
        raise NotMeasured(
            f"{info.path}: no moving ball found in any of its {tr.n_frames} frames: "
            "film from a fixed tripod with the whole flight in view"
        )
    whole = seen & ~tr.partial
    if not whole.any():
        raise NotMeasured(f"{info.path}: the ball is never seen whole: keep the whole flight in the picture")
    radius_px = tr.rest_radius_px or float(np.median(np.sqrt(tr.area[whole] / np.pi)))
    cal = _calibration(ruler, ruler_m, scale, radius_px, warnings)

    if origin is not None:
        ox, oy = (float(v) for v in origin)
        origin_source, origin_unc = "--origin", ORIGIN_GIVEN_PX
    elif tr.rest_px is not None and tr.launch_frame and tr.launch_frame > 1:
        (ox, oy), origin_source, origin_unc = tr.rest_px, "rest", ORIGIN_REST_PX
    else:
        first_seen = int(np.flatnonzero(whole)[0])
        ox, oy = tr.x[first_seen], tr.y[first_seen]
        origin_source, origin_unc = "first-seen", ORIGIN_SEEN_PX
    idx = np.flatnonzero(whole)
    cal = cal.toward(tr.x[idx[-1]] - tr.x[idx[0]])
    t = idx / rate
    u, v = cal.along(tr.x[idx] - ox, tr.y[idx] - oy)
    period = 1.0 / rate
    t_first = (tr.launch_frame or 0) / rate

    found = bounce_fit.candidates(t, v, radius_px)
    if origin_source == "first-seen":
        moved = _moving_origin(t, u, v, t[found[0]] if found else math.inf, first_seen, period)
        if moved is not None:
            (du, dv), origin_unc, origin_source = moved
            ox += du * cal.forward[0] + dv * cal.up[0]
            oy += du * cal.forward[1] + dv * cal.up[1]
            u, v = u - du, v - dv
            flown = math.sqrt(origin_unc**2 - ORIGIN_SEEN_PX**2) / cal.px_per_m * 1000
            where = "in the first frame" if origin_source == "frame-0" else f"at frame {first_seen}, first seen"
            warnings.append(
                f"the ball was not seen at rest in the launcher: distances are from where it was {where} "
                f"(fitted), not from the launcher, +-{flown:.0f} mm (a frame's flight) for when it left: "
                "start recording with the ball at rest in the launcher"
            )
        else:
            warnings.append("the ball was not seen at rest in the launcher: distances are from where it was first seen")
    fits, lost = [], []
    lo = t_first + 0.5 * period
    for n, j in enumerate(found[:2]):
        hi = 0.5 * (t[j] + t[found[n + 1]]) if n + 1 < len(found) else math.inf
        hi = min(hi, bounce_fit.landing(t, v, j))  # an unfound next bounce: not fitted across either
        gap = bounce_fit.gap_periods(t, j)
        if gap > bounce_fit.MAX_GAP_PERIODS:
            fits.append(None)
            lost.append((n + 1, gap))
        else:
            fits.append(bounce_fit.fit(t, u, v, j, lo, hi))
        lo = 0.5 * (t[j] + t[found[n + 1]]) if n + 1 < len(found) else lo
    while len(fits) < 2:
        fits.append(None)
    # each contact's time: fitted, else the track's lowest point there (within the gap: a few frames)
    contact = []
    for n, f in enumerate(fits):
        if f is not None:
            contact.append((f.t_s, 1.5 * period))
        elif n < len(found):
            contact.append((t[found[n]], (bounce_fit.gap_periods(t, found[n]) + 2.5) * period))
        else:
            contact.append((math.inf, 0.0))
    contact.append((t[found[2]], 1.5 * period) if len(found) > 2 else (math.inf, 0.0))
    last_seen = int(np.flatnonzero(seen)[-1])
    left_frame = tr.partial[last_seen] or last_seen < tr.n_frames - 2
    for n, f in enumerate(fits, 1):
        if f is None:
            gone = next((g for m, g in lost if m == n), None)
            if gone is not None:
                warnings.append(
                    f"bounce {n} not measured: the ball was lost for {gone:.0f} frames at the contact "
                    f"({contact[n - 1][0]:.3f} s); nothing is fitted across it: film with more light or "
                    "more contrast between the ball and the court"
                )
            elif n <= len(found):
                warnings.append(
                    f"bounce {n} not measured: too few frames either side of the contact at "
                    f"{contact[n - 1][0]:.3f} s; nothing is fitted across it"
                )
            elif _back_down(t, v, found, n, period) and not left_frame:
                warnings.append(
                    f"bounce {n} not found: the ball was back on the court at {_back_down(t, v, found, n, period):.3f} s "
                    f"with the clip going on, but rose too little after it to be seen at this resolution "
                    f"({info.height} px high): film closer or at a higher resolution"
                )
            elif left_frame:
                warnings.append(
                    f"the ball left the frame at {last_seen / rate:.3f} s before bounce {n} (or right after it): "
                    "widen the view or move the camera back"
                )
            else:
                warnings.append(
                    f"bounce {n} not seen: the clip ends at {(tr.n_frames - 1) / rate:.3f} s with the ball "
                    "still in view: record longer"
                )
            break

    (t_b1, margin1), (t_b2, margin2), (t_b3, margin3) = contact[:3]
    launch = _launch(t, u, v, t_first, t_b1 - (period if fits[0] else margin1), period)
    speed = angle = None
    crossed = launch is not None and launch[3] > max(SMOOTH_FLIGHT_PX, SMOOTH_FLIGHT_RADII * radius_px)
    if crossed:
        warnings.append(
            f"the first flight does not follow one smooth curve (it strays {launch[3]:.1f} px from it): "
            "a bounce in it was not found, so the launch and spin are not measured rather than fitted across it"
        )
        launch = None
    if launch is not None:
        speed = math.hypot(*launch[1]) / cal.px_per_m
        angle = math.degrees(math.atan2(launch[1][1], launch[1][0]))
    elif not crossed:
        warnings.append("too few frames of the first flight to measure the launch")

    # the first frame after the release (the first to differ may be later: a small move hides in noise)
    launch_frame = tr.launch_frame
    if launch is not None and origin_source == "rest":
        launch_frame = min(tr.launch_frame, int(math.floor(launch[0] * rate)) + 1)
    forward_sign = 1.0 if cal.forward[0] >= 0 else -1.0
    in_flight1 = (t > t_first + period) & (t < t_b1 - margin1)
    if crossed:
        in_flight1[:] = False
    spin1 = _spin(tr, idx[in_flight1], t[in_flight1], radius_px, forward_sign)
    spin2 = spin3 = None
    if fits[0]:  # each flight between two contacts, never across one
        in_flight2 = (t > t_b1 + margin1) & (t < t_b2 - margin2)
        spin2 = _spin(tr, idx[in_flight2], t[in_flight2], radius_px, forward_sign)
    if fits[1]:  # after the 2nd bounce, up to a 3rd: whether the ball slid through the 2nd
        in_flight3 = (t > t_b2 + margin2) & (t < t_b3 - margin3)
        spin3 = _spin(tr, idx[in_flight3], t[in_flight3], radius_px, forward_sign)
    if spin1.hz is None and not crossed:
        warnings.append(f"spin not measured: {spin1.why} (draw a black line around the ball)")

    bounce_docs = []
    spins = (spin1, spin2, spin3)
    distance_unc = []
    for n, f in enumerate(fits):
        if f is None:
            break
        doc = _bounce_doc(f, cal, spins[n], spins[n + 1], n + 1, warnings)
        x_m = f.u_px / cal.px_per_m
        doc["x_m"] = x_m
        doc["unc_m"] = math.hypot(math.hypot(f.u_unc_px, origin_unc) / cal.px_per_m, x_m * cal.rel_unc)
        bounce_docs.append(doc)
        distance_unc.append(doc["unc_m"])
    d = [b["x_m"] for b in bounce_docs] + [None, None]
    unc = distance_unc + [None, None]
    return VideoResult(
        file=str(info.path),
        fps=rate,
        fps_source=fps_source,
        frames=tr.n_frames,
        width=info.width,
        height=info.height,
        scale_px_per_m=cal.px_per_m,
        scale_source=cal.method,
        ball_radius_px=radius_px,
        origin_px=[float(ox), float(oy)],
        origin_source=origin_source,
        launch_frame=launch_frame,
        launch_speed_mps=speed,
        launch_angle_deg=angle,
        spin_hz=spin1.hz,
        spin_unc_hz=spin1.unc_hz,
        spin_after_hz=spin2.hz if spin2 else None,
        spin_after_unc_hz=spin2.unc_hz if spin2 else None,
        first_bounce_m=d[0],
        first_bounce_unc_m=unc[0],
        second_bounce_m=d[1],
        second_bounce_unc_m=unc[1],
        bounces=bounce_docs,
        warnings=warnings,
        analysis_s=time.perf_counter() - start,
        details=dict(
            track=tr, calibration=cal, t=t, u=u, v=v, index=idx, fits=fits, spins=(spin1, spin2, spin3), launch=launch
        ),
    )
