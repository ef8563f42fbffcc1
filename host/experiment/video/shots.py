"""Videos in the campaign: a shot's `video:PATH` entry, and a folder of videos matched to a session's shots."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

from spinrig.host.base.errors import NotMeasured

VIDEO_SUFFIXES = (".mp4", ".mov", ".avi", ".mkv", ".m4v")
_NUMBER = re.compile(r"(\d+)")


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
        why = next((w for w in result.warnings if "not seen:" in w or "left the frame" in w), "no 2nd bounce found")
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
    """(video, shot) pairs and how they were matched: by the shot number in every file name
    (its last number, the `shot N` of `session run`), else in order of name to the shots in
    firing order."""
    by_number = {}
    for video in videos:
        numbers = _NUMBER.findall(video.stem)
        if not numbers:
            break
        by_number.setdefault(int(numbers[-1]), []).append(video)
    else:
        shot_of = {shot.position + 1: shot for shot in shots}
        if by_number and all(len(v) == 1 for v in by_number.values()) and set(by_number) <= set(shot_of):
            return [(v[0], shot_of[n]) for n, v in sorted(by_number.items())], "by the shot number in each file name"
    return list(zip(videos, shots)), "in order: videos by name, shots as fired"
