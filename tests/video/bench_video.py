"""`make bench-video`: accuracy and speed of the video analysis over the rendered set (last line: JSON).

For every clip in the folder (see bench_set.py): the 2nd and 1st bounce errors (mm), launch
speed (%), e_y at both bounces, spin error (% of the spin, or Hz near 0 Hz), its sign, and
whether the reported spin uncertainty covers the true error. Speed: for each 1080p clip the
plain decode of every frame and the analysis are timed in the same run, alternately.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from spinrig.host.experiment.video.analysis import analyse
from spinrig.host.experiment.video.decode import decode_only

TARGETS = dict(bounce_mm_hd=3.0, bounce_mm_sd=5.0, launch_pct=1.0, e_y=0.02, spin_pct=0.5, spin_hz_near_0=0.03)
TARGETS.update(coverage=0.9, speed_ratio=2.0, analysis_s_1p5=3.0)
NEAR_0_HZ = 6.0  # below this |spin| the absolute target (0.03 Hz) is the tighter-than-0.5 % one


def measure(folder: Path):
    rows = []
    for truth_file in sorted(folder.glob("*.json")):
        truth = json.loads(truth_file.read_text())
        video = Path(truth["file"])
        if not video.is_absolute():
            video = folder / video.name
        ruler = [v for point in truth["ruler_px"] for v in point]
        decode_s = None
        if truth["shot"]["height"] >= 1080:
            _, decode_s = decode_only(video)
        start = time.perf_counter()
        r = analyse(video, ruler=ruler, ruler_m=truth["ruler_m"])
        analysis_s = time.perf_counter() - start
        spin_true = truth["spin_hz"]
        spin_err = abs(r.spin_hz - spin_true) if r.spin_hz is not None else float("inf")
        row = dict(
            clip=truth_file.stem,
            height=truth["shot"]["height"],
            second_mm=1000 * abs(r.second_bounce_m - truth["second_bounce_m"]) if r.second_bounce_m else None,
            first_mm=1000 * abs(r.first_bounce_m - truth["first_bounce_m"]) if r.first_bounce_m else None,
            launch_pct=100 * abs(r.launch_speed_mps / truth["launch_speed_mps"] - 1) if r.launch_speed_mps else None,
            e_y=max((abs(b["e_y"] - truth["e_y"]) for b in r.bounces), default=None),
            spin_hz=r.spin_hz,
            spin_true=spin_true,
            spin_err_hz=spin_err,
            spin_ok=spin_err <= (TARGETS["spin_hz_near_0"] if abs(spin_true) < NEAR_0_HZ else 0.005 * abs(spin_true)),
            sign_ok=spin_true == 0 or (r.spin_hz is not None and (r.spin_hz > 0) == (spin_true > 0)),
            covered=r.spin_unc_hz is not None and spin_err <= r.spin_unc_hz,
            spin_after_err_hz=abs(r.spin_after_hz - truth["spin_after_hz"]) if r.spin_after_hz is not None else None,
            decode_s=decode_s,
            analysis_s=analysis_s,
            seconds=r.frames / r.fps,
            warnings=r.warnings,
        )
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    return rows


def summarise(rows):
    def worst(key, height=None):
        values = [r[key] for r in rows if height is None or (r["height"] >= 1080) == (height >= 1080)]
        return None if any(v is None for v in values) or not values else round(max(values), 4)

    hd = [r for r in rows if r["decode_s"]]
    ratio = max((r["analysis_s"] / r["decode_s"] for r in hd), default=None)
    per_1p5 = max((r["analysis_s"] * 1.5 / r["seconds"] for r in hd), default=None)
    coverage = sum(r["covered"] for r in rows) / len(rows)
    doc = dict(
        clips=len(rows),
        second_bounce_mm_max_1080=worst("second_mm", 1080),
        second_bounce_mm_max_720=worst("second_mm", 720),
        first_bounce_mm_max_1080=worst("first_mm", 1080),
        first_bounce_mm_max_720=worst("first_mm", 720),
        launch_speed_pct_max=worst("launch_pct"),
        e_y_err_max=worst("e_y"),
        spin_err_pct_max=round(
            max(100 * r["spin_err_hz"] / abs(r["spin_true"]) for r in rows if abs(r["spin_true"]) >= NEAR_0_HZ), 4
        ),
        spin_err_hz_max_near_0=round(max(r["spin_err_hz"] for r in rows if abs(r["spin_true"]) < NEAR_0_HZ), 4),
        spin_sign_right=all(r["sign_ok"] for r in rows),
        spin_unc_coverage=round(coverage, 3),
        decode_s_max_1080=round(max(r["decode_s"] for r in hd), 3) if hd else None,
        analysis_s_max_1080=round(max(r["analysis_s"] for r in hd), 3) if hd else None,
        analysis_to_decode_max=round(ratio, 3) if ratio else None,
        analysis_s_per_1p5s_clip_max=round(per_1p5, 3) if per_1p5 else None,
    )
    t = TARGETS
    doc["targets_met"] = bool(
        doc["second_bounce_mm_max_1080"] is not None
        and doc["second_bounce_mm_max_1080"] <= t["bounce_mm_hd"]
        and doc["first_bounce_mm_max_1080"] <= t["bounce_mm_hd"]
        and doc["second_bounce_mm_max_720"] <= t["bounce_mm_sd"]
        and doc["first_bounce_mm_max_720"] <= t["bounce_mm_sd"]
        and doc["launch_speed_pct_max"] <= t["launch_pct"]
        and doc["e_y_err_max"] <= t["e_y"]
        and all(r["spin_ok"] for r in rows)
        and doc["spin_sign_right"]
        and coverage >= t["coverage"]
        and (ratio is None or ratio <= t["speed_ratio"])
        and (per_1p5 is None or per_1p5 < t["analysis_s_1p5"])
    )
    return doc


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "build/video")
    rows = measure(folder)
    if not rows:
        sys.exit(f"bench-video: no clips in {folder}: run `make video-set`")
    print(json.dumps(summarise(rows)))
