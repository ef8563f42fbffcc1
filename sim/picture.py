"""A terminal picture of the flight: launch point, path, ground line, both bounces with distances."""

import dataclasses
import math

from spinrig.sim.params import sense

PATH_GLYPHS = {True: "·∘+~", False: ".o+~"}
MARKS = {True: ("●", "×", "✱", "─", "│", "└"), False: ("o", "x", "*", "-", "|", "+")}
MARGIN = 8  # columns for the height labels


def with_trajectory(result):
    """`result` if it carries its trajectory, else the same prediction recomputed with one."""
    if result.trajectory is not None:
        return result
    from spinrig.sim import predict

    again = predict(
        result.spin_hz, model=result.model, aero=result.aero, profile="physics", trajectory=True, **result.params
    )
    return dataclasses.replace(result, trajectory=again.trajectory)


def _label(result):
    return (
        f"{result.spin_hz:+g} Hz {sense(result.spin_hz)}, {result.model}/{result.profile}: first bounce "
        f"{result.first_bounce_m:.2f} m, second {result.distance_m:.2f} m"
    )


def render_trajectory(result_or_results, width=72, height=14, *, unicode=True, legend=None):
    """The flight(s) as text: `height` lines of picture (path, ground line, distance labels).

    result_or_results: one sim Prediction or several (drawn with different glyphs, one legend
    line each). legend: None = only when there are several; True/False to force.
    """
    results = [result_or_results] if hasattr(result_or_results, "distance_m") else list(result_or_results)
    results = [with_trajectory(r) for r in results]
    launch, first, second, ground, axis, corner = MARKS[unicode]
    rows = max(height - 2, 3)
    columns = max(width - MARGIN, 20)
    x_max = max(max(max(r.trajectory.x), r.distance_m) for r in results) * 1.04
    y_max = max(max(r.trajectory.y) for r in results) * 1.08
    grid = [[" "] * columns for _ in range(rows)]

    def cell(x, y):
        col = min(max(round(x / x_max * (columns - 1)), 0), columns - 1)
        row = min(max(round((1 - y / y_max) * (rows - 1)), 0), rows - 1)
        return row, col

    for glyph, r in zip(PATH_GLYPHS[unicode] * len(results), results):
        xs, ys = r.trajectory.x, r.trajectory.y
        for (x0, y0), (x1, y1) in zip(zip(xs, ys), zip(xs[1:], ys[1:])):
            pieces = max(2, math.ceil(2 * abs(x1 - x0) / x_max * columns), math.ceil(2 * abs(y1 - y0) / y_max * rows))
            for i in range(pieces + 1):
                row, col = cell(x0 + (x1 - x0) * i / pieces, y0 + (y1 - y0) * i / pieces)
                if grid[row][col] == " ":
                    grid[row][col] = glyph
        row, col = cell(0.0, ys[0])
        grid[row][col] = launch
    ground_line = [ground] * columns
    labels = [" "] * (columns + 12)
    for r in results:
        for mark, x in ((first, r.first_bounce_m), (second, r.distance_m)):
            col = cell(x, 0.0)[1]
            ground_line[col] = mark
            text = f"{x:.2f} m"
            start = max(0, min(col - len(text) // 2, len(labels) - len(text)))
            while start + len(text) < len(labels) and any(
                c != " " for c in labels[max(start - 1, 0) : start + len(text) + 1]
            ):
                start += 1
            labels[start : start + len(text)] = text
    launch_height = max(r.trajectory.y[0] for r in results)
    top_row = cell(0.0, launch_height)[0]
    lines = []
    for i, row in enumerate(grid):
        tag = f"{launch_height:.2f} m" if i == top_row else ""
        lines.append(f"{tag:>{MARGIN - 2}} {axis}" + "".join(row).rstrip())
    lines.append(f"{'0':>{MARGIN - 2}} {corner}" + "".join(ground_line))
    lines.append(" " * MARGIN + "".join(labels).rstrip())
    if legend or (legend is None and len(results) > 1):
        for glyph, r in zip(PATH_GLYPHS[unicode], results):
            lines.append(f"{'':{MARGIN - 2}}{glyph} {_label(r)}")
    return "\n".join(lines)
