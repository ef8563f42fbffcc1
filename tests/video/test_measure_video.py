"""`rig measure video` on rendered shots: what it measures, what it writes, and every bad input."""

import csv
import json
import math
import os
import subprocess
import sys

import pytest
from conftest import SMALL, ruler_args

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "experiment"))
from experiment_support import one_line_error, rig  # noqa: E402

pytestmark = pytest.mark.slow

# 540p with the flight filling the frame: 1 px is about 6 mm, so this is a pixel
DISTANCE_MM = 6.0
E_Y = 0.06  # velocities from a 540p track are noisier than the benchmark's 1080p ones


def measured(truth, *extra):
    result = rig("measure", "video", truth["file"], *ruler_args(truth), "--json", *extra)
    assert result.exit_code == 0, result.output + result.stderr
    return json.loads(result.stdout)


def test_backspin_shot_gives_both_bounces_spin_and_launch(clip):
    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    doc = measured(truth)
    assert abs(doc["second_bounce_m"] - truth["second_bounce_m"]) * 1000 < DISTANCE_MM
    assert abs(doc["first_bounce_m"] - truth["first_bounce_m"]) * 1000 < DISTANCE_MM
    assert abs(doc["spin_hz"] - truth["spin_hz"]) < 0.01 * abs(truth["spin_hz"])
    assert abs(doc["spin_after_hz"] - truth["spin_after_hz"]) < 0.02 * abs(truth["spin_after_hz"])
    assert abs(doc["launch_speed_mps"] / truth["launch_speed_mps"] - 1) < 0.01
    assert doc["launch_frame"] == truth["launch_frame"]
    for got, want in zip(doc["bounces"], truth["bounces"]):
        assert abs(got["e_y"] - truth["e_y"]) < E_Y
        assert abs(got["vx_in"] - want["vx_in"]) < 0.15
    assert not [w for w in doc["warnings"] if "fps" in w or "left the frame" in w]


def test_json_has_every_documented_field(clip):
    doc = measured(clip("backspin", spin_hz=-9.0, fit_until_m=3.7))
    for name in (
        "fps frames scale_px_per_m ball_radius_px launch_frame launch_speed_mps launch_angle_deg spin_hz "
        "spin_unc_hz first_bounce_m second_bounce_m second_bounce_unc_m bounces warnings"
    ).split():
        assert name in doc, name
    assert set("t_s x_m vx_in vy_in vx_out vy_out e_y mu".split()) <= set(doc["bounces"][0])


def test_topspin_sign_is_positive_and_uncertainty_covers_the_error(clip):
    truth = clip("topspin", spin_hz=12.0, seed=5, fit_until_m=3.7)
    doc = measured(truth)
    assert doc["spin_hz"] > 0
    assert abs(doc["spin_hz"] - truth["spin_hz"]) <= max(doc["spin_unc_hz"], 0.005 * 12)


def test_leftward_flight_keeps_spin_sign_and_distance(clip):
    truth = clip("leftwards", spin_hz=-6.0, leftwards=True, seed=3)
    doc = measured(truth)
    assert doc["spin_hz"] < 0
    assert abs(doc["second_bounce_m"] - truth["second_bounce_m"]) * 1000 < DISTANCE_MM


def test_rolled_camera_is_levelled_by_the_ruler(clip):
    truth = clip("rolled", spin_hz=-4.0, roll_deg=2.0, seed=4)
    doc = measured(truth)
    assert abs(doc["second_bounce_m"] - truth["second_bounce_m"]) * 1000 < DISTANCE_MM
    # the same clip taken as level (--scale) reads the rolled ground's slope into the distance
    level = rig("measure", "video", truth["file"], "--scale", str(truth["px_per_m"]), "--json")
    assert level.exit_code == 0, level.stderr
    assert abs(json.loads(level.stdout)["second_bounce_m"] - truth["second_bounce_m"]) * 1000 > DISTANCE_MM


def test_without_calibration_the_ball_gives_the_scale_with_a_wide_uncertainty(clip):
    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    result = rig("measure", "video", truth["file"], "--json")
    doc = json.loads(result.stdout)
    assert abs(doc["scale_px_per_m"] / truth["px_per_m"] - 1) < 0.1
    assert doc["second_bounce_unc_m"] > 0.02
    assert any("diameter" in w for w in doc["warnings"])


def test_ball_leaving_the_frame_leaves_the_second_bounce_null_with_the_reason(clip):
    truth = clip("leaves", spin_hz=-14.0, fit_until_m=2.9, seed=6)
    assert truth["second_bounce_m"] * truth["px_per_m"] + 200 > 960  # the 2nd bounce is out of view
    doc = measured(truth)
    assert doc["second_bounce_m"] is None and doc["second_bounce_unc_m"] is None
    assert abs(doc["first_bounce_m"] - truth["first_bounce_m"]) * 1000 < DISTANCE_MM
    assert any("left the frame" in w for w in doc["warnings"])


