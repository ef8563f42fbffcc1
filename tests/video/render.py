"""Renders test videos of one shot: the sim's own trajectory seen side-on by a fixed camera.

A shaded felt ball with a white seam and a black marker great circle (its plane holds the spin
axis, or is tilted a few degrees off it) turns at the shot's spin; the scene is static: a wall,
the launcher, the court and a ruler on it marked every 10 cm. Exposure blur (sub-frame samples),
sensor noise and mains-light flicker (100 Hz brightness ripple) are applied. Encoders:

    h264   Debian's ffmpeg (libx264, yuv420p): OpenCV's wheel writes MPEG-4 part 2 ('mp4v') and
           MJPEG but cannot open an 'avc1' (H.264) writer, so raw frames are piped to ffmpeg
    mp4v   cv2.VideoWriter, MPEG-4 part 2 in .mp4
    mjpeg  cv2.VideoWriter, 'MJPG' in .avi

Frame i shows the ball at mid-exposure time t = i / fps (the analysis assumes the same).
`render(Shot(...), path)` writes the file and returns the truth: the bounce points, velocities,
spins, scale, origin and ruler pixels the analysis must find.

    python tests/video/render.py OUT.mp4 --spin -10 --height 720 --codec mjpeg
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from spinrig.sim import params as sim_params
from spinrig.sim.aero import coefficients, drag_constant
from spinrig.sim.bounce import LAWS
from spinrig.sim.flight import fly
from spinrig.sim.profiles import load_profile


@dataclass
class Shot:
    """One shot and how it is filmed; defaults are the essay's set-up at 1080p 240 fps."""

    spin_hz: float = -10.0
    model: str = "slide"
    speed: float = 5.0
    angle_deg: float = 0.0
    profile: str = "rig"  # the sim's parameter profile (rig: fitted to the essay's measurements)
    mu: float | None = None  # None: the profile's
    e_y: float | None = None
    width: int = 1920
    height: int = 1080
    fps: float = 240.0
    container_fps: float | None = None  # a phone's slow motion: the file says 30 fps
    duration_s: float = 1.5
    rest_s: float = 0.08  # the ball sits in the launcher before it moves
    px_per_m: float | None = None  # None: the flight to just past the 2nd bounce fills the frame
    roll_deg: float = 0.0  # camera rolled about its axis (positive: image turned clockwise)
    leftwards: bool = False  # the ball flies from right to left in the picture
    marker_tilt_deg: float = 3.0
    ball_bgr: tuple = (70, 225, 215)  # felt yellow-green
    wall_bgr: tuple = (120, 105, 95)
    court_bgr: tuple = (95, 120, 60)
    exposure_s: float = 1 / 1000
    noise_sigma: float = 2.0
    flicker: float = 0.04  # relative amplitude of the 100 Hz ripple
    codec: str = "h264"
    crf: int = 18
    ball: bool = True  # False: the scene alone
    fit_until_m: float | None = None  # frame width chosen to reach this far (default: 2nd bounce + 0.35 m)
    seed: int = 1
    extra: dict = field(default_factory=dict)


def _flights(shot: Shot):
    """[(t0, nodes, r_omega)] for the launch, after bounce 1 and after bounce 2, plus the bounces' truth."""
    overrides = {k: v for k, v in (("mu", shot.mu), ("e_y", shot.e_y), ("speed", shot.speed)) if v is not None}
    p = sim_params.resolve(load_profile(shot.profile).params, {**overrides, "angle_deg": shot.angle_deg})
    radius, g = p["radius"], p["g"]
    c = drag_constant(p["rho"], radius, p["mass"])
    co = coefficients("stepanek")
    law = LAWS[shot.model]
    r_omega = radius * 2 * math.pi * shot.spin_hz
    a = math.radians(p["angle_deg"])
    vy0 = p["speed"] * math.sin(a) - (p["launch_vy_per_hz"] + p["launch_vy_per_hz2"] * abs(shot.spin_hz)) * shot.spin_hz
    x, y, vx, vy = 0.0, p["height"], p["speed"] * math.cos(a), vy0
    t0 = shot.rest_s
    flights, bounces = [], []
    for _ in range(3):
        nodes = []
        x_end, vx_in, vy_in, dt = fly(x, y, vx, vy, r_omega, c, g, co, radius, nodes=nodes)
        flights.append((t0, nodes, r_omega))
        vx_out, vy_out, r_omega_out = law(
            vx_in, vy_in, r_omega, mu=p["mu"], e_y=p["e_y"], k=p["k"], g=g, contact_time=p["contact_time"], e_x=p["e_x"]
        )
        bounces.append(
            dict(
                t_s=t0 + dt,
                x_m=x_end,
                vx_in=vx_in,
                vy_in=vy_in,
                vx_out=vx_out,
                vy_out=vy_out,
                e_y=-vy_out / vy_in,
                spin_out_hz=r_omega_out / (2 * math.pi * radius),
            )
        )
        t0, x, y, vx, vy, r_omega = t0 + dt, x_end, radius, vx_out, vy_out, r_omega_out
    return flights, bounces, p


