"""`rig session`, `rig report`, `rig calibrate`, `rig measure`, `rig view`: plan, shoot, log, report, calibrate, show."""

import shlex
from pathlib import Path

import click

import spinrig.host.base.errors as errors
import spinrig.host.experiment.campaign as campaign
import spinrig.host.experiment.measure as measurement
from spinrig.host.base.text import shown as visible
from spinrig.host.cli.exitcodes import simulation_errors
from spinrig.host.cli.main import json_flag, pass_options
from spinrig.host.cli.output import emit_json, plural, table, wrap, write_output, write_plot
from spinrig.host.cli.params import NEW_SESSION, RULER_LENGTH, SESSION, FiniteRange, OutputFile, Seconds, db_option
from spinrig.host.cli.sim_options import ASSIGNMENT, PROFILE, NewProfileName, SpinList, model_options
from spinrig.host.cli.video import analysis_options, video_options
from spinrig.host.cli.view import ViewAddress, live_view, view_option
from spinrig.host.experiment.limits import SEED_MAX
from spinrig.host.experiment.shotlog import ShotLog
from spinrig.sim.aero import AERO, DEFAULT_AERO
from spinrig.sim.fitting import RIG_FIT
from spinrig.sim.options import SimOptions
from spinrig.sim.profiles import MODELS

json_option = json_flag("One JSON value on stdout (as `rig --json`).")


class ModelProfile(click.ParamType):
    """MODEL or MODEL/PROFILE, e.g. roll or slide/physics (the profile defaults to the report's)."""

    name = "MODEL[/PROFILE]"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        model, _, profile = str(value).partition("/")
        if model not in MODELS:
            self.fail(f"{value!r}: model must be one of {', '.join(MODELS)}", param, ctx)
        return model, (PROFILE.convert(profile, param, ctx) if profile else None)


class ParameterList(click.ParamType):
    """Comma-separated simulation parameter names, e.g. mu,launch_vy_per_hz."""

    name = "NAME,NAME,..."

    def convert(self, value, param, ctx):
        if isinstance(value, (list, tuple)):
            return tuple(value)
        from spinrig.sim.params import NAMES

        names = tuple(n.strip() for n in str(value).split(",") if n.strip())
        unknown = [n for n in names if n not in NAMES]
        if unknown or not names:
            self.fail(f"unknown parameter {', '.join(unknown) or repr(value)}; valid: {', '.join(NAMES)}", param, ctx)
        if len(set(names)) != len(names):
            self.fail(f"{value!r} names a parameter twice", param, ctx)
        return names


# Video measurements: bounds wide enough for any camera and ruler, narrow enough that every
# result is a finite number
FRAMES = FiniteRange(min=0.1, max=1e6)
FPS = FiniteRange(min=1, max=1e7)
PIXELS = FiniteRange(min=0, max=1e7)
RULER_PIXELS = FiniteRange(min=0.1, max=1e7)


# ------------------------------------------------------------------------------ session group


@click.group()
def session():
    """Measurement campaigns: plan the shots, run them on the rig, keep every shot.

    \b
    Examples:
      rig session new spin-sweep --spins -12,-9.5,-7,-4,0,4,7,9.5,12 --trials 3
      rig --port emu:// session run spin-sweep
      rig session show spin-sweep
      rig session import --essay essay      the essay's own measurements, no rig needed
      rig report essay --plot graph4.png
    """


@session.command("new")
@click.argument("name", type=NEW_SESSION)
@click.option(
    "--spins",
    required=True,
    type=SpinList(" and use --trials for repeats"),
    help="Spin settings in Hz, comma-separated (negative = backspin).",
)
@click.option("--trials", type=click.IntRange(1, 100), default=3, show_default=True, help="Shots per setting.")
@click.option(
    "--order",
    type=click.Choice(campaign.ORDER_MODES),
    default="as-given",
    show_default=True,
    help="as-given: each setting's trials back to back; random: every round in a shuffled order.",
)
@click.option(
    "--seed",
    type=click.IntRange(0, SEED_MAX),
    default=None,
    help="Seed of the random order (default: drawn and stored).",
)
@click.option("--note", default="", help="Free text kept with the session (ball, court, pressure ...).")
@db_option
@pass_options
def session_new(options, name, spins, trials, order, seed, note, db):
    """Plan a campaign: every spin setting, TRIALS shots each, in the chosen order.

    \b
    Examples:
      rig session new sweep --spins -12,-9.5,-7,-4,0,4,7,9.5,12 --trials 3
      rig session new quick --spins -10,10 --trials 2 --order random --seed 7
    """
    import secrets

    if order == "random" and seed is None:
        seed = secrets.randbelow(2**31)
    slots = campaign.plan_slots(spins, trials, order, seed)
    with ShotLog(db) as log:
        made = log.create_session(name, slots, spins=spins, trials=trials, order_mode=order, seed=seed, note=note)
    if options.json:
        emit_json(
            {"name": made.name, "shots": len(slots), "spins": spins, "trials": trials, "order": order, "seed": seed}
        )
        return
    seeded = f", seed {seed}" if seed is not None else ""
    click.echo(
        f"session {name}: {plural(len(spins), 'setting')} x {plural(trials, 'trial')} = "
        f"{plural(len(slots), 'shot')}, order {order}{seeded}"
    )
    click.echo(f"run it with: rig session run {name}")


