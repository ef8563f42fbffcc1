"""PNG plots (matplotlib, the `plot` extra): a trajectory, and the essay's Graph 4 with model curves."""

from spinrig.sim.params import sense


class PlottingUnavailable(RuntimeError):
    """matplotlib is not installed."""


def _pyplot():
    try:
        import matplotlib
    except ImportError:
        raise PlottingUnavailable("plotting needs matplotlib: pip install 'spinrig[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def interval(spread):
    """(low, high, words) of an Uncertainty: minmax's extremes, or mc's 95 % interval."""
    if spread.method == "mc":
        return spread.ci95_m[0], spread.ci95_m[1], "95 % interval, Monte Carlo"
    return spread.min_m, spread.max_m, "minmax"


def plot_trajectory(results, path, title=None, spread=None):
    """Side view of each flight (m, true aspect ratio) with both bounces marked; writes `path`.

    spread: an Uncertainty of the (single) result's distance, drawn as an interval bar on the
    ground at the second bounce and named in its label.
    """
    from spinrig.sim.picture import with_trajectory

    plt = _pyplot()
    results = [with_trajectory(r) for r in (results if isinstance(results, (list, tuple)) else [results])]
    fig, ax = plt.subplots(figsize=(10, 4), layout="constrained")
    ax.axhline(0, color="0.35", lw=2)
    for r in results:
        radius = r.params["radius"]
        (line,) = ax.plot(
            r.trajectory.x,
            r.trajectory.y,
            lw=2,
            label=f"{r.spin_hz:+g} Hz ({sense(r.spin_hz)}), {r.model}, profile {r.profile}",
        )
        ax.plot([0], [r.trajectory.y[0]], "o", color=line.get_color(), ms=8)
        for name, x in (("1st bounce", r.first_bounce_m), ("2nd bounce", r.distance_m)):
            ax.plot([x], [radius], "v", color=line.get_color(), ms=9)
            text = f"{name} {x:.3f} m"
            if spread is not None and name == "2nd bounce":
                low, high, words = interval(spread)
                ax.errorbar(
                    [x],
                    [0],
                    xerr=[[x - low], [high - x]],
                    fmt="none",
                    ecolor=line.get_color(),
                    elinewidth=3,
                    capsize=6,
                    alpha=0.7,
                )
                text += f"\n{low:.3f} .. {high:.3f} m ({words})"
            ax.annotate(
                text,
                (x, 0),
                xytext=(0, -16 * (1 + results.index(r))),
                textcoords="offset points",
                ha="center",
                va="top",
                fontsize=10,
                color=line.get_color(),
            )
    ax.set_xlabel("horizontal distance from the launch point (m)")
    ax.set_ylabel("height of the ball's centre (m)")
    ax.set_aspect("equal")
    top = max(max(r.trajectory.y) for r in results)
    ax.set_ylim(-0.12 - 0.1 * len(results) - (0.1 if spread is not None else 0), top * 1.35)
    ax.set_xlim(-0.1, max(r.distance_m for r in results) * 1.13)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=9)
    ax.set_title(title or "Predicted flight to the second bounce")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_graph4(curves, path, measured=None, title=None, measured_label="essay Table 4", shots=None, band=None):
    """Distance to the second bounce vs spin (the essay's Graph 4).

    curves: {label: (spins, distances)}, drawn in colours the measurements do not use (green
    first, as the essay drew its theory); a jump larger than 0.5 m is drawn as a gap.
    measured: per-setting means (spin_hz, spin_unc_hz, distance_m, distance_unc_m: Table 4's
    rows, or a session's) with their (max - min)/2 error bars, red for topspin and blue for
    backspin as in the essay (no bar where a setting has a single shot, whose unc is None);
    measured_label says whose they are in the legend.
    shots: single trials (spin_hz, distance_m), drawn as faint dots behind the means.
    A row's or shot's setting_hz, when it has one, decides its colour (a 0 Hz setting's
    measured spin can be a hair off zero). With measurements the distance axis is zoomed onto
    them, and a curve that leaves the window says how far it goes.
    band: (spins, low, high, label): the spread of the first curve, shaded in its colour.
    """
    import numpy as np

    plt = _pyplot()
    colours = ("tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:gray", "tab:olive")
    styles = ("-", "--", "-.", ":")
    senses = (
        ("topspin", "tab:red", lambda hz: hz > 0),
        ("backspin", "tab:blue", lambda hz: hz < 0),
        ("no spin", "black", lambda hz: hz == 0),
    )
    measured, shots = list(measured or ()), list(shots or ())
    fig, ax = plt.subplots(figsize=(10, 6), layout="constrained")
    window = None
    if measured:  # keep the measurements readable; curves beyond them are marked off scale
        low = [m.distance_m - (m.distance_unc_m or 0) for m in measured] + [s.distance_m for s in shots]
        high = [m.distance_m + (m.distance_unc_m or 0) for m in measured] + [s.distance_m for s in shots]
        window = (min(low) - 0.4, max(high) + 0.5)
    for i, (label, (spins, distances)) in enumerate(curves.items()):
        spins, distances = np.asarray(spins, float), np.asarray(distances, float)
        if window and (distances.min() < window[0] or distances.max() > window[1]):
            label += (
                f" (off scale: up to {distances.max():.1f} m)"
                if distances.max() > window[1]
                else f" (off scale: down to {distances.min():.1f} m)"
            )
        jumps = np.nonzero(np.abs(np.diff(distances)) > 0.5)[0] + 1
        spins, distances = np.insert(spins, jumps, np.nan), np.insert(distances, jumps, np.nan)
        ax.plot(spins, distances, styles[i % len(styles)], color=colours[i % len(colours)], lw=2, label=label)
    if band is not None:
        spins, low, high, label = band
        ax.fill_between(spins, low, high, color=colours[0], alpha=0.2, lw=0, label=label)
    if window:
        ax.set_ylim(*window)

    def setting(item):
        return getattr(item, "setting_hz", item.spin_hz)

    for kind, color, belongs in senses:
        dots = [s for s in shots if belongs(setting(s))]
        if dots:
            ax.plot([s.spin_hz for s in dots], [s.distance_m for s in dots], ".", color=color, alpha=0.35, ms=6)
        rows = [m for m in measured if belongs(setting(m))]
        if rows:
            ax.errorbar(
                [m.spin_hz for m in rows],
                [m.distance_m for m in rows],
                xerr=[m.spin_unc_hz or 0 for m in rows],
                yerr=[m.distance_unc_m or 0 for m in rows],
                fmt="o",
                color=color,
                ms=7,
                capsize=4,
                label=f"measured mean ± (max-min)/2, {kind} ({measured_label})",
            )
    ax.axvline(0, color="0.6", lw=0.8)
    ax.set_xlabel("spin (Hz)   negative = backspin, positive = topspin")
    ax.set_ylabel("distance to the second bounce (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, loc="best")
    ax.set_title(title or "Distance to the second bounce vs spin")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