def _state(flights, t):
    """(x, y, spin angle in rad, world counter-clockwise) of the centre at time t."""
    first = flights[0]
    if t <= first[0]:
        x0, y0 = first[1][0][1], first[1][0][2]
        return x0, y0, 0.0
    angle = 0.0
    for t0, nodes, r_omega in flights:
        t_end = t0 + nodes[-1][0]
        omega_z = -r_omega / RADIUS  # topspin (r_omega > 0) turns clockwise for a ball flying +x
        if t <= t_end or (t0, nodes, r_omega) == flights[-1]:
            x, y = _hermite(nodes, min(t - t0, nodes[-1][0]))
            return x, y, angle + omega_z * (t - t0)
        angle += omega_z * (t_end - t0)
    raise AssertionError("unreachable")


def _hermite(nodes, s):
    for (t0, x0, y0, u0, v0), (t1, x1, y1, u1, v1) in zip(nodes, nodes[1:]):
        if s <= t1:
            break
    dt = t1 - t0
    q = (s - t0) / dt if dt > 0 else 0.0
    h00, h10, h01, h11 = (2 * q**3 - 3 * q**2 + 1, q**3 - 2 * q**2 + q, -2 * q**3 + 3 * q**2, q**3 - q**2)
    return h00 * x0 + h10 * dt * u0 + h01 * x1 + h11 * dt * u1, h00 * y0 + h10 * dt * v0 + h01 * y1 + h11 * dt * v1


RADIUS = sim_params.resolve({}, {})["radius"]


class Camera:
    """World metres (x forward, y up, origin on the ground below the release point) to pixels."""

    def __init__(self, shot: Shot, origin_px, px_per_m, launch_height):
        self.origin = np.asarray(origin_px, float)
        self.s = px_per_m
        self.h0 = launch_height
        self.dir = -1.0 if shot.leftwards else 1.0
        r = math.radians(shot.roll_deg)
        self.rot = np.array([[math.cos(r), -math.sin(r)], [math.sin(r), math.cos(r)]])

    def px(self, x, y):
        local = np.stack([self.dir * np.asarray(x, float), -(np.asarray(y, float) - self.h0)], axis=-1) * self.s
        return self.origin + local @ self.rot.T