@session.command("run")
@click.argument("name", type=SESSION)
@model_options
@click.option("--keep-spinning", is_flag=True, help="Keep the motors running while results are typed.")
@click.option(
    "--timeout",
    type=Seconds(1.0, 600.0),
    default=30.0,
    show_default=True,
    help="Spin-up time allowed per shot before asking to retry or skip.",
)
@click.option(
    "--fps",
    type=FPS,
    default=measurement.DEFAULT_FPS,
    show_default=True,
    help="Frame rate behind frames:N spin entries.",
)
@click.option(
    "--ruler-m",
    type=RULER_LENGTH,
    default=measurement.DEFAULT_RULER_M,
    show_default=True,
    help="Length of the ruler mark behind px:P/ruler:R distance entries: 0.1, 10cm, 100mm.",
)
@click.option(
    "--first-bounce/--no-first-bounce",
    default=True,
    show_default=True,
    help="Also ask for the distance to the first bounce (Enter leaves it out).",
)
@click.option("--include-skipped", is_flag=True, help="Offer the slots skipped in earlier runs again.")
@video_options
@view_option
@db_option
@pass_options
def session_run(
    options,
    name,
    sim_options,
    keep_spinning,
    timeout,
    fps,
    ruler_m,
    first_bounce,
    include_skipped,
    video_ruler,
    video_ruler_m,
    video_scale,
    video_fps,
    view_address,
    db,
):
    """Shoot the campaign on the rig, slot by slot, logging every shot; resumes where it stopped.

    For each shot: the prediction, load the ball (Enter), spin up to READY, fire (confirm with y;
    with no valve fitted, open it when told and press Enter), then type the results. The SHOT
    event is logged the instant it arrives, each result in its own transaction.

    \b
    At every prompt: s = skip this shot, r = redo (fire it again), q = quit (motors stop).
    Entries: distance 3.31 | 331cm | px:P/ruler:R   spin -9.6 | frames:24 | frames:6x4 | 240/24
    (frames per turn at --fps; 6x4 = 6 frames per quarter turn, the essay's count; Enter
    takes the motor speeds at firing). Distance video:PATH analyses the shot's video
    (calibrated by --video-ruler/--video-scale) and, once confirmed, logs its 2nd bounce,
    1st bounce and spin.

    \b
    Examples:
      rig --port emu:// session run sweep
      rig session run sweep --keep-spinning --profile physics
      rig session run sweep --include-skipped
      rig session run sweep --view 0.0.0.0:8080        the table and Graph 4 on the projector
    """
    from spinrig.host.cli.output import Progress, Screen
    from spinrig.host.device.keys import KeyReader
    from spinrig.host.experiment.run import CampaignRun, OperatorInput, RunSettings

    settings = RunSettings(
        sim_options,
        keep_spinning=keep_spinning,
        spinup_timeout_s=timeout,
        fps=fps,
        ruler_m=ruler_m,
        ask_first_bounce=first_bounce,
        include_skipped=include_skipped,
        video_options=analysis_options(video_ruler, video_ruler_m, video_scale, video_fps),
    )
    progress = Progress(enabled=not options.json)
    screen = Screen(progress, results_to_stdout=not options.json)
    with ShotLog(db, create=False) as log:
        s = log.session(name)
        p = campaign.progress(log, s)
        if not p.open_slots(include_skipped):
            again = "" if include_skipped or not p.skipped else "; --include-skipped offers the skipped ones again"
            screen.say(campaign.done_line(name, p) + again)
            summary = {"session": name, "finished": True, "planned": p.n_planned, "measured": p.n_done}
        else:
            screen.say(
                f"session {name}: {p.n_done} of {p.n_planned} measured, {len(p.open_slots(include_skipped))} "
                f"to go · {sim_options.heading()} · log {log.path}"
            )
            from spinrig.host.experiment.report import model_label

            shown = (log.path, name, sim_options, model_label(sim_options))
            with (
                campaign.run_lock(log.path, name),
                live_view(view_address, f"rig session run {name}", session=shown) as live,
                KeyReader() as keys,
                options.connect(observer=live.observer) as rig,
            ):
                summary = CampaignRun(log, s, rig, OperatorInput(keys), screen, progress, settings).run()
    if options.json:
        emit_json(summary)