def test_phone_file_saying_30_fps_warns_and_fps_option_fixes_it(clip):
    truth = clip("phone", spin_hz=-9.0, container_fps=30.0)
    wrong = measured(truth)
    assert wrong["fps"] == 30 and any("--fps" in w for w in wrong["warnings"])
    right = measured(truth, "--fps", "240")
    assert right["fps"] == 240 and not [w for w in right["warnings"] if "fps" in w]
    assert abs(right["spin_hz"] - truth["spin_hz"]) < 0.01 * abs(truth["spin_hz"])
    assert abs(right["launch_speed_mps"] / truth["launch_speed_mps"] - 1) < 0.01


def test_mjpeg_video_is_measured_too(clip):
    truth = clip("mjpeg", spin_hz=8.0, codec="mjpeg", seed=7)
    doc = measured(truth)
    assert abs(doc["second_bounce_m"] - truth["second_bounce_m"]) * 1000 < DISTANCE_MM
    assert abs(doc["spin_hz"] - truth["spin_hz"]) < 0.01 * abs(truth["spin_hz"])


def test_human_output_is_one_short_block_and_plot_and_track_are_written(clip, tmp_path):
    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    png, track = tmp_path / "shot.png", tmp_path / "shot.csv"
    result = rig("measure", "video", truth["file"], *ruler_args(truth), "--plot", png, "--track", track)
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) <= 10 and "2nd bounce" in lines[1] and "backspin" in result.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(track.open()))
    # the track starts as the ball moves: at the launch frame, or the next when the first move is small
    assert len(rows) > 150 and int(rows[0]["frame"]) - truth["launch_frame"] in (0, 1)
    assert 0 < float(rows[0]["forward_m"]) < 2.5 * truth["launch_speed_mps"] / 240


def test_no_ball_in_any_frame_exits_3(clip, tmp_path):
    truth = clip("empty_scene", ball=False, duration_s=0.4)
    png = tmp_path / "never.png"
    line = one_line_error(rig("measure", "video", truth["file"], "--plot", png), 3)
    assert "no moving ball" in line
    assert not png.exists()


@pytest.mark.parametrize(
    "content, words",
    [
        (b"", "empty"),
        (b"this is a text file, not a video\n" * 50, "not a video"),
    ],
)
def test_a_file_that_is_no_video_exits_2_naming_the_fix(tmp_path, content, words):
    path = tmp_path / "shot.mp4"
    path.write_bytes(content)
    assert words in one_line_error(rig("measure", "video", path), 2)


def test_a_damaged_video_exits_2(clip, tmp_path):
    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    data = open(truth["file"], "rb").read()
    damaged = tmp_path / "damaged.mp4"
    damaged.write_bytes(data[:4096])  # the header without the frames it describes
    line = one_line_error(rig("measure", "video", damaged), 2)
    assert "video" in line or "decoded" in line


@pytest.mark.parametrize(
    "args, words",
    [
        (["--ruler", "100,500,100,500", "--ruler-m", "3"], "zero length"),
        (["--ruler", "100,500,900,500"], "--ruler-m"),
        (["--ruler-m", "3"], "--ruler"),
        (["--ruler", "1,2,3"], "4 numbers"),
        (["--ruler", "100,500,900,500", "--ruler-m", "3", "--scale", "300"], "not both"),
        (["--scale", "0"], "--scale"),
        (["--fps", "-5"], "--fps"),
        (["--ruler", "100,500,900,500", "--ruler-m", "0"], "1 cm to 20 m"),
        (["--ruler", "100,500,900,500", "--ruler-m", "30m"], "1 cm to 20 m"),
        (["--ruler", "100,500,900,500", "--ruler-m", "px:10/ruler:5"], "1 cm to 20 m"),
        (["--ruler", "100,500,900,500", "--ruler-m", "three"], "300cm"),
    ],
)
def test_bad_options_exit_2_before_anything_is_read(tmp_path, args, words):
    video = tmp_path / "missing.mp4"  # the options are refused before the file is looked at
    assert words in one_line_error(rig("measure", "video", video, *args), 2)


def test_missing_file_exits_2(tmp_path):
    assert "no such file" in one_line_error(rig("measure", "video", tmp_path / "nope.mp4"), 2)


