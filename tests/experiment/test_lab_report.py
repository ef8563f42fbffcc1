"""What a class and its teacher need around the report: n per column, digits matching the uncertainty,
Markdown/LaTeX tables, the hand-in bundle, a session's own Table 4 beside the models, deleting and
renaming sessions, one distance notation, and the shot log from Python."""

import csv
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from experiment_support import one_line_error, rig, rig_json, xdg  # noqa: F401  (fixture)

from spinrig.host.base.digits import with_uncertainty

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def essay(xdg):
    assert rig("session", "import", "--essay", "essay").exit_code == 0
    return "essay"


@pytest.fixture
def firsts(xdg, tmp_path):
    """A session whose 1st bounce was measured for one shot of three at +4 Hz."""
    path = tmp_path / "firsts.csv"
    path.write_text(
        "setting_hz,trial,spin_hz,distance_m,first_bounce_m\n"
        "4,1,4,3.20,2.10\n4,2,4,3.25,\n4,3,4,3.22,\n-4,1,-4,3.30,\n-4,2,-4,3.40,\n"
    )
    assert rig("session", "import", path).exit_code == 0
    return "firsts"


# ---------------------------------------------------------------------------------- 6 and 7


@pytest.mark.parametrize(
    "value, error, unit, shown",
    [
        (0.0049203, 0.00048, "m/s/Hz^2", "0.00492 ± 0.00048 m/s/Hz^2"),
        (0.38906, 0.004835, "", "0.3891 ± 0.0048"),
        (12.3456, 1.5, "Hz", "12.3 ± 1.5 Hz"),
        (1234.5, 56.0, "", "1234 ± 56"),
    ],
)
def test_a_value_is_printed_to_the_digits_its_uncertainty_allows(value, error, unit, shown):
    assert with_uncertainty(value, error, unit) == shown


def test_calibrate_prints_units_and_matching_digits(essay):
    out = rig("calibrate", "essay")
    assert out.exit_code == 0, out.stderr
    assert re.search(r"launch_vy_per_hz2\s+0\.00426 ± 0\.00044 m/s/Hz\^2", out.stdout), out.stdout
    assert re.search(r"\bmu\s+0\.3891 ± 0\.0048\n", out.stdout), out.stdout


def test_report_shows_how_many_shots_each_column_rests_on(firsts):
    out = rig("report", "firsts")
    assert out.exit_code == 0, out.stderr
    header = next(line for line in out.stdout.splitlines() if line.startswith("set Hz"))
    assert header.split()[:2] == ["set", "Hz"] and "1st n" in header
    row = next(line.split() for line in out.stdout.splitlines() if line.lstrip().startswith("4.00"))
    assert row[1] == "3", "n: three shots behind spin and distance"
    assert row[8:10] == ["2.100", "1"], "the first bounce is the mean of one shot, and says so"


# ---------------------------------------------------------------------------------- lab report


def test_report_as_markdown_has_units_and_n_in_its_headings(firsts):
    out = rig("report", "firsts", "--format", "md")
    assert out.exit_code == 0, out.stderr
    lines = out.stdout.splitlines()
    head = next(line for line in lines if line.startswith("| setting"))
    assert "| setting (Hz) | n | spin (Hz) |" in head and "| 1st bounce (m) | n 1st bounce |" in head
    body = [line for line in lines if line.startswith("| 4.00")]
    assert body and body[0].split("|")[10].strip() == "1"


def test_the_first_bounce_count_is_in_every_format_and_the_bundle(firsts, tmp_path):
    by_setting = {r["setting_hz"]: r for r in rig_json("report", "firsts", "--json")}
    assert (by_setting[4.0]["first_bounce_m"], by_setting[4.0]["first_bounce_n"]) == (2.1, 1)
    assert (by_setting[-4.0]["first_bounce_m"], by_setting[-4.0]["first_bounce_n"]) == (None, 0)
    rows = list(csv.DictReader(io.StringIO(rig("report", "firsts", "--format", "csv").stdout)))
    assert [(r["setting_hz"], r["first_bounce_n"]) for r in rows] == [("-4.0", "0"), ("4.0", "1")]
    assert rig("report", "firsts", "--bundle", tmp_path / "b", "--dpi", "50").exit_code == 0
    table = list(csv.DictReader((tmp_path / "b" / "table.csv").open()))
    assert [r["first_bounce_n"] for r in table] == ["0", "1"]


