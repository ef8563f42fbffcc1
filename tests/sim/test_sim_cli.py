"""`rig predict`, `rig table`, `rig aim`: output, JSON/CSV, plots, and one-line errors with exit 2."""

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import spinrig.host.cli.simulation as cli
from spinrig import sim
from spinrig.sim.datasets import essay_table1, essay_table4
from spinrig.sim.profiles import MODELS

RIG = Path(__file__).resolve().parents[2] / ".venv" / "bin" / "rig"


def run(command, *args):
    result = CliRunner().invoke(command, [str(a) for a in args])
    return result


def test_predict_shows_distances_units_and_the_picture():
    result = run(cli.predict, -10)
    assert result.exit_code == 0, result.output
    expected = sim.predict(-10)
    assert f"{expected.distance_m:.3f} m" in result.output
    assert f"{expected.first_bounce_m:.3f} m" in result.output
    assert "backspin" in result.output and "profile rig" in result.output
    assert "└" in result.output and "✱" in result.output


def test_predict_says_how_well_its_profile_predicted_settings_it_never_saw():
    shipped = sim.load_profile("rig").provenance
    lines = run(cli.predict, -10).output.splitlines()
    check = next(line for line in lines if line.startswith("  model check"))
    assert f"± {shipped['loo_rms_m']:.3f} m per shot at an unmeasured spin" in check
    assert "the essay's Tables 2-3" in check
    physics = run(cli.predict, -10, "--profile", "physics").output
    assert "profile physics records no fit to measurements" in physics
    for args in (["--model", "roll"], ["--set", "mu=0.3"], ["--model", "essay"]):
        assert "model check" not in run(cli.predict, -10, *args).output, "the fit's figure does not apply"


def test_predict_json_is_one_object_with_the_prediction():
    doc = json.loads(run(cli.predict, 10, "--json").output)
    expected = sim.predict(10)
    assert doc["spin_hz"] == 10 and doc["distance_m"] == expected.distance_m
    assert doc["first_bounce_m"] == expected.first_bounce_m
    assert set(doc["bounce_velocity"]) == {"vx_in", "vy_in", "vx_out", "vy_out"}
    assert len(doc["flight_times_s"]) == 2 and "uncertainty" not in doc


@pytest.mark.parametrize("method", ["minmax", "mc"])
def test_predict_json_carries_the_uncertainty_when_asked(method):
    doc = json.loads(run(cli.predict, 12, "--uncertainty", method, "--seed", 3, "--json").output)
    u = doc["uncertainty"]
    assert u["method"] == method and u["min_m"] <= doc["distance_m"] <= u["max_m"]
    if method == "mc":
        assert u["std_m"] > 0 and u["ci95_m"][0] < u["mean_m"] < u["ci95_m"][1] and u["n"] == 1000


def test_model_options_reach_the_simulation():
    doc = json.loads(
        run(
            cli.predict,
            8,
            "--model",
            "grip",
            "--aero",
            "cross",
            "--profile",
            "physics",
            "--set",
            "e_x=0.4",
            "--set",
            "mu=0.5",
            "--json",
        ).output
    )
    expected = sim.predict(8, model="grip", aero="cross", profile="physics", e_x=0.4, mu=0.5)
    assert doc["distance_m"] == expected.distance_m and doc["model"] == "grip"


def test_negative_spins_parse_wherever_they_stand():
    a = json.loads(run(cli.predict, "--json", -12).output)
    b = json.loads(run(cli.predict, -12, "--json").output)
    c = json.loads(run(cli.predict, "--json", "--set", "mu=0.4", "--", -12).output)
    assert a == b and a["spin_hz"] == -12 and c["params"]["mu"] == 0.4


def _unreachable_message(distance_m):
    with pytest.raises(sim.OutOfReach) as err:
        sim.aim(distance_m)
    return str(err.value)


