"""Plots (matplotlib, the `plot` extra; PNG or PDF by the file's suffix): flights, and the essay's Graph 4 with model curves."""

import numpy as np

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

    spread: an Uncertainty of the result's distance (a list of them, one per result), drawn as
    an interval bar on the ground at the second bounce and named in its label.
    """
    from spinrig.sim.picture import with_trajectory

    plt = _pyplot()
    results = [with_trajectory(r) for r in (results if isinstance(results, (list, tuple)) else [results])]
    spreads = list(spread) if isinstance(spread, (list, tuple)) else [spread] * len(results)
    step_pt = 30 if any(u is not None for u in spreads) else 16  # a label with its interval takes two lines
    fig, ax = plt.subplots(figsize=(10, 4), layout="constrained")
    ax.axhline(0, color="0.35", lw=2)
    for r, spread in zip(results, spreads):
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
                xytext=(0, -step_pt * (1 + results.index(r))),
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
    ax.set_ylim(-0.12 - step_pt / 90 * len(results), top * 1.35)  # room for every label under the ground
    ax.set_xlim(-0.1, max(r.distance_m for r in results) * 1.13)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=9)
    ax.set_title(title or "Predicted flight to the second bounce")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_graph4(
    curves,
    path,
    measured=None,
    title=None,
    measured_label="essay Table 4",
    shots=None,
    band=None,
    caption=None,
    size=(10, 6),
    dpi=130,
):
    """Distance to the second bounce vs spin (the essay's Graph 4); writes `path` (PNG, PDF, SVG by its suffix).

    curves: {label: (spins, distances)}, drawn in colours the measurements do not use (green
    first, as the essay drew its theory); a jump larger than 0.5 m is drawn as a gap.
    measured: per-setting means (spin_hz, spin_unc_hz, distance_m, distance_unc_m: Table 4's
    rows, or a session's) with their (max - min)/2 error bars, red for topspin and blue for
    backspin as in the essay (no bar where a setting has a single shot, whose unc is None);
    measured_label says whose they are, once, as the legend's title. Rows that carry a
    residual_m (measured - first curve) get a residual panel under the graph.
    shots: single trials (spin_hz, distance_m), drawn as faint dots behind the means.
    A row's or shot's setting_hz, when it has one, decides its colour (a 0 Hz setting's
    measured spin can be a hair off zero). With measurements the distance axis is zoomed onto
    them; a curve that leaves that window is drawn clipped at its edge, and the legend and an
    arrow at the edge say how far it goes.
    band: (spins, low, high, label): the spread of the first curve, shaded in its colour.
    caption: text under the figure (what the error bars and the band mean).
    size: (width, height) in inches; dpi: the PNG's resolution.
    """
    plt = _pyplot()
    colours = ("tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:gray", "tab:olive")
    styles = ("-", "--", "-.", ":")
    senses = (
        ("topspin", "tab:red", lambda hz: hz > 0),
        ("backspin", "tab:blue", lambda hz: hz < 0),
        ("no spin", "black", lambda hz: hz == 0),
    )
    measured, shots = list(measured or ()), list(shots or ())
    with_residuals = bool(measured) and all(getattr(m, "residual_m", None) is not None for m in measured)
    if with_residuals:
        fig, (ax, rax) = plt.subplots(
            2, 1, figsize=size, layout="constrained", sharex=True, gridspec_kw={"height_ratios": (3, 1)}
        )
    else:
        fig, ax = plt.subplots(figsize=size, layout="constrained")
        rax = None
    window = None
    if measured:  # keep the measurements readable; curves beyond them are clipped and marked
        low = [m.distance_m - (m.distance_unc_m or 0) for m in measured] + [s.distance_m for s in shots]
        high = [m.distance_m + (m.distance_unc_m or 0) for m in measured] + [s.distance_m for s in shots]
        window = (min(low) - 0.4, max(high) + 0.5)
    for i, (label, (spins, distances)) in enumerate(curves.items()):
        spins, distances = np.asarray(spins, float), np.asarray(distances, float)
        colour = colours[i % len(colours)]
        if window and (distances.min() < window[0] or distances.max() > window[1]):
            label += _off_scale(ax, spins, distances, window, colour)
        jumps = np.nonzero(np.abs(np.diff(distances)) > 0.5)[0] + 1
        spins, distances = np.insert(spins, jumps, np.nan), np.insert(distances, jumps, np.nan)
        ax.plot(spins, distances, styles[i % len(styles)], color=colour, lw=2, label=label)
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
        if not rows:
            continue
        bars = dict(xerr=[m.spin_unc_hz or 0 for m in rows], fmt="o", color=color, ms=7, capsize=4)
        ax.errorbar(
            [m.spin_hz for m in rows],
            [m.distance_m for m in rows],
            yerr=[m.distance_unc_m or 0 for m in rows],
            label=f"{kind}: mean ± (max-min)/2",
            **bars,
        )
        if rax is not None:
            rax.errorbar(
                [m.spin_hz for m in rows],
                [m.residual_m for m in rows],
                yerr=[m.distance_unc_m or 0 for m in rows],
                **bars,
            )
    for axis in (ax, rax) if rax is not None else (ax,):
        axis.axvline(0, color="0.6", lw=0.8)
        axis.grid(alpha=0.3)
    (rax or ax).set_xlabel("spin (Hz)   negative = backspin, positive = topspin")
    ax.set_ylabel("distance to the second bounce (m)")
    if rax is not None:
        rax.axhline(0, color=colours[0], lw=1.5)
        rax.set_ylabel("measured − model (m)")
    ax.legend(fontsize=9, loc="best", title=measured_label if measured else None, title_fontsize=9)
    ax.set_title(title or "Distance to the second bounce vs spin")
    if caption:
        fig.text(0.01, 0.0, caption, fontsize=8, ha="left", va="bottom", wrap=True)
        fig.get_layout_engine().set(rect=(0, 0.06, 1, 0.94))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _off_scale(ax, spins, distances, window, colour):
    """Mark where a curve leaves the window (an arrow at the edge) and say in its label how far it goes."""
    above, below = distances > window[1], distances < window[0]
    notes = []
    for outside, edge, words, extreme in (
        (above, window[1], "up to", distances.max()),
        (below, window[0], "down to", distances.min()),
    ):
        if outside.any():
            x = spins[np.argmax(outside)]
            marker = "^" if edge == window[1] else "v"
            ax.plot([x], [edge], marker, color=colour, ms=9, clip_on=False)
            notes.append(f"{words} {extreme:.2f} m")
    return f" (leaves the window, {', '.join(notes)}: drawn clipped)"
