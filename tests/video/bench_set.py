"""The benchmark's videos: spins -16..16 Hz at 1080p and 720p, 240 fps, in scenes that differ.

`python tests/video/bench_set.py DIR` renders each clip once into DIR (with its truth as JSON
beside it) and skips clips whose recipe has not changed. `make video-set` builds build/video/.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from render import Shot, render  # noqa: E402

HD = dict(width=1920, height=1080)
SD = dict(width=1280, height=720)
# Each clip varies the scene as well as the spin: colours, scale, camera roll, flight direction,
# marker tilt, exposure, noise and flicker, so no single scene is what the analysis is tuned to.
SET = {
    "hd_m16": Shot(spin_hz=-16, px_per_m=430, **HD),
    "hd_m10_roll": Shot(spin_hz=-10, px_per_m=425, roll_deg=1.5, seed=2, **HD),
    "hd_m4_left": Shot(
        spin_hz=-4, px_per_m=440, leftwards=True, ball_bgr=(40, 200, 235), wall_bgr=(90, 110, 140), seed=3, **HD
    ),
    "hd_0_blue": Shot(spin_hz=0, px_per_m=435, court_bgr=(150, 90, 40), wall_bgr=(190, 195, 185), seed=4, **HD),
    "hd_p5_tilt": Shot(spin_hz=5, px_per_m=445, marker_tilt_deg=6, noise_sigma=3, flicker=0.08, seed=5, **HD),
    "hd_p11_blur": Shot(spin_hz=11, px_per_m=450, exposure_s=1 / 500, seed=6, **HD),
    "hd_p16_roll": Shot(spin_hz=16, px_per_m=455, roll_deg=-2, ball_bgr=(60, 235, 200), seed=7, **HD),
    "sd_m13": Shot(spin_hz=-13, px_per_m=290, seed=8, **SD),
    "sd_m6_dark": Shot(spin_hz=-6, px_per_m=295, roll_deg=1, wall_bgr=(50, 50, 55), seed=9, **SD),
    "sd_p3_left": Shot(spin_hz=3, px_per_m=300, leftwards=True, seed=10, **SD),
    "sd_p9": Shot(spin_hz=9, px_per_m=305, ball_bgr=(150, 120, 250), court_bgr=(70, 70, 160), seed=11, **SD),
    "sd_p14": Shot(spin_hz=14, px_per_m=310, flicker=0.1, seed=12, **SD),
    "sd_m8_mjpeg": Shot(spin_hz=-8, px_per_m=290, codec="mjpeg", seed=13, **SD),
}


def build(folder: Path):
    folder.mkdir(parents=True, exist_ok=True)
    for name, shot in SET.items():
        recipe = hashlib.sha256(json.dumps(asdict(shot), sort_keys=True).encode()).hexdigest()[:16]
        video = folder / f"{name}.{'avi' if shot.codec == 'mjpeg' else 'mp4'}"
        truth_file = folder / f"{name}.json"
        if video.exists() and truth_file.exists() and json.loads(truth_file.read_text()).get("recipe") == recipe:
            continue
        print(f"rendering {video}", file=sys.stderr, flush=True)
        truth = render(shot, video)
        truth["recipe"] = recipe
        truth_file.write_text(json.dumps(truth, indent=1))


if __name__ == "__main__":
    build(Path(sys.argv[1] if len(sys.argv) > 1 else "build/video"))
