"""`rig report --format md|latex` and `--bundle DIR`: Table 4 with units and n, and what a student hands in."""

from __future__ import annotations

import json
import re
from pathlib import Path

from spinrig.host.experiment.report import SettingSummary, as_csv, fixed

# (heading, unit, attribute, decimals, signed): the columns of the table, in order
COLUMNS = (
    ("setting", "Hz", "setting_hz", 2, False),
    ("n", "", "n", None, False),
    ("spin", "Hz", "spin_hz", 2, False),
    ("± spin", "Hz", "spin_unc_hz", 2, False),
    ("sd spin", "Hz", "spin_std_hz", 2, False),
    ("distance", "m", "distance_m", 3, False),
    ("± distance", "m", "distance_unc_m", 3, False),
    ("sd distance", "m", "distance_std_m", 3, False),
    ("1st bounce", "m", "first_bounce_m", 3, False),
    ("n 1st bounce", "", "first_bounce_n", None, False),
    ("model", "m", "predicted_m", 3, False),
    ("residual", "m", "residual_m", 3, True),
)
FIRST_BOUNCE = {"first_bounce_m", "first_bounce_n"}
NOTE = (
    "n: shots behind spin and distance; ± = (max - min)/2 of the trials, as in the essay's Table 4; "
    "sd: sample standard deviation (blank for one shot); model at the setting's mean measured spin; "
    "residual = measured - model."
)


def _columns(rows):
    first = any(r.first_bounce_m is not None for r in rows)
    return [c for c in COLUMNS if first or c[2] not in FIRST_BOUNCE]


def _cell(row, column):
    _, _, attribute, places, signed = column
    value = getattr(row, attribute)
    if places is None:
        return str(value)
    return fixed(value, places, sign=signed)


def as_markdown(title: str, rows: list[SettingSummary]) -> str:
    columns = _columns(rows)
    head = [f"{h} ({u})" if u else h for h, u, *_ in columns]
    lines = [f"**{title}**", "", "| " + " | ".join(head) + " |", "|" + "|".join("---:" for _ in columns) + "|"]
    lines += ["| " + " | ".join(_cell(r, c) for c in columns) + " |" for r in rows]
    return "\n".join(lines + ["", NOTE, ""])


_LATEX_SPECIAL = {"&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{", "}": r"\}"}


def _latex(text: str) -> str:
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text).replace("±", r"$\pm$")


def as_latex(title: str, rows: list[SettingSummary]) -> str:
    columns = _columns(rows)
    head = " & ".join(_latex(h) + (f" ({_latex(u)})" if u else "") for h, u, *_ in columns)
    body = [" & ".join(_cell(r, c) for c in columns) + r" \\" for r in rows]
    return "\n".join(
        [
            r"\begin{table}[ht]",
            r"\centering",
            r"\begin{tabular}{" + "r" * len(columns) + "}",
            r"\hline",
            head + r" \\",
            r"\hline",
            *body,
            r"\hline",
            r"\end{tabular}",
            r"\caption{" + _latex(f"{title}. {NOTE}") + "}",
            r"\end{table}",
            "",
        ]
    )


README = """# {name}: lab report files

Written by `rig report {name} --bundle` on {date}. The model is {model}.

| file | what it is |
|---|---|
| table.csv | Table 4 of this session, one row per spin setting (unrounded, SI units: Hz, m) |
| table.md | the same table rounded as Table 4 is printed, with units and n, in Markdown |
| graph4.png, graph4.pdf | Graph 4: each setting's mean with (max - min)/2 error bars, the single shots, the model's curve and its shaded spread, the residuals below |
| shots.csv | every shot record as logged (measured, skipped and redone ones), one row each |
| session.json | the whole session, re-importable with `rig session import session.json` |
{calibration}
{note}
"""


BUNDLE_MARK = re.compile(r"# .*: lab report files\n\nWritten by `rig report .* --bundle` on ")


def is_bundle(folder: Path) -> bool:
    """Whether `folder` holds a bundle written earlier (its README.md is the one write_bundle writes)."""
    try:
        with open(folder / "README.md", encoding="utf-8", errors="replace") as readme:
            head = readme.read(1000)
    except OSError:
        return False
    return BUNDLE_MARK.match(head) is not None


def write_bundle(folder: Path, *, session, rows, table_title, model, plot, export, calibration) -> list[Path]:
    """The files a student hands in, written into `folder`; their paths.

    plot(path) draws Graph 4 to a .png or .pdf; export is (shots_csv_text, session_document);
    calibration is (text, record) of a fit of this session, or (None, reason) when it was refused.
    """
    from spinrig.host.base.clock import iso_utc

    folder.mkdir(exist_ok=True)  # its parent exists: `rig report` checked the folder first
    written = []

    def put(name, text):
        path = folder / name
        path.write_text(text, encoding="utf-8")
        written.append(path)

    put("table.csv", as_csv(rows))
    put("table.md", as_markdown(table_title, rows))
    for suffix in ("png", "pdf"):
        written.append(Path(plot(folder / f"graph4.{suffix}")))
    shots_text, document = export
    put("shots.csv", shots_text)
    put("session.json", json.dumps(document, indent=1) + "\n")
    text, record = calibration
    if text is not None:
        put("calibration.txt", text + "\n")
        put("calibration.json", json.dumps(record, indent=1) + "\n")
        line = "| calibration.txt, calibration.json | `rig calibrate` on these shots: fitted values with standard errors, correlations, leave-one-setting-out RMS |"
        note = ""
    else:
        line, note = "", f"No calibration: {record}."
    put(
        "README.md",
        README.format(name=session.name, date=iso_utc()[:10], model=model, calibration=line, note=note),
    )
    return written
