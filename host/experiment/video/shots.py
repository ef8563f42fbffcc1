"""Videos in the campaign: a shot's `video:PATH` entry, and a folder of videos matched to a session's shots."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

from spinrig.host.base.errors import NotMeasured

VIDEO_SUFFIXES = (".mp4", ".mov", ".avi", ".mkv", ".m4v")
# a shot's number as a name gives it: shot7, shot_07, shot-7, "shot 7", s07, #7 (not a camera's C0007)
_SHOT_NUMBER = re.compile(r"(?:(?<![a-z])(?:shot|s)|#)[ _-]?0*(\d+)(?!\d)", re.IGNORECASE)


@dataclass(frozen=True)
class VideoShot:
    """One analysed video and what it gives a shot record."""

    path: Path
    result: object  # analysis.VideoResult
    plot_path: Path | None

    @property
    def json(self) -> str:
        return json.dumps(self.result.to_dict())

    def measured(self) -> dict:
        r = self.result
        return {"distance_m": r.second_bounce_m, "first_bounce_m": r.first_bounce_m, "spin_hz": r.spin_hz}


def ball_scale_warning(video_options: dict) -> str | None:
    """The one line said once before videos are measured without a ruler or scale; None with one.

    Without them every video's scale comes from the ball's size (its stored analysis says
    `scale_source` "ball"), a few per cent uncertain: its distances are estimates, not measurements.
    """
    if video_options.get("ruler") is not None or video_options.get("scale") is not None:
        return None
    return "warning: no --video-ruler: scale from the ball's size (+-2-3 %): give --video-ruler X1,Y1,X2,Y2 --video-ruler-m 1m"


def plot_path_for(video: Path) -> Path:
    return video.with_name(video.stem + ".measure.png")


def analyse_shot(path, video_options: dict, plot: bool = True) -> VideoShot:
    """Analyses one shot's video; a BadInput or NotMeasured (one line) when the file or the measurement fails.

    The plot goes beside the video (NAME.measure.png) when matplotlib is there.
    """
    from spinrig.host.experiment.video.analysis import analyse

    path = Path(path).expanduser()
    result = analyse(path, **video_options)
    if result.second_bounce_m is None:
        said = ("not seen:", "not found:", "not measured:", "left the frame")
        why = next((w for w in result.warnings if any(s in w for s in said)), "no 2nd bounce found")
        raise NotMeasured(f"{path}: {why}")
    picture = None
    if plot:
        from spinrig.sim.plots import PlottingUnavailable

        try:
            from spinrig.host.experiment.video.plot import plot as draw

            picture = plot_path_for(path)
            draw(result, picture)
        except (PlottingUnavailable, OSError):
            picture = None
    return VideoShot(path, result, picture)


def videos_in(folder) -> list[Path]:
    folder = Path(folder)
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES)


def match(videos: list[Path], shots: list) -> tuple[list[tuple[Path, object]], str]:
    """(video, shot) pairs and how they were matched: by the shot number every file name gives
    (`shot7`, `shot_07`, `s07`, `#7`: its last such, the `shot N` of `session run`), else in order
    of name to the shots in firing order. Other numbers (a camera's C0003) are no shot number."""
    by_number = {}
    for video in videos:
        numbers = _SHOT_NUMBER.findall(video.stem)
        if not numbers:
            break
        by_number.setdefault(int(numbers[-1]), []).append(video)
    else:
        shot_of = {shot.position + 1: shot for shot in shots}
        if by_number and all(len(v) == 1 for v in by_number.values()) and set(by_number) <= set(shot_of):
            return [(v[0], shot_of[n]) for n, v in sorted(by_number.items())], "by the shot number in each file name"
    return list(zip(videos, shots)), "in order: videos by name, shots as fired"