def test_report_as_latex_is_a_table_with_units(essay):
    out = rig("report", "essay", "--format", "latex")
    assert out.exit_code == 0, out.stderr
    text = out.stdout
    assert text.startswith("\\begin{table}") and "\\end{tabular}" in text and "\\caption{" in text
    assert "setting (Hz) & n & spin (Hz) & $\\pm$ spin (Hz)" in text
    assert text.count("\\\\\n") == 10  # the heading and nine settings
    assert "-12.00 & 3 & -12.00 & 0.00" in text


def test_report_refuses_two_formats_at_once(essay):
    line = one_line_error(rig("report", "essay", "--format", "md", "--json"), 2)
    assert "choose one output format" in line


def test_the_bundle_holds_what_a_student_hands_in(essay, tmp_path):
    folder = tmp_path / "hand-in"
    out = rig("report", "essay", "--bundle", folder, "--compare", "roll/physics", "--title", "Class 5B", "--dpi", "80")
    assert out.exit_code == 0, out.stderr
    names = sorted(p.name for p in folder.iterdir())
    assert names == [
        "README.md",
        "calibration.json",
        "calibration.txt",
        "graph4.pdf",
        "graph4.png",
        "session.json",
        "shots.csv",
        "table.csv",
        "table.md",
    ]
    readme = (folder / "README.md").read_text()
    for name in names[1:]:
        assert name.split(".")[0] in readme, name
    assert len((folder / "shots.csv").read_text().splitlines()) == 28
    assert json.loads((folder / "calibration.json").read_text())["values"]["mu"] == pytest.approx(0.3891, abs=5e-4)
    assert "| setting (Hz) | n |" in (folder / "table.md").read_text()
    assert (folder / "graph4.png").read_bytes()[:4] == b"\x89PNG"
    assert (folder / "graph4.pdf").read_bytes()[:5] == b"%PDF-"
    again = rig("session", "import", folder / "session.json", "--name", "restored")
    assert again.exit_code == 0 and "27 measured shots" in again.stdout


def test_the_bundle_folder_is_checked_before_the_fit_and_a_users_folder_is_not_overwritten(essay, tmp_path):
    mine = tmp_path / "notes"
    mine.mkdir()
    (mine / "README.md").write_text("my own notes\n")
    line = one_line_error(rig("report", "essay", "--bundle", mine), 2)
    assert "holds other files" in line and "--force" in line
    assert [p.name for p in mine.iterdir()] == ["README.md"] and (mine / "README.md").read_text() == "my own notes\n"
    assert "empty folder name" in one_line_error(rig("report", "essay", "--bundle", ""), 2)
    missing = tmp_path / "no" / "such"
    line = one_line_error(rig("report", "essay", "--bundle", missing), 2)
    assert f"folder {tmp_path / 'no'} does not exist" in line and not (tmp_path / "no").exists()
    (tmp_path / "file").write_text("x")
    assert "is a file" in one_line_error(rig("report", "essay", "--bundle", tmp_path / "file"), 2)
    # refused before the log is read: a missing log is not even opened
    before_log = one_line_error(rig("report", "nosuch", "--bundle", mine, "--db", tmp_path / "none.sqlite3"), 2)
    assert "holds other files" in before_log
    assert "--force goes with --bundle" in one_line_error(rig("report", "essay", "--force"), 2)


def test_an_earlier_bundle_is_rewritten_and_force_writes_into_another_folder(essay, tmp_path):
    folder = tmp_path / "hand-in"
    assert rig("report", "essay", "--bundle", folder, "--dpi", "50").exit_code == 0
    (folder / "extra.txt").write_text("kept")
    again = rig("report", "essay", "--bundle", folder, "--dpi", "50")
    assert again.exit_code == 0, again.stderr
    assert (folder / "extra.txt").read_text() == "kept"
    mine = tmp_path / "notes"
    mine.mkdir()
    (mine / "todo.txt").write_text("mine")
    forced = rig("report", "essay", "--bundle", mine, "--force", "--dpi", "50")
    assert forced.exit_code == 0, forced.stderr
    assert (mine / "todo.txt").read_text() == "mine" and (mine / "table.csv").is_file()