def test_without_opencv_it_says_how_to_install_it(tmp_path):
    blocker = tmp_path / "block"
    blocker.mkdir()
    (blocker / "cv2.py").write_text("raise ImportError('No module named cv2')\n")
    env = {**os.environ, "PYTHONPATH": f"{blocker}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    video = tmp_path / "shot.mp4"
    video.write_bytes(b"\0" * 100)
    done = subprocess.run(
        [sys.executable, "-m", "spinrig.host.cli", "measure", "video", str(video)],
        capture_output=True,
        text=True,
        env=env,
    )
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert "spinrig[video]" in done.stderr


def _true_kinds(truth):
    """Per bounce, what the sim's law did: "sliding" if the slip kept its sign and stayed clear of zero."""
    from render import RADIUS

    kinds, spin_in = [], truth["spin_hz"]
    for b in truth["bounces"]:
        slip_in = b["vx_in"] - 2 * math.pi * RADIUS * spin_in
        slip_out = b["vx_out"] - 2 * math.pi * RADIUS * b["spin_out_hz"]
        slid = (slip_in > 0) == (slip_out > 0) and abs(slip_out) > 0.3
        kinds.append("sliding" if slid else "lower_bound")
        spin_in = b["spin_out_hz"]
    return kinds


def test_mu_is_the_friction_coefficient_only_where_the_ball_slid_throughout(clip):
    # slide law, mu 0.25: the 1st bounce slides throughout, in the 2nd the slip reverses
    truth = clip("slides", spin_hz=-9.0, mu=0.25, seed=8)
    doc = measured(truth)
    assert _true_kinds(truth) == ["sliding", "lower_bound"]
    first, second = doc["bounces"]
    assert first["mu_kind"] == "sliding" and abs(first["mu"] - truth["mu"]) < 0.03
    assert second["mu_kind"] == "lower_bound"  # decided from the spin measured after the 2nd bounce
    assert abs(second["spin_out_hz"] - truth["bounces"][1]["spin_out_hz"]) < 0.03 * abs(
        truth["bounces"][1]["spin_out_hz"]
    )
    assert second["slip_in_mps"] > 0 > second["slip_out_mps"]
    assert any("bounce 2: the ball stopped sliding" in w and "lower bound" in w for w in doc["warnings"])
    assert not any("bounce 1: the ball stopped" in w for w in doc["warnings"])


def test_topspin_slides_through_the_second_bounce_only(clip):
    truth = clip("topspin", spin_hz=12.0, seed=5, fit_until_m=3.7)
    doc = measured(truth)
    assert _true_kinds(truth) == ["lower_bound", "sliding"]
    assert [b["mu_kind"] for b in doc["bounces"]] == ["lower_bound", "sliding"]
    assert abs(doc["bounces"][1]["mu"] - truth["mu"]) < 0.03


def test_a_rolling_bounce_gives_mu_as_a_lower_bound(clip):
    truth = clip("rolls", spin_hz=0.0, model="roll", seed=9)
    doc = measured(truth)
    assert [b["mu_kind"] for b in doc["bounces"]] == ["lower_bound", "lower_bound"]
    assert all(abs(b["slip_out_mps"]) < 0.1 for b in doc["bounces"])
    assert doc["bounces"][0]["mu"] < truth["mu"] - 0.05  # the friction stopped early: mu under-reads
    assert "mu ≥" in rig("measure", "video", truth["file"], *ruler_args(truth)).stdout
    # scaled by the ball alone, v_x is known to a few per cent only: no slip is read into that
    uncalibrated = json.loads(rig("measure", "video", truth["file"], "--json").stdout)
    assert uncalibrated["bounces"][0]["mu_kind"] == "lower_bound"


def test_mu_kind_is_unknown_when_the_clip_ends_before_the_spin_after_the_bounce_shows(clip):
    t_b2 = clip("slides", spin_hz=-9.0, mu=0.25, seed=8)["bounces"][1]["t_s"]
    truth = clip("slides", spin_hz=-9.0, mu=0.25, seed=8, duration_s=t_b2 + 9 / 240)
    doc = measured(truth)
    assert [b["mu_kind"] for b in doc["bounces"]] == ["sliding", "unknown"]
    assert doc["bounces"][1]["spin_out_hz"] is None
    assert any("bounce 2: the spin after it was not measured" in w for w in doc["warnings"])


def _bad_files(folder, good_video):
    import cv2
    import numpy as np

    text = folder / "notes.mp4"
    text.write_text("this is a text file, not a video\n" * 50)
    truncated = folder / "truncated.mp4"
    truncated.write_bytes(open(good_video, "rb").read()[:4096])
    audio = folder / "sound.m4a"
    subprocess.run(
        ["ffmpeg", "-loglevel", "error", "-y", "-f", "lavfi", "-i", "sine=frequency=440:duration=1", str(audio)],
        check=True,
    )
    still = np.full((540, 960, 3), 120, np.uint8)
    png, jpg = folder / "frame.png", folder / "frame.jpg"
    cv2.imwrite(str(png), still)
    cv2.imwrite(str(jpg), still)
    return {"text": text, "truncated": truncated, "audio": audio, "png": png, "jpg": jpg}


def test_bad_files_give_one_line_on_stderr_from_the_real_command(clip, tmp_path):
    """Through the console script: FFmpeg's and OpenCV's own warnings must not reach stderr."""
    files = _bad_files(tmp_path, clip("backspin", spin_hz=-9.0, fit_until_m=3.7)["file"])
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENCV_")}
    for kind, path in files.items():
        done = subprocess.run(
            [sys.executable, "-m", "spinrig.host.cli", "measure", "video", str(path)],
            capture_output=True,
            text=True,
            env=env,
        )
        assert done.returncode == 2, (kind, done.returncode, done.stderr)
        assert len(done.stderr.splitlines()) == 1, (kind, done.stderr)
        assert done.stdout == ""
        assert "not a video" in done.stderr, (kind, done.stderr)
        if kind in ("png", "jpg"):
            assert "still image" in done.stderr


def test_an_output_path_that_cannot_be_created_is_refused_before_the_video_is_read(tmp_path):
    video = tmp_path / "missing.mp4"  # never looked at: the option is refused first
    line = one_line_error(rig("measure", "video", video, "--plot", "/proc/shot.png"), 2)
    assert "--plot" in line and "/proc/shot.png" in line
    line = one_line_error(rig("measure", "video", video, "--track", tmp_path / "no" / "shot.csv"), 2)
    assert "--track" in line and "does not exist" in line


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_refused_write_is_one_line_and_exit_2(clip, tmp_path):
    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    line = one_line_error(rig("measure", "video", truth["file"], *ruler_args(truth), "--track", "/dev/full"), 2)
    assert "cannot write /dev/full" in line
    line = one_line_error(rig("measure", "video", truth["file"], *ruler_args(truth), "--plot", "/dev/full"), 2)
    assert "cannot write /dev/full" in line


def test_ruler_length_takes_the_tools_distance_notation(clip):
    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    ruler = ruler_args(truth)[:2]
    metres = measured(truth)["second_bounce_m"]
    for length in ("300cm", "3000mm", "3,0"):
        result = rig("measure", "video", truth["file"], *ruler, "--ruler-m", length, "--json")
        assert result.exit_code == 0, result.stderr
        assert json.loads(result.stdout)["second_bounce_m"] == pytest.approx(metres, rel=1e-12)


def test_a_clip_starting_mid_flight_measures_from_the_first_frame_with_a_frames_flight_of_uncertainty(clip):
    from render import Shot, _flights, _state

    recipe = dict(spin_hz=-9.0, fit_until_m=3.7, rest_s=-0.05)  # released 12 frames before the clip starts
    truth = clip("midflight", **recipe)
    x0 = _state(_flights(Shot(**{**SMALL, **recipe}))[0], 0.0)[0]  # where the ball is in frame 0
    doc = measured(truth)
    assert doc["origin_source"] == "frame-0"
    one_frame = truth["launch_speed_mps"] / 240
    for got, want in (("first_bounce_m", 0), ("second_bounce_m", 1)):
        error = abs(doc[got] - (truth["bounces"][want]["x_m"] - x0))
        assert error < DISTANCE_MM / 1000 and error < doc[got.replace("_m", "_unc_m")]
        assert doc[got.replace("_m", "_unc_m")] >= one_frame
    assert any("not seen at rest" in w and "not from the launcher" in w for w in doc["warnings"])


def test_a_clip_ending_before_the_second_bounce_says_record_longer(clip):
    t_b2 = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)["bounces"][1]["t_s"]
    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7, duration_s=t_b2 - 0.05)
    doc = measured(truth)
    assert doc["second_bounce_m"] is None and doc["first_bounce_m"] is not None
    (why,) = [w for w in doc["warnings"] if "bounce 2" in w]
    assert "record longer" in why and "still in view" in why and "camera back" not in why


def test_summary_names_the_spins_sense_as_the_sim_does(clip):
    import dataclasses

    from spinrig.host.experiment.video.analysis import analyse
    from spinrig.host.experiment.video.export import summary
    from spinrig.sim.params import sense

    truth = clip("backspin", spin_hz=-9.0, fit_until_m=3.7)
    result = analyse(truth["file"], scale=truth["px_per_m"])
    assert "(backspin)" in summary(result)
    for spin in (0.0, 4.0):
        assert f"({sense(spin)})" in summary(dataclasses.replace(result, spin_hz=spin))
    assert "(no spin)" in summary(dataclasses.replace(result, spin_hz=0.0))