@pytest.mark.parametrize(
    "args, message",
    [
        (("predict", 99), "spin must be between -16 and 16 Hz (negative = backspin), got 99"),
        (("predict", "fast"), "spin must be a number of Hz"),
        (("predict", 5, "--set", "friction=1"), "unknown parameter 'friction'; valid: mass, radius"),
        (("predict", 5, "--set", "mu=abc"), "mu=abc: 'abc' is not a number"),
        (("predict", 5, "--set", "mu"), "expected NAME=VALUE"),
        (("predict", 5, "--set", "e_y=3"), "e_y=3 is out of range 0.05..1"),
        (("predict", 5, "--profile", "nope"), "unknown profile 'nope'; available: physics, rig"),
        (("predict", 5, "--model", "bouncy"), "'bouncy' is not one of"),
        (("table", "--from", 5, "--to", -5), "--from 5 is above --to -5"),
        (("table", "--to", 20), "spin must be between -16 and 16 Hz"),
        (("table", "--csv", "--json"), "choose one of --csv and --json"),
        (("aim", 9), _unreachable_message(9)),
        (("aim", -1), "distance cannot be negative"),
        (
            (
                "predict",
                -16,
                "--set",
                "mass=0.01",
                "--set",
                "radius=0.15",
                "--set",
                "rho=2",
                "--set",
                "speed=30",
                "--profile",
                "physics",
            ),
            "does not come down",
        ),
    ],
)
def test_bad_input_exits_2_with_one_line(args, message):
    out = subprocess.run([str(RIG), *map(str, args)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out
    assert out.stdout == ""
    assert len(out.stderr.strip().splitlines()) == 1 and message in out.stderr, out.stderr


def test_rig_predict_runs_as_a_process_and_prints_one_json_object():
    out = subprocess.run([str(RIG), "predict", "10", "--json"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["distance_m"] == pytest.approx(sim.predict(10).distance_m, abs=1e-12)


def test_a_single_prediction_loads_neither_numpy_nor_scipy_nor_matplotlib():
    code = (
        "import sys, spinrig.host.cli.main, spinrig.host.cli.simulation, spinrig.sim; spinrig.sim.predict(10, trajectory=True); "
        "print(sorted(m for m in ('numpy', 'scipy', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "[]", out


def test_table_essay_json_reproduces_table_1():
    rows = json.loads(run(cli.table, "--model", "essay", "--from", -16, "--to", 16, "--step", 2, "--json").output)
    assert [r["spin_hz"] for r in rows] == [t.spin_hz for t in essay_table1()]
    for row, printed in zip(rows, essay_table1()):
        assert abs(row["distance_m"] - printed.distance_m) <= 0.001 and row["first_bounce_m"] > 2


def test_table_human_output_is_an_aligned_table():
    out = run(cli.table, "--from", -2, "--to", 2, "--step", 1).output.splitlines()
    assert out[0] == "model slide · aero stepanek · profile rig"
    assert [line.split()[0] for line in out[2:]] == ["-2.00", "-1.00", "0.00", "1.00", "2.00"]
    assert len({len(line) for line in out[2:]}) == 1


def test_table_with_uncertainty_gives_the_essays_columns_in_essay_mode():
    rows = json.loads(
        run(cli.table, "--model", "essay", "--from", 8, "--to", 10, "--uncertainty", "minmax", "--json").output
    )
    printed = {t.spin_hz: t for t in essay_table1()}
    for row in rows:
        assert abs(row["min_m"] - printed[row["spin_hz"]].min_m) < 0.0025
        assert abs(row["uncertainty_m"] - printed[row["spin_hz"]].uncertainty_m) < 0.0015


def test_table_csv_parses():
    text = run(cli.table, "--from", 0, "--to", 4, "--csv").output
    rows = list(csv.DictReader(io.StringIO(text)))
    assert [float(r["spin_hz"]) for r in rows] == [0, 2, 4]
    assert float(rows[0]["distance_m"]) == pytest.approx(sim.predict(0).distance_m, abs=1e-6)


def test_table_measured_puts_table_4_beside_every_model():
    result = run(cli.table, "--measured")
    assert result.exit_code == 0, result.output
    for name in MODELS:
        assert name in result.output
    assert "RMS (m)" in result.output and "leave-one-setting-out" in result.output
    rows = json.loads(run(cli.table, "--measured", "--json").output)
    assert len(rows) == len(essay_table4())
    for row, m in zip(rows, essay_table4()):
        assert row["measured_m"] == m.distance_m
        for name in MODELS:
            assert row["models"][name]["residual_m"] == pytest.approx(m.distance_m - row["models"][name]["distance_m"])
    flat = list(csv.DictReader(io.StringIO(run(cli.table, "--measured", "--csv").output)))
    assert {"slide_m", "slide_residual_m", "essay_residual_m"} <= set(flat[0])


def test_table_measured_states_the_fit_figures_a_user_profile_records():
    """A calibrated profile records fewer figures than the shipped one; the note gives those it has."""
    sim.save_user_profile(
        "court",
        {"mu": 0.41},
        description="x",
        provenance={
            "session": "court-3",
            "rms_m": 0.091,
            "loo_rms_m": 0.104,
            "loo_setting_rms_m": 0.0812,
            "method": "least squares",
        },
    )
    result = run(cli.table, "--measured", "--profile", "court")
    assert result.exit_code == 0, result.output
    assert "Profile court was fitted to session court-3:" in result.output
    assert "setting means: leave-one-setting-out 0.081 m" in result.output
    assert "single shots: RMS 0.091 m, leave-one-setting-out 0.104 m" in result.output


def test_aim_finds_the_spin_and_prints_it():
    target = sim.predict(-3.25).distance_m
    doc = json.loads(run(cli.aim, f"{target:.6f}", "--json").output)
    assert doc["spins_hz"] == [pytest.approx(-3.25, abs=1e-4)]
    assert "spin   -3.25 Hz (backspin)" in run(cli.aim, f"{target:.6f}").output


def test_the_groups_json_option_is_honoured():
    from spinrig.host.cli.main import cli as rig

    result = CliRunner().invoke(rig, ["--json", "predict", "-4"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["spin_hz"] == -4


def _png(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    return data


def test_plots_are_written(tmp_path):
    trajectory, graph = tmp_path / "t.png", tmp_path / "g.png"
    assert run(cli.predict, -10, "--plot", trajectory).exit_code == 0
    assert run(cli.table, "--measured", "--plot", graph).exit_code == 0
    _png(trajectory), _png(graph)


@pytest.fixture
def drawn(monkeypatch):
    """The figures the plots save, kept open for inspection (their PNGs are still written)."""
    import matplotlib.figure

    figures = []
    save = matplotlib.figure.Figure.savefig

    def keep(fig, *args, **kwargs):
        figures.append(fig)
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    return figures


def test_the_trajectory_plot_draws_the_asked_uncertainty_at_the_second_bounce(tmp_path, drawn):
    doc = json.loads(run(cli.predict, -10, "--uncertainty", "minmax", "--json", "--plot", tmp_path / "t.png").output)
    low, high = doc["uncertainty"]["min_m"], doc["uncertainty"]["max_m"]
    (ax,) = drawn[-1].axes
    labels = [t.get_text() for t in ax.texts]
    assert any(f"{low:.3f} .. {high:.3f} m (minmax)" in text for text in labels), labels
    bar = [c for c in ax.containers if c.has_xerr]
    assert len(bar) == 1
    (segment,) = bar[0].lines[2][0].get_segments()
    assert segment[:, 0] == pytest.approx([low, high])
    run(cli.predict, -10, "--plot", tmp_path / "plain.png")
    assert not [c for c in drawn[-1].axes[0].containers if c.has_xerr], "no bar without --uncertainty"


@pytest.mark.parametrize(
    "method, low_key, high_key", [("minmax", "min_m", "max_m"), ("mc", "ci95_low_m", "ci95_high_m")]
)
def test_the_table_plot_shades_the_asked_uncertainty(tmp_path, drawn, method, low_key, high_key):
    rows = json.loads(
        run(cli.table, "--step", "4", "--uncertainty", method, "--json", "--plot", tmp_path / "g.png").output
    )
    (ax,) = drawn[-1].axes
    (band,) = ax.collections
    edge = band.get_paths()[0].vertices
    assert edge[:, 1].min() == pytest.approx(min(r[low_key] for r in rows))
    assert edge[:, 1].max() == pytest.approx(max(r[high_key] for r in rows))
    assert "of the parameters' ±" in band.get_label()


def test_plotting_without_matplotlib_is_a_clear_message(tmp_path, monkeypatch):
    from spinrig.host.cli.main import cli as rig

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    result = CliRunner().invoke(rig, ["predict", "3", "--plot", str(tmp_path / "t.png")], prog_name="rig")
    assert result.exit_code == 2, result.output
    assert result.output.strip() == "rig predict: plotting needs matplotlib: pip install 'spinrig[plot]'"
    assert not (tmp_path / "t.png").exists()