@pytest.mark.parametrize(
    "args",
    [("--size", "50x50", "--dpi", "600"), ("--size", "50x50"), ("--size", "20x20", "--dpi", "400")],
)
def test_graph4_png_is_capped_in_pixels(essay, tmp_path, args):
    for target in (("--plot", tmp_path / "g.png"), ("--bundle", tmp_path / "b")):
        line = one_line_error(rig("report", "essay", *target, *args), 2)
        assert "at most 40 Mpx" in line, line
    assert not (tmp_path / "g.png").exists() and not (tmp_path / "b").exists()
    assert rig("report", "essay", "--plot", tmp_path / "g.pdf", *args).exit_code == 0  # a PDF is drawn as vectors


def test_graph4_pdf_first_page_renders(essay, tmp_path):
    """pdftoppm (poppler-utils, installed by make setup) renders the PDF's first page as a PNG."""
    pdf = tmp_path / "graph4.pdf"
    assert rig("report", "essay", "--plot", pdf, "--size", "8x6").exit_code == 0
    subprocess.run(["pdftoppm", "-f", "1", "-l", "1", "-r", "50", "-png", str(pdf), str(tmp_path / "page")], check=True)
    page = tmp_path / "page-1.png"
    assert page.read_bytes()[:4] == b"\x89PNG" and page.stat().st_size > 10_000
    import matplotlib.image

    height, width = matplotlib.image.imread(page).shape[:2]
    assert (width, height) == (400, 300), "8x6 inches at 50 dpi"


def test_graph4_names_the_session_once_and_marks_a_curve_that_leaves_the_window(essay, tmp_path, monkeypatch):
    import spinrig.sim.plots as plots

    seen = {}
    original = plots.plot_graph4

    def keep_figure(*args, **kwargs):
        import matplotlib.pyplot as plt

        saved = plt.close
        monkeypatch.setattr(plt, "close", lambda fig: seen.setdefault("figure", fig))
        try:
            return original(*args, **kwargs)
        finally:
            monkeypatch.setattr(plt, "close", saved)

    monkeypatch.setattr(plots, "plot_graph4", keep_figure)
    assert rig("report", "essay", "--plot", tmp_path / "g.png", "--compare", "roll/physics").exit_code == 0
    figure = seen["figure"]
    graph, residuals = figure.axes
    legend = graph.get_legend()
    labels = [t.get_text() for t in legend.get_texts()]
    assert legend.get_title().get_text() == "session essay"
    assert not any("essay" in label for label in labels), labels
    assert any("roll, profile physics (leaves the window, up to" in label for label in labels), labels
    assert any("spread" in label for label in labels), "the model's uncertainty band"
    assert residuals.get_ylabel() == "measured − model (m)"
    assert any("Error bars: (max - min)/2" in t.get_text() for t in figure.texts), "the caption"


def test_predict_draws_several_spins_in_one_figure(xdg, tmp_path):
    out = rig("predict", "-10,0,10", "--plot", tmp_path / "flight.png", "--json")
    assert out.exit_code == 0, out.stderr
    docs = json.loads(out.stdout)
    assert [d["spin_hz"] for d in docs] == [-10.0, 0.0, 10.0]
    assert (tmp_path / "flight.png").read_bytes()[:4] == b"\x89PNG"
    text = rig("predict", "-10,10")
    assert text.stdout.count("2nd bounce at") == 2


# ---------------------------------------------------------------------------------- 8