@session.command("list")
@json_option
@db_option
@pass_options
def session_list(options, db):
    """Every session in the shot log with its progress.

    \b
    Examples:
      rig session list
      rig session list --json
    """
    from spinrig.host.experiment.shotlog import NoShotLog

    rows = []
    try:
        with ShotLog(db, readonly=True) as log:
            for s in log.sessions():
                p = campaign.progress(log, s)
                rows.append(
                    {
                        "name": s.name,
                        "source": s.source,
                        "created_at": s.created_at,
                        "settings": len(s.spins),
                        "trials": s.trials,
                        "planned": p.n_planned,
                        "measured": p.n_done,
                        "skipped": len(p.skipped),
                        "pending": len(p.pending),
                    }
                )
    except NoShotLog as exc:
        if exc.given:  # a --db that names no file: a typo, not an empty log
            raise
    if options.json:
        emit_json(rows)
    elif not rows:
        click.echo("no sessions yet: `rig session new NAME --spins ...` or `rig session import --essay essay`")
    else:
        click.echo(
            table(
                [
                    [
                        r["name"],
                        r["source"],
                        r["created_at"][:16].replace("T", " "),
                        f"{r['settings']}x{r['trials']}",
                        f"{r['measured']}/{r['planned']}",
                        r["skipped"],
                    ]
                    for r in rows
                ],
                ["session", "source", "created (UTC)", "plan", "measured", "skipped"],
                align=["<", "<", "<", ">", ">", ">"],
            )
        )


@session.command("show")
@click.argument("name", type=SESSION)
@json_option
@db_option
@pass_options
def session_show(options, name, db):
    """A session's plan and every shot recorded for it (redone and skipped ones too).

    \b
    Examples:
      rig session show sweep
      rig session show sweep --json
    """
    from spinrig.host.experiment.session_files import session_document

    with ShotLog(db, readonly=True) as log:
        s = log.session(name)
        p = campaign.progress(log, s)
        if options.json:
            doc = session_document(log, s)
            doc["progress"] = {
                "planned": p.n_planned,
                "measured": p.n_done,
                "skipped": len(p.skipped),
                "pending": len(p.pending),
            }
            emit_json(doc)
            return
        click.echo(campaign.describe_session(s, p, log.shots(s)))


def _confirmed(question, yes):
    """--yes, or a y typed at the question (no answer, or the end of input, is a no)."""
    if yes:
        return True
    try:
        return click.confirm(question, default=False, err=True)
    except click.Abort:
        return False


@session.command("rename")
@click.argument("name", type=SESSION)
@click.argument("new_name", metavar="NEW_NAME", type=NEW_SESSION)
@click.option("--yes", is_flag=True, help="Do not ask for confirmation.")
@db_option
@pass_options
def session_rename(options, name, new_name, yes, db):
    """Give session NAME the name NEW_NAME (its plan and shots go with it).

    \b
    Examples:
      rig session rename swepe sweep
      rig session rename sweep sweep-court2 --yes
    """
    from spinrig.host.experiment.shotlog import SessionExists

    with ShotLog(db, create=False) as log:
        s = log.session(name)
        if new_name in log.session_names():
            raise SessionExists(new_name, "choose another name, or delete that session first")
        if not _confirmed(f"rename session {visible(name)} to {new_name}?", yes):
            raise errors.BadInput(f"session {visible(name)} not renamed (answer y, or give --yes)")
        with campaign.run_lock(log.path, name):
            log.rename_session(s, new_name)
    if options.json:
        emit_json({"renamed": name, "name": new_name})
    else:
        click.echo(f"session {visible(name)} is now {new_name}")


