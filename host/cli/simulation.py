"""`rig predict`, `rig table`, `rig aim`: the simulation on the command line (registered by host/cli/main.py)."""

import csv
import io
import json
import textwrap
from dataclasses import replace

import click

from spinrig.host.base.text import wrap
from spinrig.host.cli.exitcodes import simulation_errors
from spinrig.host.cli.main import json_flag, pass_options
from spinrig.host.cli.output import write_plot
from spinrig.host.cli.params import SESSION, FiniteRange, OutputFile, SignedArgsCommand, db_option
from spinrig.host.cli.sim_options import DISTANCE_M, SPIN_HZ, SpinList, model_options, with_spin_range
from spinrig.host.device.replies import SPIN_LIMIT_HZ
from spinrig.sim.aero import DEFAULT_AERO
from spinrig.sim.params import sense
from spinrig.sim.profiles import MODELS, load_profile

UNCERTAINTY = click.Choice(("minmax", "mc"))
HEADINGS = {
    "min_m": "min (m)",
    "max_m": "max (m)",
    "uncertainty_m": "± (m)",
    "std_m": "sd (m)",
    "ci95_low_m": "95 % from",
    "ci95_high_m": "95 % to",
}
PLOT_STEP_HZ = 0.25


def _spread_text(u):
    if u is None:
        return ""
    if u.method == "mc":
        return f"   ± {u.std_m:.3f} m (1 sd, mc n={u.n}), 95 % {u.ci95_m[0]:.3f} .. {u.ci95_m[1]:.3f} m"
    return f"   ± {u.half_range_m:.3f} m (minmax {u.min_m:.3f} .. {u.max_m:.3f} m)"


@click.command(cls=SignedArgsCommand)
@click.argument("spins", metavar="HZ[,HZ...]", type=SpinList())
@model_options
@click.option(
    "--uncertainty",
    "method",
    type=UNCERTAINTY,
    help="Spread from the parameters' ±: minmax (box corners) or mc (Monte Carlo).",
)
@click.option(
    "-n", "--samples", type=click.IntRange(10, 100_000), default=1000, show_default=True, help="Monte Carlo samples."
)
@click.option("--seed", type=int, help="Monte Carlo seed (repeatable results).")
@json_flag("Print one JSON object (a list of them for several spins).")
@click.option(
    "--plot",
    type=OutputFile(),
    metavar="FILE.png",
    help="Also draw the flight into a PNG (or PDF); several spins share one figure.",
)
@pass_options
@with_spin_range
def predict(options, spins, sim_options, method, samples, seed, plot):
    """Predict where the ball lands at its second bounce, launched with spin HZ (−{limit}..{limit}, negative = backspin).

    \b
    Examples:
      rig predict -10                         rig profile (fitted to the essay's rig), slide law
      rig predict 10 --profile physics --model roll --set mu=0.5
      rig predict 12 --uncertainty mc --json
      rig predict -10,0,10 --plot flight.png  three spins in one figure
    """
    from spinrig import sim

    with simulation_errors():
        results = [sim.predict(spin, trajectory=True, **sim_options.kwargs()) for spin in spins]
        spreads = [
            sim.uncertainty(spin, method=method, n=samples, seed=seed, **sim_options.kwargs()) if method else None
            for spin in spins
        ]
        if plot:
            from spinrig.sim.plots import plot_trajectory

            write_plot(plot, lambda file: plot_trajectory(results, file, spread=spreads if method else None))
    if options.json:
        docs = []
        for result, spread in zip(results, spreads):
            doc = result.to_dict()
            if spread is not None:
                doc["uncertainty"] = spread.to_dict()
            docs.append(doc)
        click.echo(json.dumps(docs[0] if len(docs) == 1 else docs))
        return
    from spinrig.sim.picture import render_trajectory

    for n, (spin, result, spread) in enumerate(zip(spins, results, spreads)):
        if n:
            click.echo("")
        v = result.bounce_velocity
        click.echo(sim_options.spin_heading(spin))
        rows = (
            ("2nd bounce at", f"{result.distance_m:.3f} m{_spread_text(spread)}"),
            (
                "1st bounce at",
                f"{result.first_bounce_m:.3f} m   after {result.flight_times_s[0]:.3f} s, "
                f"then {result.flight_times_s[1]:.3f} s to the 2nd",
            ),
            ("bounce velocity", f"({v.vx_in:.2f}, {v.vy_in:+.2f}) → ({v.vx_out:.2f}, {v.vy_out:+.2f}) m/s"),
            ("spin after it", f"{result.spin_after_bounce_hz:+.1f} Hz ({sense(result.spin_after_bounce_hz)})"),
            ("model check", _model_check(sim_options)),
        )
        for label, value in rows if rows[-1][1] else rows[:-1]:
            click.echo(wrap(f"  {label:<16}{value}", indent=" " * 16))  # continued under the value
        click.echo(render_trajectory(result))
    if plot:
        click.echo(f"plot: {plot}")


