"""`rig measure video FILE`: distance, bounces and spin from the shot's high-speed video."""

from pathlib import Path

import click

from spinrig.host.cli.main import pass_options
from spinrig.host.cli.output import emit_json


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


def _writable(path, option):
    from spinrig.host.base.errors import BadInput

    if path is not None and not path.parent.exists():
        raise BadInput(f"{option}: folder {path.parent} does not exist: create it or pick another path")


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
@click.option(
    "--ruler-m", type=click.FloatRange(min=0, min_open=True), help="The distance between the two --ruler marks, in m."
)
@click.option(
    "--scale",
    type=click.FloatRange(min=0, min_open=True),
    help="Pixels per metre, with a level camera (instead of --ruler).",
)
@click.option(
    "--origin", type=Numbers(2, "X,Y"), help="Pixel of the ball's centre at release (default: where it rests)."
)
@click.option("--json", "as_json", is_flag=True, help="One JSON object on stdout.")
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write a PNG to check the measurement by.",
)
@click.option(
    "--track", "track_path", type=click.Path(dir_okay=False, path_type=Path), help="Write the per-frame track as CSV."
)
@pass_options
def measure_video(options, file, fps, ruler, ruler_m, scale, origin, as_json, plot_path, track_path):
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
    from spinrig.host.experiment.video.analysis import analyse
    from spinrig.host.experiment.video.export import summary, write_track

    if ruler_m is not None and ruler is None:
        from spinrig.host.base.errors import BadInput

        raise BadInput("--ruler-m goes with --ruler X1,Y1,X2,Y2: give the two marks' pixels too")
    _writable(plot_path, "--plot")
    _writable(track_path, "--track")
    if plot_path is not None:
        from spinrig.host.cli.session import simulation_errors
        from spinrig.sim.plots import _pyplot

        with simulation_errors():
            _pyplot()  # refuse before the analysis when matplotlib is missing
    result = analyse(file, fps=fps, ruler=ruler, ruler_m=ruler_m, scale=scale, origin=origin)
    if plot_path is not None:
        from spinrig.host.experiment.video.plot import plot

        plot(result, plot_path)
    if track_path is not None:
        write_track(result, track_path)
    if as_json or options.json:
        emit_json(result.to_dict())
    else:
        click.echo(summary(result))
        if plot_path is not None:
            click.echo(f"  picture     {plot_path}")