def _scene(shot: Shot, cam: Camera, rng):
    """The static background (BGR uint8) and the ruler's 0 m and 3 m tick pixels."""
    w, h = shot.width, shot.height
    img = np.zeros((h, w, 3), np.float32)
    ys = np.linspace(0.0, 1.0, h)[:, None, None]
    img[:] = np.asarray(shot.wall_bgr, np.float32) * (0.8 + 0.35 * ys)
    blotches = cv2.GaussianBlur(rng.normal(0, 1, (h // 8, w // 8)).astype(np.float32), (0, 0), 3)
    img += cv2.resize(blotches, (w, h))[:, :, None] * 40

    def poly(points_m, bgr):
        pts = cam.px(*np.asarray(points_m, float).T)
        cv2.fillPoly(img, [np.round(pts * 16).astype(np.int32)], bgr, cv2.LINE_AA, shift=4)

    def line(a, b, bgr, width_px):
        pa, pb = cam.px(*a), cam.px(*b)
        cv2.line(
            img,
            tuple(np.round(pa * 16).astype(int)),
            tuple(np.round(pb * 16).astype(int)),
            bgr,
            width_px,
            cv2.LINE_AA,
            4,
        )

    far = 40.0
    poly([(-far, 0), (far, 0), (far, -far), (-far, -far)], tuple(float(c) for c in shot.court_bgr))
    line((-far, -0.30), (far, -0.30), (235, 235, 235), 5)  # a court line on the near side
    # launcher: a frame and two wheels behind the release point
    h0 = cam.h0
    back = -0.09
    poly([(back - 0.25, 0), (back - 0.20, 0), (back - 0.20, h0 - 0.15), (back - 0.25, h0 - 0.15)], (40, 40, 45))
    poly([(back - 0.30, h0 - 0.15), (back, h0 - 0.15), (back, h0 + 0.15), (back - 0.30, h0 + 0.15)], (55, 50, 50))
    for dy in (-0.08, 0.08):
        c = cam.px(back - 0.15, h0 + dy)
        cv2.circle(img, tuple(np.round(c).astype(int)), int(0.06 * cam.s), (25, 25, 25), -1, cv2.LINE_AA)
    # ruler tape on the court, in the plane of the flight, marked every 10 cm
    length = 5.0
    poly([(-0.05, 0), (length, 0), (length, -0.03), (-0.05, -0.03)], (225, 230, 235))
    for i in range(int(length * 10) + 1):
        tick = 0.03 if i % 10 == 0 else 0.015
        line((i / 10, 0), (i / 10, -tick), (20, 20, 20), 2 if i % 10 else 3)
    ruler = (cam.px(0.0, 0.0).tolist(), cam.px(3.0, 0.0).tolist())
    return np.clip(img, 0, 255).astype(np.uint8), ruler


def _ball_patch(shot, cam, states, box):
    """Colour sum and coverage of the ball over the exposure samples inside box (x0, y0, x1, y1)."""
    x0, y0, x1, y1 = box
    gx, gy = np.meshgrid(np.arange(x0, x1, dtype=np.float32), np.arange(y0, y1, dtype=np.float32))
    r = RADIUS * cam.s
    colour = np.zeros(gx.shape + (3,), np.float32)
    cover = np.zeros(gx.shape, np.float32)
    tilt = math.radians(shot.marker_tilt_deg)
    m = np.array([0.0, math.cos(tilt), math.sin(tilt)], np.float32)
    light = np.array([-0.45, -0.6, 0.66], np.float32)
    light /= np.linalg.norm(light)
    albedo = np.asarray(shot.ball_bgr, np.float32)
    roll = math.atan2(cam.rot[1, 0], cam.rot[0, 0])
    for x, y, angle in states:
        c = cam.px(x, y)
        dx, dy = (gx - c[0]) / r, (gy - c[1]) / r
        rr = dx * dx + dy * dy
        alpha = np.clip((1.0 - np.sqrt(rr)) * r + 0.5, 0.0, 1.0)
        nz = np.sqrt(np.clip(1.0 - rr, 0.0, 1.0))
        # the texture turns with the ball: image angle = -world angle (y down), mirrored when flying left
        theta = -angle * cam.dir + roll
        ct, st = math.cos(theta), math.sin(theta)
        bx, by = ct * dx + st * dy, -st * dx + ct * dy
        marker = np.abs(bx * m[0] + by * m[1] + nz * m[2]) < 0.05
        seam = np.abs(bx * bx - nz * nz + 0.45 * by) < 0.035
        shade = 0.35 + 0.75 * np.clip(dx * light[0] + dy * light[1] + nz * light[2], 0.0, None)
        base = np.where(marker[..., None], np.float32(18), np.where(seam[..., None], np.float32(245), albedo))
        colour += (base * shade[..., None]) * alpha[..., None]
        cover += alpha
    n = len(states)
    return colour / n, cover / n


class _Writer:
    def __init__(self, shot: Shot, path: Path):
        fps = shot.container_fps or shot.fps
        size = (shot.width, shot.height)
        self.proc = self.cv = None
        if shot.codec == "h264":
            if not shutil.which("ffmpeg"):
                raise RuntimeError("ffmpeg not found: run `make setup` (installs Debian's ffmpeg for H.264)")
            cmd = [
                "ffmpeg",
                "-loglevel",
                "error",
                "-y",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "bgr24",
                "-s",
                f"{size[0]}x{size[1]}",
            ]
            cmd += ["-r", f"{fps:g}", "-i", "-", "-c:v", "libx264", "-preset", "veryfast", "-crf", str(shot.crf)]
            cmd += ["-pix_fmt", "yuv420p", str(path)]
            self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE)
        else:
            fourcc = {"mjpeg": "MJPG", "mp4v": "mp4v"}[shot.codec]
            self.cv = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, size)
            if not self.cv.isOpened():
                raise RuntimeError(f"OpenCV cannot write {shot.codec} to {path}")

    def write(self, frame):
        if self.proc:
            self.proc.stdin.write(frame.tobytes())
        else:
            self.cv.write(frame)

    def close(self):
        if self.proc:
            self.proc.stdin.close()
            if self.proc.wait():
                raise RuntimeError("ffmpeg failed to encode the test video")
        else:
            self.cv.release()


def centres_px(shot: Shot, scale, origin):
    """The ball's true centre (px) at every frame's mid-exposure time, for checking a tracker."""
    flights, _, p = _flights(shot)
    cam = Camera(shot, origin, scale, p["height"])
    n = int(round(shot.duration_s * shot.fps))
    return np.array([cam.px(*_state(flights, i / shot.fps)[:2]) for i in range(n)])


def render(shot: Shot, path) -> dict:
    """Writes the video to path and returns the truth as a plain dict (px, m, m/s, Hz)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(shot.seed)
    flights, bounces, p = _flights(shot)
    reach = shot.fit_until_m if shot.fit_until_m is not None else bounces[1]["x_m"] + 0.35
    scale = shot.px_per_m or (shot.width - 260) / (reach + 0.25)
    ox = 200.0 if not shot.leftwards else shot.width - 200.0
    origin = (ox, shot.height - (p["height"] + 0.12) * scale - 0.06 * shot.height)
    cam = Camera(shot, origin, scale, p["height"])
    background, ruler = _scene(shot, cam, rng)
    r_px = RADIUS * scale
    n_frames = int(round(shot.duration_s * shot.fps))
    subs = 5
    offsets = (np.arange(subs) + 0.5) / subs - 0.5
    noise_bank = [rng.normal(0, shot.noise_sigma, background.shape) for _ in range(6)]
    noise_bank = [(np.clip(n, 0, 255).astype(np.uint8), np.clip(-n, 0, 255).astype(np.uint8)) for n in noise_bank]
    writer = _Writer(shot, path)
    try:
        for i in range(n_frames):
            t = i / shot.fps
            frame = background.copy()
            if shot.ball:
                states = [_state(flights, t + o * shot.exposure_s) for o in offsets]
                pts = np.array([cam.px(x, y) for x, y, _ in states])
                lo = np.floor(pts.min(axis=0) - r_px - 2).astype(int)
                hi = np.ceil(pts.max(axis=0) + r_px + 2).astype(int)
                x0, y0 = max(lo[0], 0), max(lo[1], 0)
                x1, y1 = min(hi[0], shot.width), min(hi[1], shot.height)
                if x1 > x0 and y1 > y0:
                    colour, cover = _ball_patch(shot, cam, states, (x0, y0, x1, y1))
                    roi = frame[y0:y1, x0:x1].astype(np.float32)
                    frame[y0:y1, x0:x1] = np.clip(roi * (1 - cover[..., None]) + colour, 0, 255).astype(np.uint8)
            gain = 1.0 + shot.flicker * math.cos(2 * math.pi * 100.0 * t + 0.3)
            frame = cv2.convertScaleAbs(frame, alpha=gain)
            plus, minus = noise_bank[rng.integers(len(noise_bank))]
            frame = cv2.subtract(cv2.add(frame, plus), minus)
            writer.write(frame)
    finally:
        writer.close()
    launch = cam.px(0.0, p["height"])
    return dict(
        shot=asdict(shot),
        file=str(path),
        px_per_m=scale,
        ball_radius_px=r_px,
        origin_px=launch.tolist(),
        ruler_px=ruler,
        ruler_m=3.0,
        launch_t_s=shot.rest_s,
        launch_frame=int(math.floor(shot.rest_s * shot.fps)) + 1,
        launch_speed_mps=math.hypot(flights[0][1][0][3], flights[0][1][0][4]),
        launch_angle_deg=math.degrees(math.atan2(flights[0][1][0][4], flights[0][1][0][3])),
        spin_hz=shot.spin_hz,
        spin_after_hz=bounces[0]["spin_out_hz"],
        first_bounce_m=bounces[0]["x_m"],
        second_bounce_m=bounces[1]["x_m"],
        bounces=bounces[:2],
        mu=p["mu"],
        e_y=p["e_y"],
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    for name, kind in (("spin", float), ("height", int), ("roll", float), ("fps", float), ("container-fps", float)):
        parser.add_argument(f"--{name}", type=kind)
    parser.add_argument("--codec", default="h264", choices=("h264", "mp4v", "mjpeg"))
    parser.add_argument("--no-ball", action="store_true")
    a = parser.parse_args()
    shot = Shot(codec=a.codec, ball=not a.no_ball)
    if a.spin is not None:
        shot.spin_hz = a.spin
    if a.height:
        shot.height, shot.width = a.height, a.height * 16 // 9
    if a.roll is not None:
        shot.roll_deg = a.roll
    if a.fps:
        shot.fps = a.fps
    shot.container_fps = a.container_fps
    truth = render(shot, a.out)
    print(json.dumps(truth))


if __name__ == "__main__":
    main()