def _model_check(sim_options):
    """How far the profile's own fit missed the measured shots of settings it never saw (its
    leave-one-setting-out RMS): the honest error of a prediction, beside the parameter spread.
    None where no such figure applies (the essay model, --set overrides, another model or aero)."""
    if sim_options.resolved_model() == "essay" or sim_options.params:
        return None
    profile = load_profile(sim_options.profile)
    prov = profile.provenance
    if "loo_rms_m" not in prov:
        return f"profile {profile.name} records no fit to measurements: `rig table --measured` compares it"
    if (profile.model or "slide") != sim_options.resolved_model() or prov.get("aero", DEFAULT_AERO) != sim_options.aero:
        return None
    data = prov.get("source") or (f"session {prov['session']}" if "session" in prov else "its data")
    data = data.split(",")[0]
    return f"± {prov['loo_rms_m']:.3f} m per shot at an unmeasured spin (leave-one-setting-out on {data})"


def _spins(start, stop, step):
    import numpy as np

    if start > stop:
        raise click.BadParameter(f"--from {start:g} is above --to {stop:g}", param_hint="'--from'")
    count = int(np.floor((stop - start) / step + 1e-9)) + 1
    if count > 10_000:
        raise click.BadParameter(f"{count} rows: use a larger --step", param_hint="'--step'")
    return np.round(start + step * np.arange(count), 9)