def test_table_measured_takes_a_session(firsts):
    rows = rig_json("table", "--measured", "--session", "firsts", "--json")
    assert [r["spin_hz"] for r in rows] == [-4.0, 4.0]
    assert rows[1]["measured_m"] == pytest.approx((3.20 + 3.25 + 3.22) / 3)
    text = rig("table", "--measured", "--session", "firsts")
    assert text.exit_code == 0 and text.stdout.startswith("Session firsts (measured) beside every model")
    line = one_line_error(rig("table", "--session", "firsts"), 2)
    assert "--session goes with --measured" in line


@pytest.mark.parametrize("session", [(), ("--session", "firsts")], ids=["essay", "session"])
def test_table_measured_names_what_every_model_was_computed_with(firsts, session):
    out = rig("table", "--measured", *session, "--profile", "physics", "--set", "mu=0.4", "--set", "e_y=0.7")
    assert out.exit_code == 0, out.stderr
    head = out.stdout.splitlines()[0]
    assert "beside every model · aero stepanek · profile physics · mu=0.4 · e_y=0.7; residual" in head, head


def test_a_refused_prediction_is_worded_once_by_the_command_line(xdg):
    import click

    from spinrig.host.base.errors import SimulationRefused
    from spinrig.host.cli.exitcodes import describe, simulation_errors
    from spinrig.host.experiment.forecast import forecast
    from spinrig.sim.options import SimOptions

    with pytest.raises(SimulationRefused) as refused:
        forecast(float("nan"), SimOptions())
    assert describe(refused.value) == ("rig: simulation: spin must be a finite number of Hz, got nan", 2)
    with click.Context(click.Command("predict"), info_name="rig predict"):
        with pytest.raises(SimulationRefused) as named:
            with simulation_errors():
                forecast(float("nan"), SimOptions())
        assert describe(named.value)[0] == "rig predict: simulation: spin must be a finite number of Hz, got nan"
        with pytest.raises(SimulationRefused) as direct:
            with simulation_errors():
                raise ValueError("at 99 Hz with these parameters the ball does not come down to the ground")
        assert describe(direct.value)[0].startswith("rig predict: simulation: at 99 Hz")


# ---------------------------------------------------------------------------------- 9


def test_a_mistyped_session_is_renamed_after_confirmation(xdg):
    assert rig("session", "new", "swepe", "--spins", "-10,10", "--trials", "2").exit_code == 0
    refused = rig("session", "rename", "swepe", "sweep")  # no answer: not renamed
    assert refused.exit_code == 2 and "not renamed" in refused.stderr
    from click.testing import CliRunner

    from spinrig.host.cli.main import main

    done = CliRunner().invoke(main, ["session", "rename", "swepe", "sweep"], input="y\n")
    assert done.exit_code == 0 and "session swepe is now sweep" in done.stdout
    assert [s["name"] for s in rig_json("session", "list", "--json")] == ["sweep"]
    assert "already" in one_line_error(rig("session", "rename", "sweep", "sweep", "--yes"), 2)


def test_deleting_refuses_logged_shots_unless_forced_and_keeps_a_backup(essay, xdg):
    refused = one_line_error(rig("session", "delete", "essay", "--yes"), 2)
    assert "27 shot records" in refused and "--force" in refused
    assert rig_json("session", "list", "--json")[0]["measured"] == 27, "nothing lost"
    done = rig("--json", "session", "delete", "essay", "--force", "--yes")
    assert done.exit_code == 0, done.stderr
    backup = Path(json.loads(done.stdout)["backup"])
    assert backup.parent == xdg["data"] / "spinrig" / "deleted"
    assert rig_json("session", "list", "--json") == []
    assert rig("session", "import", backup).exit_code == 0
    assert rig_json("report", "essay", "--json")[0]["n"] == 3, "the backup brings every shot back"


def test_an_empty_session_is_deleted_after_a_yes(xdg):
    from click.testing import CliRunner

    from spinrig.host.cli.main import main

    assert rig("session", "new", "oops", "--spins", "1", "--trials", "1").exit_code == 0
    kept = CliRunner().invoke(main, ["session", "delete", "oops"], input="n\n")
    assert kept.exit_code == 2 and [s["name"] for s in rig_json("session", "list", "--json")] == ["oops"]
    gone = CliRunner().invoke(main, ["session", "delete", "oops"], input="y\n")
    assert gone.exit_code == 0 and "deleted session oops" in gone.stdout and "backup" not in gone.stdout
    assert not (xdg["data"] / "spinrig" / "deleted").exists()