@session.command("delete")
@click.argument("name", type=SESSION)
@click.option("--force", is_flag=True, help="Delete even when shots are logged (a JSON backup is kept).")
@click.option("--yes", is_flag=True, help="Do not ask for confirmation.")
@db_option
@pass_options
def session_delete(options, name, force, yes, db):
    """Remove session NAME from the shot log, e.g. one created with a mistyped name.

    A session with shots logged is refused unless --force; then it is first written to a
    re-importable JSON file in the `deleted` folder beside the log (`rig session import FILE`
    brings it back).

    \b
    Examples:
      rig session delete swepe
      rig session delete old-sweep --force --yes
    """
    from spinrig.host.experiment.session_files import backup_before_delete

    with ShotLog(db, create=False) as log:
        s = log.session(name)
        shots = log.shots(s)
        if shots and not force:
            raise errors.BadInput(
                f"session {visible(name)} has {plural(len(shots), 'shot record')}: give --force to delete it "
                f"(a JSON backup is kept), or `rig session rename {visible(shlex.quote(name))} NEW` to keep it"
            )
        what = f" and its {plural(len(shots), 'shot record')}" if shots else ""
        if not _confirmed(f"delete session {visible(name)}{what}?", yes):
            raise errors.BadInput(f"session {visible(name)} not deleted (answer y, or give --yes)")
        with campaign.run_lock(log.path, name):
            backup = backup_before_delete(log, s) if shots else None
            log.delete_session(s)
    if options.json:
        emit_json({"deleted": name, "shots": len(shots), "backup": str(backup) if backup else None})
    else:
        from spinrig.host.experiment.limits import NAME_RULE, valid_name

        again = "" if valid_name(name) else f" --name NEW ({NAME_RULE})"
        kept = f"; backup: {backup} (`rig session import {backup}{again}` restores it)" if backup else ""
        click.echo(f"deleted session {visible(name)}{kept}")


@session.command("export")
@click.argument("name", type=SESSION)
@click.option(
    "--csv",
    "csv_file",
    type=OutputFile(allow_dash=True),
    help="Write the shots as CSV to FILE ('-' for stdout).",
)
@json_option
@db_option
@pass_options
def session_export(options, name, csv_file, db):
    """Write a session out: --json (everything, re-importable) or --csv FILE (one row per shot).

    Without either option the CSV goes to stdout.

    \b
    Examples:
      rig session export sweep --csv sweep.csv
      rig session export sweep --json > sweep.json
    """
    from spinrig.host.experiment.session_files import session_document, shots_csv

    if csv_file is not None and options.json:
        raise click.UsageError("choose one of --csv FILE and --json")
    with ShotLog(db, readonly=True) as log:
        s = log.session(name)
        if options.json:
            emit_json(session_document(log, s))
            return
        text = shots_csv(log, s)
    if csv_file is None or str(csv_file) == "-":
        click.echo(text, nl=False)
    else:
        write_output(csv_file, text)
        click.echo(f"wrote {text.count(chr(10)) - 1} shots of {name} to {csv_file}", err=True)