def _emit(rows, flat, as_json, as_csv, text):
    """rows as JSON, their flat form (one dict of scalars per row) as CSV, or the human `text()`."""
    if as_json:
        click.echo(json.dumps(rows))
    elif as_csv:
        out = io.StringIO()
        writer = csv.DictWriter(out, fieldnames=list(flat[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: (round(v, 6) if isinstance(v, float) else v) for k, v in row.items()} for row in flat)
        click.echo(out.getvalue(), nl=False)
    else:
        click.echo(text())


@click.command(cls=SignedArgsCommand)
@click.option("--from", "start", type=SPIN_HZ, default=-SPIN_LIMIT_HZ, show_default=True, help="First spin (Hz).")
@click.option("--to", "stop", type=SPIN_HZ, default=SPIN_LIMIT_HZ, show_default=True, help="Last spin (Hz).")
@click.option(
    "--step", type=FiniteRange(min=0.01, max=2 * SPIN_LIMIT_HZ), default=2.0, show_default=True, help="Spin step (Hz)."
)
@model_options
@click.option(
    "--measured",
    is_flag=True,
    help="Put the essay's measurements (Table 4) beside every model, with residuals and RMS.",
)
@click.option(
    "--session",
    "session_name",
    type=SESSION,
    help="With --measured: a session's per-setting means from the shot log instead of the essay's.",
)
@db_option
@click.option("--uncertainty", "method", type=UNCERTAINTY, help="Add min/max (minmax) or sd/95 % (mc) columns.")
@click.option("--csv", "as_csv", is_flag=True, help="Print CSV.")
@json_flag("Print one JSON list.")
@click.option(
    "--plot",
    type=OutputFile(),
    metavar="FILE.png",
    help="Draw distance vs spin (with --measured: the essay's Graph 4 with every model).",
)
@pass_options
def table(options, start, stop, step, sim_options, measured, session_name, db, method, as_csv, plot):
    """Distance to the second bounce for a range of spins (the essay's Table 1), or beside Table 4.

    \b
    Examples:
      rig table --model essay                 the essay's Table 1, 10 Hz jump included
      rig table --measured --plot graph4.png  every model against the measurements
      rig table --measured --session sweep    every model against your own session
      rig table --from -12 --to 12 --step 1 --uncertainty minmax --csv
    """
    as_json = options.json
    if as_csv and as_json:
        raise click.BadParameter("choose one of --csv and --json", param_hint="'--csv'")
    if session_name and not measured:
        raise click.BadParameter(
            "--session goes with --measured: rig table --measured --session NAME", param_hint="'--session'"
        )
    means, whose = _measurements(session_name, db) if measured else (None, None)
    with simulation_errors():
        if measured:
            rows, flat, text = _measured_rows(sim_options, means, whose)
        else:
            rows, text = _model_rows(_spins(start, stop, step), sim_options, method)
            flat = rows
        if plot:
            band = _band(rows, method) if not measured else None
            write_plot(plot, lambda file: _plot_table(file, start, stop, sim_options, means, whose, band=band))
    _emit(rows, flat, as_json, as_csv, text)
    if plot and not as_json:
        click.echo(f"plot: {plot}", err=as_csv)


def _model_rows(spins, sim_options, method):
    from spinrig import sim

    batch = sim.predict_many(spins, **sim_options.kwargs())
    rows = [
        {"spin_hz": float(s), "distance_m": float(d), "first_bounce_m": float(f)}
        for s, d, f in zip(spins, batch.distance_m, batch.first_bounce_m)
    ]
    for row in rows if method else ():
        u = sim.uncertainty(row["spin_hz"], method=method, seed=0, **sim_options.kwargs())
        row.update(
            {"min_m": u.min_m, "max_m": u.max_m, "uncertainty_m": u.half_range_m}
            if method == "minmax"
            else {"std_m": u.std_m, "ci95_low_m": u.ci95_m[0], "ci95_high_m": u.ci95_m[1]}
        )

    def text():
        extra = [k for k in rows[0] if k not in ("spin_hz", "distance_m", "first_bounce_m")]
        head = f"{'spin (Hz)':>10} {'distance (m)':>13} {'1st bounce (m)':>15}" + "".join(
            f"{HEADINGS[k]:>12}" for k in extra
        )
        lines = [sim_options.heading(), head]
        for row in rows:
            lines.append(
                f"{row['spin_hz']:>10.2f} {row['distance_m']:>13.3f} {row['first_bounce_m']:>15.3f}"
                + "".join(f"{row[k]:>12.3f}" for k in extra)
            )
        return "\n".join(lines)

    return rows, text


def _measurements(session_name, db):
    """(per-setting means, whose they are): a session's from the shot log, else the essay's Table 4."""
    if session_name is None:
        from spinrig.sim.datasets import essay_table4

        return essay_table4(), "Essay Table 4"
    import spinrig.host.experiment.report as rep
    from spinrig.host.experiment.shotlog import ShotLog

    with ShotLog(db, readonly=True) as log:
        return rep.summarise(rep.measured_shots(log, log.session(session_name))), f"Session {session_name}"


def _plus_minus(value, spec, width):
    """`±0.25` in `spec`, or blanks as wide where a single shot gives no spread."""
    return f"±{value:{spec}}" if value is not None else " " * (width + 1)


def _measured_rows(sim_options, table4, whose):
    """Measured means (Table 4 or a session's) beside every model with the chosen profile; residual = measured - model."""
    import numpy as np

    from spinrig import sim

    spins = np.array([m.spin_hz for m in table4])
    chosen = sim_options.resolved_model()
    options = {k: v for k, v in sim_options.kwargs().items() if k != "model"}
    batches = {model: sim.predict_many(spins, model=model, **options) for model in MODELS}
    rows = []
    for i, m in enumerate(table4):
        models = {
            name: {
                "distance_m": float(b.distance_m[i]),
                "first_bounce_m": float(b.first_bounce_m[i]),
                "residual_m": m.distance_m - float(b.distance_m[i]),
            }
            for name, b in batches.items()
        }
        rows.append(
            {
                "spin_hz": m.spin_hz,
                "spin_unc_hz": m.spin_unc_hz,
                "measured_m": m.distance_m,
                "measured_unc_m": m.distance_unc_m,
                "model": chosen,
                **models[chosen],
                "models": models,
            }
        )
    rms = {name: float(np.sqrt(np.mean([r["models"][name]["residual_m"] ** 2 for r in rows]))) for name in MODELS}

    def text():
        width = 16
        # every model with the same aero, profile and --set: the heading's all but its model
        shared = replace(sim_options, model="slide").heading().removeprefix("model slide · ")
        lines = [
            f"{whose} (measured) beside every model · {shared}; residual = measured − model",
            f"{'spin (Hz)':>13} {'measured (m)':>14} " + "".join(f"{name:>{width}}" for name in MODELS),
            f"{'':>13} {'':>14} " + "".join(f"{'model  resid':>{width}}" for _ in MODELS),
        ]
        for r in rows:
            cells = "".join(
                f"{r['models'][n]['distance_m']:>9.3f} {r['models'][n]['residual_m']:+6.3f}" for n in MODELS
            )
            lines.append(
                f"{r['spin_hz']:>7.2f}{_plus_minus(r['spin_unc_hz'], '<5.2f', 5)} {r['measured_m']:>8.3f}"
                f"{_plus_minus(r['measured_unc_m'], '.3f', 5)}" + cells
            )
        lines.append(f"{'RMS (m)':>13} {'':>14} " + "".join(f"{rms[n]:>{width}.3f}" for n in MODELS))
        lines.append("essay: the essay's program with its own constants.")
        lines.append(_fit_note(sim_options.profile))
        return "\n".join(lines)

    flat = [
        {k: v for k, v in r.items() if k != "models"}
        | {f"{n}_m": r["models"][n]["distance_m"] for n in MODELS}
        | {f"{n}_residual_m": r["models"][n]["residual_m"] for n in MODELS}
        for r in rows
    ]
    return rows, flat, text


def _fit_note(profile_name):
    prov = load_profile(profile_name).provenance
    if "loo_setting_rms_m" not in prov:
        return f"Profile {profile_name} records no fit."
    data = prov.get("source") or (f"session {prov['session']}" if "session" in prov else "its data")

    def figures(over, fitted, held_out):  # a profile saved elsewhere may record only some
        parts = [
            f"{text} {prov[key]:.3f} m"
            for text, key in (("RMS", fitted), ("leave-one-setting-out", held_out))
            if key in prov
        ]
        return f"{over}: {', '.join(parts)}"

    lines = [
        f"Profile {profile_name} was fitted to {data}:",
        figures("setting means", "setting_rms_m", "loo_setting_rms_m"),
        figures("single shots", "rms_m", "loo_rms_m")
        + (
            f"; trials of one setting scatter by {prov['within_setting_sd_m']:.3f} m (sd)"
            if "within_setting_sd_m" in prov
            else ""
        ),
    ]
    table = prov.get("residuals", {})
    if "loo_residual_m" in table:
        worst = sorted(zip(table["setting_hz"], table["loo_residual_m"]), key=lambda r: -abs(r[1]))[:2]
        lines.append("largest held-out residuals: " + ", ".join(f"{s:+g} Hz {r:+.3f} m" for s, r in worst))
    lines += textwrap.wrap("fit: " + prov.get("method", "?"), 96)
    return "\n  ".join(lines)


def _band(rows, method):
    """The table's uncertainty columns as a shaded band for the plot (None without --uncertainty)."""
    if not method or len(rows) < 2:
        return None
    low, high, words = (
        ("min_m", "max_m", "minmax spread")
        if method == "minmax"
        else ("ci95_low_m", "ci95_high_m", "95 % interval (Monte Carlo)")
    )
    return (
        [r["spin_hz"] for r in rows],
        [r[low] for r in rows],
        [r[high] for r in rows],
        f"{words} of the parameters' ±",
    )


def _plot_table(path, start, stop, sim_options, measured, whose, band=None):
    from spinrig import sim
    from spinrig.sim.plots import plot_graph4

    spins = _spins(start, stop, PLOT_STEP_HZ)
    options = {k: v for k, v in sim_options.kwargs().items() if k != "model"}
    models = MODELS if measured else (sim_options.resolved_model(),)
    curves = {}
    for model in models:
        label = "essay program (Table 1)" if model == "essay" else f"{model}, profile {sim_options.profile}"
        curves[label] = (spins, sim.predict_many(spins, model=model, **options).distance_m)
    plot_graph4(
        curves,
        path,
        measured=measured,
        measured_label=whose if measured else None,
        band=band,
        title=f"Distance to the second bounce: {whose} and the models" if measured else None,
    )


@click.command(cls=SignedArgsCommand)
@click.argument("distance", metavar="DISTANCE_M", type=DISTANCE_M)
@model_options
@json_flag("Print one JSON object.")
@pass_options
@with_spin_range
def aim(options, distance, sim_options):
    """The spins (−{limit}..{limit} Hz) that land the second bounce DISTANCE_M metres from the launch point.

    Every solution is listed when several spins land there; a distance no spin reaches is an
    error that gives the reachable range.

    \b
    Examples:
      rig aim 3.3                             rig profile, slide law
      rig aim 3.26 --model essay --json       the essay's program: two spins
      rig aim 3.0 --profile physics --model roll --set mu=0.5
    """
    from spinrig import sim

    with simulation_errors():
        try:
            spins = sim.aim(distance, limit_hz=SPIN_LIMIT_HZ, **sim_options.kwargs())
        except sim.OutOfReach as exc:
            raise click.BadParameter(f"{exc} ({sim_options.heading()})", param_hint="'DISTANCE_M'") from None
    if options.json:
        click.echo(
            json.dumps(
                {
                    "distance_m": distance,
                    "spins_hz": spins,
                    "model": sim_options.resolved_model(),
                    "aero": sim_options.aero,
                    "profile": sim_options.profile,
                }
            )
        )
        return
    click.echo(f"{distance:.3f} m · {sim_options.heading()}")
    for spin in spins:
        click.echo(f"  spin {spin:+7.2f} Hz ({sense(spin)})")
