"""`rig measure video FILE`: distance, bounces and spin from the shot's high-speed video."""

from pathlib import Path

import click

from spinrig.host.cli.main import json_flag, pass_options
from spinrig.host.cli.output import emit_json
from spinrig.host.cli.params import RULER_LENGTH, OutputFile


class Numbers(click.ParamType):
    """N comma-separated finite numbers, e.g. X1,Y1,X2,Y2."""

    def __init__(self, count, metavar):
        self.count = count
        self.name = metavar

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        parts = [p.strip() for p in str(value).split(",")]
        try:
            numbers = tuple(float(p) for p in parts)
        except ValueError:
            numbers = ()
        if len(numbers) != self.count or not all(abs(n) < float("inf") for n in numbers):
            self.fail(f"{value!r}: give {self.count} numbers separated by commas ({self.name})", param, ctx)
        return numbers


@click.command("video")
@click.argument("file", type=click.Path(path_type=Path))
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True),
    help="The capture rate (a phone's slow motion file may say 30).",
)
@click.option(
    "--ruler", type=Numbers(4, "X1,Y1,X2,Y2"), help="Pixels of two ruler marks --ruler-m apart (scale and level)."
)
@click.option("--ruler-m", type=RULER_LENGTH, help="The distance between the two --ruler marks: 3, 300cm, 3000mm.")
@click.option(
    "--scale",
    type=click.FloatRange(min=0, min_open=True),
    help="Pixels per metre, with a level camera (instead of --ruler).",
)
@click.option(
    "--origin", type=Numbers(2, "X,Y"), help="Pixel of the ball's centre at release (default: where it rests)."
)
@json_flag("One JSON object on stdout.")
@click.option(
    "--plot",
    "plot_path",
    type=OutputFile(),
    help="Write a PNG to check the measurement by.",
)
@click.option("--track", "track_path", type=OutputFile(), help="Write the per-frame track as CSV.")
@pass_options
def measure_video(options, file, fps, ruler, ruler_m, scale, origin, plot_path, track_path):
    """Distance to the 2nd bounce, both bounces and the spin from a shot's high-speed video.

    Film side-on from a fixed tripod, the whole flight to the 2nd bounce in view, a ruler on
    the court in the plane of the flight, a black line drawn around the ball (see
    host/EXPERIMENT.md). Exit 2: a bad file or option; exit 3: a good video in which the
    measurement failed (no ball).

    \b
    Examples:
      rig measure video shot.mp4 --ruler 200,1010,1510,1010 --ruler-m 3
      rig measure video shot.mp4 --scale 436.5 --plot shot.png --track shot.csv
      rig measure video phone.mov --fps 240 --json
    """
    from spinrig.host.cli.output import write_output, write_plot
    from spinrig.host.experiment.video.analysis import analyse
    from spinrig.host.experiment.video.export import summary, track_csv

    if ruler_m is not None and ruler is None:
        from spinrig.host.base.errors import BadInput

        raise BadInput("--ruler-m goes with --ruler X1,Y1,X2,Y2: give the two marks' pixels too")
    if plot_path is not None:
        from spinrig.host.cli.exitcodes import simulation_errors
        from spinrig.sim.plots import _pyplot

        with simulation_errors():
            _pyplot()  # refuse before the analysis when matplotlib is missing
    result = analyse(file, fps=fps, ruler=ruler, ruler_m=ruler_m, scale=scale, origin=origin)
    track = track_csv(result) if track_path is not None else None
    if plot_path is not None:
        from spinrig.host.experiment.video.plot import plot

        write_plot(plot_path, lambda file: plot(result, file))
    if track_path is not None:
        write_output(track_path, track)
    if options.json:
        emit_json(result.to_dict())
    else:
        click.echo(summary(result))
        if plot_path is not None:
            click.echo(f"  picture     {plot_path}")


def video_options(command):
    """--video-ruler/--video-ruler-m/--video-scale/--video-fps: the fixed camera's calibration for
    every video of a session, as `rig measure video`'s --ruler/--ruler-m/--scale/--fps."""
    options = [
        click.option(
            "--video-fps",
            type=click.FloatRange(min=0, min_open=True),
            help="Capture rate of the videos (a phone file may say 30).",
        ),
        click.option(
            "--video-scale",
            type=click.FloatRange(min=0, min_open=True),
            help="Pixels per metre in the videos (level camera).",
        ),
        click.option(
            "--video-ruler-m",
            type=RULER_LENGTH,
            help="Distance between the --video-ruler marks: 3, 300cm, 3000mm.",
        ),
        click.option(
            "--video-ruler",
            type=Numbers(4, "X1,Y1,X2,Y2"),
            help="Pixels of two ruler marks in the videos (as --ruler).",
        ),
    ]
    for option in options:
        command = option(command)
    return command


def analysis_options(video_ruler, video_ruler_m, video_scale, video_fps):
    """The keyword arguments of analyse() from the --video-* options (refused at once if bad)."""
    from spinrig.host.base.errors import BadInput
    from spinrig.host.experiment.video import calibration

    if video_ruler is not None:
        if video_ruler_m is None:
            raise BadInput("--video-ruler needs --video-ruler-m: the distance in metres between the two marks")
        calibration.from_ruler(video_ruler, video_ruler_m)
    elif video_ruler_m is not None:
        raise BadInput("--video-ruler-m goes with --video-ruler X1,Y1,X2,Y2")
    if video_ruler is not None and video_scale is not None:
        raise BadInput("give either --video-ruler or --video-scale, not both")
    return {"ruler": video_ruler, "ruler_m": video_ruler_m, "scale": video_scale, "fps": video_fps}