# ---------------------------------------------------------------------------------- 4


@pytest.mark.parametrize("typed", ["330cm", "3300mm", "3.3m", "3,3", "3.3"])
def test_aim_takes_the_notation_of_the_prompts(xdg, typed):
    assert rig_json("aim", typed, "--json")["distance_m"] == pytest.approx(3.3)


def test_aim_refuses_a_list_or_a_unit_slip_in_one_line(xdg):
    assert "not a number" in one_line_error(rig("aim", "3,3,4"), 2)
    assert "beyond 20 m" in one_line_error(rig("aim", "330"), 2)


# ---------------------------------------------------------------------------------- the API


def _python_blocks(markdown, after):
    text = markdown.split(after, 1)[1]
    return re.findall(r"```python\n(.*?)```", text.split("\n## ", 1)[0], re.S)


def test_the_documented_notebook_example_runs(essay, xdg):
    blocks = _python_blocks((ROOT / "host" / "EXPERIMENT.md").read_text(), "## The shot log from Python")
    assert len(blocks) == 2
    for block in blocks:
        proc = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert "essay" in proc.stdout or "setting_hz" in proc.stdout
    plain = subprocess.run([sys.executable, "-c", blocks[0]], capture_output=True, text=True, timeout=120).stdout
    assert "27 shots; first: -12.0 Hz" in plain
    assert plain.count(" n=3 ") == 9


def test_the_api_gives_plain_objects_that_outlive_the_log(essay):
    from spinrig.host.experiment import api

    with api.open_log() as log:
        shots = log.shots("essay")
        rows = log.table4("essay", profile="physics")
        assert [s.name for s in log.sessions()] == ["essay"]
    assert len(shots) == 27 and shots[0].distance_m == pytest.approx(3.509)
    assert [r.n for r in rows] == [3] * 9
    assert rows[0].residual_m == pytest.approx(rows[0].distance_m - rows[0].predicted_m)


def test_the_shots_dataframe_holds_the_measured_shots_with_the_export_columns_but_session(xdg, tmp_path):
    from spinrig.host.experiment import api

    plan = tmp_path / "mixed.csv"
    plan.write_text(
        "setting_hz,trial,distance_m,status,note\n4,1,3.3,ok,\n4,2,,skipped,skipped\n-4,1,,pending,\n-4,2,3.1,ok,\n"
    )
    assert rig("session", "import", plan, "--name", "mixed").exit_code == 0
    exported = rig("session", "export", "mixed", "--csv", "-")
    assert exported.exit_code == 0, exported.stderr
    export = list(csv.DictReader(io.StringIO(exported.stdout)))
    with api.open_log() as log:
        frame = log.dataframe("mixed")
        ids = [s.id for s in log.shots("mixed")]
    header = list(export[0])
    assert list(frame.columns) == ["id"] + [c for c in header if c != "session"], "as host/EXPERIMENT.md says"
    assert [r["status"] for r in export] == ["ok", "skipped", "pending", "ok"]
    assert list(frame["status"]) == ["ok", "ok"] and list(frame["id"]) == ids, "the measured shots only"
    assert list(frame["distance_m"]) == [3.3, 3.1]
    doc = " ".join((ROOT / "host" / "EXPERIMENT.md").read_text().split())
    assert "the columns of `rig session export --csv` but `session`, and the record's `id`" in doc


# ---------------------------------------------------------------------------------- 13


def test_the_readme_cites_the_essay_once_by_its_title_and_says_what_its_tables_are():
    readme = (ROOT / "README.md").read_text()
    title = (
        "The Effect of Rotational Speed on the\nHorizontal Distance that a Tennis Ball Travels Until Its Second Bounce"
    )
    assert readme.count(title) == 1
    source = readme.split("## The source", 1)[1].split("\n## ", 1)[0]
    for name in ("Table 1", "Tables 2 and 3", "Table 4", "Graph 4"):
        assert f"| {name} |" in source, name
