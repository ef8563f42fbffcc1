"""Opening a shot's video with OpenCV: the checks that turn a bad file into one line, and the frame loop."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from spinrig.host.base.errors import BadInput

INSTALL_HINT = "install the video extra: pip install 'spinrig[video]' (make setup does)"
PHONE_FPS_BELOW = 100.0  # a container rate under this is likely a phone's slow motion stored at 30 fps
MIN_FRAMES = 10  # fewer decoded frames: a still image (FFmpeg opens one as a 1-frame video), not a shot


class VideoUnavailable(BadInput):
    """OpenCV is not installed."""


def cv2_module():
    """OpenCV with its own and FFmpeg's logging silenced (a bad file is one line of ours, not their
    warnings on stderr; set OPENCV_LOG_LEVEL / OPENCV_FFMPEG_LOGLEVEL to see them), or a one-line
    BadInput saying how to install it."""
    # read when OpenCV loads and when its FFmpeg backend first starts: set before either
    os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET
    try:
        import cv2
    except ImportError:
        raise VideoUnavailable(f"video analysis needs OpenCV: {INSTALL_HINT}") from None
    if os.environ["OPENCV_LOG_LEVEL"] == "SILENT":  # OpenCV loaded earlier, before the variable was set
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    return cv2


@dataclass(frozen=True)
class VideoInfo:
    path: Path
    width: int
    height: int
    container_fps: float
    frame_count: int  # as the container says; the decoded count may differ


def open_video(path):
    """(cv2.VideoCapture, VideoInfo) with its first frame decodable, or a BadInput naming the problem."""
    cv2 = cv2_module()
    path = Path(path)
    if not path.exists():
        raise BadInput(f"{path}: no such file: give the path of the shot's video")
    if path.is_dir():
        raise BadInput(f"{path} is a folder: give one video file (`rig session measure` takes a folder)")
    if path.stat().st_size == 0:
        raise BadInput(f"{path} is empty (0 bytes): copy the video from the camera again")
    try:
        with path.open("rb") as f:
            f.read(1)
    except OSError as exc:
        raise BadInput(f"{path}: cannot read it ({exc.strerror}): check its permissions") from None
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    if not cap.isOpened():
        cap.release()
        raise BadInput(f"{path} is not a video OpenCV can open: give an MP4/MOV/AVI from the camera")
    ok, frame = cap.read()
    if not ok or frame is None:
        cap.release()
        raise BadInput(
            f"{path}: no frame could be decoded (unsupported codec or a damaged file): "
            "convert it to H.264 MP4, e.g. ffmpeg -i IN -c:v libx264 -crf 18 OUT.mp4"
        )
    info = VideoInfo(
        path=path,
        width=frame.shape[1],
        height=frame.shape[0],
        container_fps=float(cap.get(cv2.CAP_PROP_FPS) or 0.0),
        frame_count=int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0),
    )
    return cap, info, frame


def refuse_still(path, n_frames):
    """A BadInput when the file decoded to fewer than MIN_FRAMES frames (a still image or a stub)."""
    if n_frames < MIN_FRAMES:
        what = "a still image" if n_frames == 1 else f"{n_frames} frames"
        raise BadInput(f"{path} is not a video ({what}): give the shot's video, at least {MIN_FRAMES} frames")


def frames(cap, first):
    """Every frame in order (BGR uint8), `first` being the one open_video already decoded."""
    yield first
    while True:
        ok, frame = cap.read()
        if not ok:
            return
        yield frame


def decode_only(path):
    """(frames, seconds): the plain decode of every frame, the yardstick of the analysis's speed."""
    import time

    cap, _, first = open_video(path)
    start = time.perf_counter()
    n = sum(1 for _ in frames(cap, first))
    seconds = time.perf_counter() - start
    cap.release()
    return n, seconds