@click.command("measure")
@click.argument("name")
@click.argument("folder", type=click.Path(path_type=Path))
@video_options
@click.option("--replace", is_flag=True, help="Also replace typed distances and spins with the videos'.")
@click.option("--yes", "-y", is_flag=True, help="Write without asking (the list is still shown).")
@json_flag("One JSON value on stdout (needs --yes to write).")
@pass_options
def session_measure(options, name, folder, video_ruler, video_ruler_m, video_scale, video_fps, replace, yes, db):
    """Analyse a folder of a session's shot videos and store each in the shot log.

    Videos are matched to the session's fired shots by the shot number in their file names
    (shot7.mp4, shot_07, s07 or #7 is `shot 7` of `session run`; a camera's C0007 is not),
    else in order: names sorted, shots as fired.
    The list is shown before anything is written. A shot fired but not yet measured takes the
    video's 2nd bounce, 1st bounce and spin; a measured shot keeps its typed numbers (unless
    --replace) and gains the video and its analysis (e_y, friction) for `rig report`.

    \b
    Examples:
      rig session measure sweep clips/ --video-ruler 200,1010,1510,1010 --video-ruler-m 3
      rig session measure sweep clips/ --video-scale 436 --replace --yes
    """
    from spinrig.host.base.errors import BadInput, RigError
    from spinrig.host.cli.output import table
    from spinrig.host.experiment.shotlog import ShotLog
    from spinrig.host.experiment.video.export import mu_text
    from spinrig.host.experiment.video.shots import analyse_shot, ball_scale_warning, match, videos_in

    kwargs = analysis_options(video_ruler, video_ruler_m, video_scale, video_fps)
    if not folder.is_dir():
        raise BadInput(f"{folder} is not a folder: give the folder holding the session's videos")
    videos = videos_in(folder)
    if not videos:
        raise BadInput(f"{folder} holds no videos (.mp4 .mov .avi .mkv .m4v): copy them from the camera first")
    quiet = options.json
    with ShotLog(db, create=False) as log:
        s = log.session(name)
        fired = log.shots(s, statuses=("ok", "pending"))
        if not fired:
            raise BadInput(f"session {name} has no fired shots to match videos to: run it first (rig session run)")
        pairs, how = match(videos, fired)
        warning = ball_scale_warning(kwargs)
        if warning:
            click.echo(warning, err=True)
        rows, done = [], []
        for video, shot in pairs:
            if not quiet:
                click.echo(f"analysing {video.name} ...", err=True)
            try:
                measured = analyse_shot(video, kwargs, plot=False)
                problem = None
            except RigError as exc:
                measured, problem = None, str(exc)
            done.append((video, shot, measured, problem))
            r = measured.result if measured else None
            rows.append(
                {
                    "video": video.name,
                    "shot": shot.position + 1,
                    "setting_hz": shot.setting_hz,
                    "trial": shot.trial,
                    "status": shot.status,
                    "typed_m": shot.distance_m,
                    "second_bounce_m": r.second_bounce_m if r else None,
                    "spin_hz": r.spin_hz if r else None,
                    "e_y": r.bounces[0]["e_y"] if r and r.bounces else None,
                    "mu": r.bounces[0]["mu"] if r and r.bounces else None,
                    "mu_kind": r.bounces[0]["mu_kind"] if r and r.bounces else None,
                    "problem": problem,
                }
            )
        unmatched = [v.name for v in videos if v not in {p[0] for p in pairs}]
        if not quiet:
            click.echo(
                f"{len(pairs)} videos matched {how}" + (f"; not matched: {', '.join(unmatched)}" if unmatched else "")
            )
            fmt = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
            click.echo(
                table(
                    [
                        [
                            r["video"],
                            r["shot"],
                            f"{r['setting_hz']:+g}",
                            r["trial"],
                            r["status"],
                            fmt(r["typed_m"], ".3f"),
                            fmt(r["second_bounce_m"], ".4f"),
                            fmt(r["spin_hz"], "+.2f"),
                            fmt(r["e_y"], ".3f"),
                            mu_text(r) if r["mu"] is not None else "-",
                            r["problem"] or "",
                        ]
                        for r in rows
                    ],
                    ["video", "shot", "Hz", "trial", "status", "typed m", "video m", "spin Hz", "e_y", "mu", "problem"],
                )
            )
        usable = [d for d in done if d[2] is not None]
        write = bool(usable) and (
            yes or (not quiet and click.confirm(f"write {len(usable)} results to the log?", default=False, err=True))
        )
        if write:
            for video, shot, measured, _ in usable:
                values = measured.measured()
                if shot.status == "pending":
                    motors = (shot.opened_a_hz, shot.opened_b_hz)
                    spin, source = values["spin_hz"], "video"
                    if spin is None:
                        spin, source = (
                            (sum(motors) / 2, "motors") if None not in motors else (shot.setting_hz, "setting")
                        )
                    log.record_measurement(
                        shot.id,
                        distance_m=values["distance_m"],
                        spin_hz=spin,
                        spin_source=source,
                        first_bounce_m=values["first_bounce_m"],
                        entry=f"video:{video}",
                        video_path=str(video),
                        video_json=measured.json,
                    )
                else:
                    log.attach_video(shot.id, str(video), measured.json, values if replace else None)
        if quiet:
            emit_json({"session": name, "matched": how, "written": write, "shots": rows, "unmatched": unmatched})
        elif write:
            click.echo(f"stored {len(usable)} videos in session {name}" + (" (numbers replaced)" if replace else ""))
        else:
            click.echo("nothing written")