@session.command("import")
@click.argument("file", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--essay", "essay_name", type=NEW_SESSION, help="Import the essay's measured Tables 2-3 as session NAME.")
@click.option("--name", type=NEW_SESSION, help="Session name (default: the exported name, or the CSV file's stem).")
@db_option
@pass_options
def session_import(options, file, essay_name, name, db):
    """Add a session from a file written by `session export` (JSON or CSV), or the essay's data.

    \b
    Examples:
      rig session import --essay essay
      rig session import sweep.json --name sweep-copy
      rig session import shots.csv
    """
    import spinrig.host.experiment.session_files as session_io

    if (file is None) == (essay_name is None):
        raise click.UsageError("give either a FILE to import or --essay NAME")
    from spinrig.host.experiment.shotlog import SessionExists

    with ShotLog(db) as log:
        try:
            made = (
                session_io.import_essay(log, essay_name) if essay_name else session_io.import_file(log, file, name=name)
            )
        except SessionExists as exc:
            again = "--essay NEW" if essay_name else f"{file} --name NEW"
            raise SessionExists(exc.name, f"import it under another name (`rig session import {again}`)") from None
        p = campaign.progress(log, made)
    if options.json:
        emit_json({"name": made.name, "planned": p.n_planned, "measured": p.n_done})
    else:
        click.echo(
            f"session {made.name}: {plural(p.n_done, 'measured shot')} of {p.n_planned} planned "
            f"({plural(len(made.spins), 'setting')} x {plural(made.trials, 'trial')}); "
            f"try `rig report {made.name}`"
        )


# ------------------------------------------------------------------------------ measure group


@click.group("measure")
def measure():
    """Turn video measurements into spin (Hz) and distance (m), as the essay measured them.

    The same notation works at the `rig session run` prompts (frames:24, frames:6x4, 240/24, px:P/ruler:R).

    \b
    Examples:
      rig measure spin --frames 24                      240 fps, one turn in 24 frames: 10.00 Hz
      rig measure distance --pixels 1490 --ruler-pixels 45
      rig measure video shot.mp4 --ruler 200,1010,1510,1010 --ruler-m 3   all of it from the video
    """


@measure.command("spin")
@click.option(
    "--frames",
    required=True,
    type=FRAMES,
    help="Frames one revolution takes (one quarter turn with --per quarter).",
)
@click.option(
    "--fps",
    type=FPS,
    default=measurement.DEFAULT_FPS,
    show_default=True,
    help="Frame rate of the video.",
)
@click.option(
    "--per",
    type=click.Choice(tuple(measurement.PER_FRACTIONS)),
    default="rev",
    show_default=True,
    help="What the frames span: a revolution, or a quarter turn as the essay counted.",
)
@click.option("--backspin", is_flag=True, help="Give the result as backspin (negative).")
@pass_options
def measure_spin(options, frames, fps, per, backspin):
    """Spin from a video: one revolution in FRAMES frames gives fps / FRAMES Hz.

    The essay counted the frames a marked line takes to turn a quarter (horizontal to vertical)
    and multiplied by 4: its 4.29, 3.75, 6.67, 7.50, 8.57 Hz are 240/56, 240/64, 240/36,
    240/32, 240/28.

    \b
    Examples:
      rig measure spin --frames 24              240 fps, 24 frames per turn: 10.00 Hz
      rig measure spin --frames 6 --per quarter the essay's count for 10 Hz
      rig measure spin --frames 28 --backspin   -8.57 Hz
    """
    hz = measurement.spin_from_frames(frames, fps, per) * (-1 if backspin else 1)
    if options.json:
        emit_json({"spin_hz": hz, "frames": frames, "fps": fps, "per": per})
    else:
        click.echo(
            f"{hz:.2f} Hz  ({fps:g} fps, {frames:g} frames per {'revolution' if per == 'rev' else per + ' turn'})"
        )


@measure.command("distance")
@click.option("--pixels", required=True, type=PIXELS, help="The distance in the video, in pixels.")
@click.option(
    "--ruler-pixels",
    required=True,
    type=RULER_PIXELS,
    help="The ruler's reference mark in the same frame, in pixels.",
)
@click.option(
    "--ruler-m",
    type=RULER_LENGTH,
    default=measurement.DEFAULT_RULER_M,
    show_default=True,
    help="The real length of that reference mark: 0.2, 20cm, 200mm.",
)
@pass_options
def measure_distance(options, pixels, ruler_pixels, ruler_m):
    """Distance from a video against a ruler: pixels / ruler_pixels x ruler_m.

    \b
    Examples:
      rig measure distance --pixels 1490 --ruler-pixels 45                 3.311 m
      rig measure distance --pixels 1490 --ruler-pixels 90 --ruler-m 0.2   the essay's 20 cm mark
    """
    metres = measurement.distance_from_pixels(pixels, ruler_pixels, ruler_m)
    if options.json:
        emit_json({"distance_m": metres, "pixels": pixels, "ruler_pixels": ruler_pixels, "ruler_m": ruler_m})
    else:
        click.echo(f"{metres:.3f} m  ({pixels:g} px against {ruler_pixels:g} px = {ruler_m:g} m)")


def _add_video_command():
    from spinrig.host.cli.video import measure_video, session_measure

    measure.add_command(measure_video)
    session.add_command(db_option(session_measure))


_add_video_command()


# ------------------------------------------------------------------------------ report, calibrate


class FigureSize(click.ParamType):
    """WIDTHxHEIGHT in inches, e.g. 8x6."""

    name = "WxH"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        width, sep, height = str(value).lower().partition("x")
        try:
            size = (float(width), float(height))
        except ValueError:
            size = None
        if not sep or size is None or not all(0.5 <= v <= 50 for v in size):
            self.fail(f"{value!r}: give WIDTHxHEIGHT in inches between 0.5 and 50, e.g. 8x6", param, ctx)
        return size


REPORT_FORMATS = ("text", "md", "latex", "csv", "json")
GRAPH_SIZE, GRAPH_DPI = (10, 7), 130  # Graph 4's size (in) and PNG resolution unless told
MAX_GRAPH_MPX = 40  # megapixels of a Graph 4 PNG (50x50 in at 600 dpi would be 900 Mpx, ~3.6 GB)


def _check_graph_pixels(size, dpi) -> None:
    width, height = size or GRAPH_SIZE
    dots = dpi or GRAPH_DPI
    mpx = width * dots * height * dots / 1e6
    if mpx > MAX_GRAPH_MPX:
        raise click.UsageError(
            f"--size {width:g}x{height:g} at --dpi {dots} is {mpx:,.0f} Mpx: Graph 4's PNG may have at most "
            f"{MAX_GRAPH_MPX} Mpx, give a smaller --size or --dpi"
        )


class BundleFolder(click.ParamType):
    """The folder `report --bundle` writes: not empty, not a file, its parent exists, writable.

    Checked when the command line is read, before the fit; the probe leaves nothing behind.
    Whether an existing folder may be written into (empty, an earlier bundle, or --force) is
    checked by the command, before it opens the log.
    """

    name = "DIR"

    def convert(self, value, param, ctx):
        import os

        if isinstance(value, Path):
            return value
        text = str(value)
        if not text.strip():
            self.fail("empty folder name: give the folder to write the bundle into", param, ctx)
        folder = Path(text)
        try:
            folder.stat()
        except FileNotFoundError:
            pass
        except OSError as exc:  # a name too long, a parent that is a file ...
            self.fail(f"cannot write {text}: {exc.strerror or exc}", param, ctx)
        if folder.exists() and not folder.is_dir():
            self.fail(f"{text} is a file: give a folder", param, ctx)
        parent = folder.absolute().parent
        if not folder.exists() and not parent.is_dir():
            self.fail(f"folder {parent} does not exist: create it first or give another folder", param, ctx)
        try:  # can the bundle be written there?
            if folder.exists():
                probe = folder / f".rig-report-probe-{os.getpid()}"
                probe.open("xb").close()
                probe.unlink()
            else:
                folder.mkdir()
                folder.rmdir()
        except OSError as exc:
            self.fail(f"cannot write into {text}: {exc.strerror or exc}", param, ctx)
        return folder


def _check_bundle_target(folder: Path, force: bool) -> None:
    """A non-empty folder is written into only when it holds an earlier bundle, or with --force."""
    import spinrig.host.experiment.lab_report as lab

    try:
        empty = not folder.exists() or not any(folder.iterdir())
    except OSError as exc:
        raise errors.BadInput(f"--bundle {folder}: cannot read the folder ({exc.strerror or exc})") from None
    if not (empty or force or lab.is_bundle(folder)):
        raise errors.BadInput(
            f"--bundle {folder}: the folder holds other files (it is not an earlier bundle of `rig report`): "
            "give an empty or new folder, or --force to write into it (its files of the bundle's names are replaced)"
        )


@click.command("report")
@click.argument("name", type=SESSION)
@model_options
@click.option(
    "--compare",
    multiple=True,
    type=ModelProfile(),
    help="Another model curve on the plot (repeatable), e.g. roll or slide/physics.",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(REPORT_FORMATS),
    default="text",
    show_default=True,
    help="The table as text, Markdown (md), LaTeX, CSV or JSON; md and latex carry units and n.",
)
@click.option("--csv", "as_csv", is_flag=True, help="Same as --format csv.")
@json_option
@click.option(
    "--plot",
    type=OutputFile(),
    metavar="FILE.png|FILE.pdf",
    help="Draw the essay's Graph 4 for this session: shots, means with error bars, model curves.",
)
@click.option(
    "--bundle",
    type=BundleFolder(),
    metavar="DIR",
    help="Write what a lab report needs into DIR (new, empty, or an earlier bundle): table (CSV, "
    "Markdown), Graph 4 (PNG, PDF), calibration, raw shots, a README.",
)
@click.option("--force", is_flag=True, help="With --bundle: write into a folder that holds other files.")
@click.option("--title", help="Graph 4's title.")
@click.option(
    "--size",
    type=FigureSize(),
    metavar="WxH",
    help=f"Graph 4's size in inches, e.g. 8x6 (default 10x7; a PNG has at most {MAX_GRAPH_MPX} Mpx).",
)
@click.option("--dpi", type=click.IntRange(50, 600), help="Graph 4's PNG resolution (default 130).")
@db_option
@pass_options
def report(options, name, sim_options, compare, fmt, as_csv, plot, bundle, force, title, size, dpi, db):
    """Per setting: mean spin and distance, (max-min)/2 and standard deviation, model, residual.

    The model is evaluated at each setting's mean measured spin (as Graph 4 plots the points
    against the curve); residual = measured - model. A shot's spin is its video measurement
    when entered, else the motor speeds at the instant of firing, else the setting.

    \b
    Examples:
      rig session import --essay essay && rig report essay      the essay's Table 4
      rig report essay --profile physics --model roll
      rig report sweep --plot graph4.png --compare slide/physics --compare roll
      rig report sweep --json
      rig report sweep --format latex > table4.tex
      rig report sweep --bundle sweep-report/                  everything to hand in
    """
    import spinrig.host.experiment.report as rep

    chosen = {f for f, on in (("csv", as_csv), ("json", options.json)) if on}
    if fmt != "text":
        chosen.add(fmt)
    if len(chosen) > 1:
        raise click.UsageError(f"choose one output format, not {' and '.join(sorted(chosen))}")
    fmt = chosen.pop() if chosen else "text"
    if force and not bundle:
        raise click.UsageError("--force goes with --bundle DIR")
    if bundle or (plot and plot.suffix.lower() not in (".pdf", ".svg")):
        _check_graph_pixels(size, dpi)
    if bundle:
        _check_bundle_target(bundle, force)
    with ShotLog(db, readonly=True) as log:
        s = log.session(name)
        shots = rep.measured_shots(log, s)
        export = _export(log, s) if bundle else None
    with simulation_errors():
        rows = rep.with_predictions(rep.summarise(shots), sim_options)
        per_shot = rep.shot_rms(shots, sim_options)
        curves = [(rep.model_label(sim_options), sim_options)]
        curves += [
            (rep.model_label(o), o)
            for o in (SimOptions(model=m, aero=sim_options.aero, profile=p or sim_options.profile) for m, p in compare)
        ]

        def draw(path):
            return rep.plot_graph4(path, s, rows, shots, curves, title=title, size=size, dpi=dpi)

        if plot:
            write_plot(plot, draw)
        if bundle:
            written = _bundle(bundle, s, rows, sim_options, draw, export, db)
    table_title = (
        f"Session {s.name}: distance to the second bounce per spin setting, model {rep.model_label(sim_options)}"
    )
    if fmt == "json":
        emit_json(rep.as_records(rows))
    elif fmt == "csv":
        click.echo(rep.as_csv(rows), nl=False)
    elif fmt in ("md", "latex"):
        import spinrig.host.experiment.lab_report as lab

        click.echo((lab.as_markdown if fmt == "md" else lab.as_latex)(table_title, rows), nl=False)
    else:
        click.echo(rep.as_text(s, rows, sim_options, len(shots), per_shot))
    to_stderr = fmt != "text"
    if plot:
        click.echo(f"plot: {plot}", err=to_stderr)
    if bundle:
        click.echo(f"bundle: {plural(len(written), 'file')} in {bundle} (see {bundle / 'README.md'})", err=to_stderr)


def _export(log, s):
    from spinrig.host.experiment.session_files import session_document, shots_csv

    return shots_csv(log, s), session_document(log, s)


def _bundle(folder, s, rows, sim_options, draw, export, db):
    """report --bundle: the files, with the calibration of the built-in `rig` profile's fit when the data determine it."""
    import spinrig.host.experiment.calibrate as cal
    import spinrig.host.experiment.lab_report as lab
    import spinrig.host.experiment.report as rep
    from spinrig.sim import FitError

    with ShotLog(db, readonly=True) as log:
        try:
            result = cal.fit_session(
                log, s, RIG_FIT, model="slide", aero=DEFAULT_AERO, base_profile="physics", overrides={}
            )
            calibration = cal.as_text(s, result), cal.as_record(s, result)
        except FitError as exc:
            calibration = None, f"`rig calibrate {s.name}` refused to fit: {exc}"
    try:
        return lab.write_bundle(
            folder,
            session=s,
            rows=rows,
            table_title=f"Session {s.name}: distance to the second bounce per spin setting",
            model=rep.model_label(sim_options),
            plot=draw,
            export=export,
            calibration=calibration,
        )
    except OSError as exc:
        raise errors.BadInput(
            f"--bundle {folder}: cannot write there ({exc.strerror}): choose another folder"
        ) from None


@click.command("calibrate")
@click.argument("name", type=SESSION)
@click.option(
    "--fit",
    "fit_names",
    type=ParameterList(),
    default=",".join(RIG_FIT),
    show_default=True,
    help="Parameters to fit (the rest stay at the base profile's values); the default is the "
    "built-in `rig` profile's fit.",
)
@click.option(
    "--model",
    type=click.Choice(tuple(m for m in MODELS if m != "essay")),
    default="slide",
    show_default=True,
    help="Bounce law the parameters are fitted for.",
)
@click.option(
    "--aero", type=click.Choice(tuple(AERO)), default=DEFAULT_AERO, show_default=True, help="Drag/lift coefficient set."
)
@click.option(
    "--base-profile",
    type=PROFILE,
    default="physics",
    show_default=True,
    help="Where the parameters not fitted come from.",
)
@click.option(
    "--set",
    "assignments",
    type=ASSIGNMENT,
    multiple=True,
    metavar="NAME=VALUE",
    help="Hold a parameter at this value (repeatable).",
)
@click.option(
    "--video-bounce",
    is_flag=True,
    help="Hold e_y and mu at the values the session's videos measured (mu: bounces that slid throughout).",
)
@click.option(
    "--save-profile",
    type=NewProfileName(),
    metavar="PROFILE",
    help="Save the fit as a user profile for --profile PROFILE.",
)
@click.option("--description", help="Description stored in the saved profile.")
@json_option
@db_option
@pass_options
def calibrate(
    options, name, fit_names, model, aero, base_profile, assignments, video_bounce, save_profile, description, db
):
    """Least-squares fit of simulation parameters to a session's shots, each at its measured spin.

    Reports values with standard errors, their correlations, the RMS and the leave-one-setting-out
    RMS (each setting predicted by a fit without it). Refuses when the data cannot determine a
    parameter. A saved profile is a TOML file in $XDG_CONFIG_HOME/spinrig/profiles with its
    provenance, usable wherever --profile is (rig spin, predict, table, aim, report).

    \b
    Examples:
      rig calibrate essay                                 reproduces the built-in `rig` profile
      rig calibrate sweep --save-profile court2
      rig calibrate sweep --fit mu,e_y,launch_vy_per_hz --model slide
      rig calibrate sweep --model roll --fit mu --set e_y=0.7
      rig calibrate sweep --video-bounce                  e_y and mu as the videos measured them
    """
    import spinrig.host.experiment.calibrate as cal
    from spinrig.sim.profiles import user_profile_dir

    held = sorted(set(fit_names) & {name for name, _ in assignments})
    if held:
        raise click.BadParameter(
            f"{', '.join(held)} cannot be both fitted (--fit) and held (--set): drop it from one of them",
            param_hint="'--set'",
        )
    replacing = save_profile is not None and (user_profile_dir() / f"{save_profile}.toml").exists()
    with ShotLog(db, readonly=True) as log:
        s = log.session(name)
        held_note = None
        if video_bounce:
            measured, held_note = cal.video_constants(log, s)
            fit_names = tuple(n for n in fit_names if n not in measured)
            if not fit_names:
                raise click.BadParameter("nothing left to fit once e_y and mu are the videos'", param_hint="'--fit'")
            assignments = tuple(assignments) + tuple(measured.items())
        with simulation_errors():
            result = cal.fit_session(
                log, s, fit_names, model=model, aero=aero, base_profile=base_profile, overrides=dict(assignments)
            )
    saved = None
    if save_profile is not None:
        with simulation_errors():
            saved = cal.save_profile(save_profile, s, result, description)
    if options.json:
        video = {"video_bounce": held_note} if held_note else {}
        emit_json({**cal.as_record(s, result), "saved_profile": str(saved) if saved else None, **video})
        return
    if held_note:
        click.echo(wrap(held_note))
    click.echo(wrap(cal.as_text(s, result)))
    if saved:
        hint = "" if aero == DEFAULT_AERO else f" --aero {aero}"
        verb = "replaced the earlier" if replacing else "saved"
        click.echo(
            f"\n{verb} profile {save_profile} in {saved}: use it with --profile {save_profile}{hint} "
            f"(rig spin, predict, table, aim, report)"
        )


@click.command("view")
@click.argument("name", type=SESSION)
@click.option(
    "--at",
    "--view",
    "address",
    type=ViewAddress(),
    default="127.0.0.1:8080",
    envvar="RIG_VIEW",
    show_envvar=True,
    show_default=True,
    metavar="[HOST:]PORT",
    help="Where to serve the page (--view, as on the commands that hold the rig, says the same).",
)
@model_options
@db_option
@pass_options
def view(options, name, address, sim_options, db):
    """Serve session NAME's Table 4 and Graph 4 in a browser from the shot log alone (no rig).

    The page follows the log as shots are added, so it works beside a `rig session run` of the
    same session in another terminal. It only reads the log: a read-only copy will do (an older
    log is upgraded as by every command where it may be written, else read as it is). Ctrl-C
    ends it.

    \b
    Examples:
      rig view sweep                        http://127.0.0.1:8080/
      rig view sweep --at 0.0.0.0:8080      for a projector on the LAN
    """
    import time

    from spinrig.host.cli.view import announce
    from spinrig.host.experiment.report import model_label
    from spinrig.host.view.live import LiveView

    with ShotLog(db, readonly=True) as log:  # the page reads: a read-only copy will do, nothing is changed
        path = log.path
        log.session(name)  # a typo in NAME is one line now, not a page saying nothing
    session = (path, name, sim_options, model_label(sim_options))
    with LiveView(address, f"rig view {name}", session=session, live=False) as live:
        announce(live.url, address[0])
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
