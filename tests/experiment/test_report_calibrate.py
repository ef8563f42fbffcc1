"""`rig report` and `rig calibrate` on the essay's own data: Table 4, Graph 4, the shipped `rig` fit."""

import csv
import io
import math
import tomllib

import pytest
from experiment_support import one_line_error, rig, rig_json, xdg  # noqa: F401  (fixture)

from spinrig import sim
from spinrig.sim.datasets import essay_table4, essay_trials, table4_from_trials
from spinrig.sim.fitting import RIG_FIT

# Table 4 exactly as the essay prints it: average spin, its uncertainty, average distance, its uncertainty
TABLE4_PRINTED = [
    ("-12.00", "0.00", "3.542", "0.030"),
    ("-9.52", "0.72", "3.507", "0.031"),
    ("-6.95", "0.42", "3.314", "0.093"),
    ("-4.30", "0.31", "3.381", "0.079"),
    ("0.00", "0.00", "3.296", "0.019"),
    ("4.01", "0.27", "3.188", "0.108"),
    ("6.95", "0.42", "3.124", "0.109"),
    ("9.52", "0.72", "3.065", "0.046"),
    ("12.00", "0.00", "2.833", "0.084"),
]


@pytest.fixture
def essay(xdg):
    result = rig("session", "import", "--essay", "essay")
    assert result.exit_code == 0, result.stderr
    assert "27 measured shots of 27 planned (9 settings x 3 trials)" in result.stdout
    return "essay"


def test_the_imported_essay_session_holds_tables_2_and_3(essay):
    shots = rig_json("session", "export", "essay", "--json")["shots"]
    assert [(s["setting_hz"], s["trial"], s["spin_hz"], s["distance_m"]) for s in shots] == [
        (t.setting_hz, t.trial, t.spin_hz, t.distance_m) for t in essay_trials()
    ]
    assert {s["spin_source"] for s in shots} == {"video"}


def test_report_json_reproduces_table_4(essay):
    rows = rig_json("report", "essay", "--json")
    assert len(rows) == 9
    for row, printed in zip(rows, essay_table4()):
        assert row["n"] == 3
        assert row["spin_hz"] == pytest.approx(printed.spin_hz, abs=0.006)
        assert row["spin_unc_hz"] == pytest.approx(printed.spin_unc_hz, abs=0.006)
        assert row["distance_m"] == pytest.approx(printed.distance_m, abs=0.0006)
        assert row["distance_unc_m"] == pytest.approx(printed.distance_unc_m, abs=0.0006)
        assert row["residual_m"] == pytest.approx(row["distance_m"] - row["predicted_m"], abs=1e-12)
        assert row["predicted_m"] == pytest.approx(sim.predict(row["spin_hz"]).distance_m, abs=1e-9)
    assert rows[1]["spin_std_hz"] == pytest.approx(0.8256, abs=1e-4)  # sample sd of -10, -8.57, -10


def test_report_text_prints_table_4_digit_for_digit(essay):
    out = rig("report", "essay")
    assert out.exit_code == 0, out.stderr
    lines = [line.split() for line in out.stdout.splitlines()]
    body = [cells for cells in lines if len(cells) == 10 and cells[1] == "3"]
    assert [(c[2], c[3], c[5], c[6]) for c in body] == TABLE4_PRINTED
    rows = table4_from_trials()
    rms = math.sqrt(sum((r.distance_m - sim.predict(r.spin_hz).distance_m) ** 2 for r in rows) / len(rows))
    assert f"RMS residual {rms:.3f} m over 9 settings" in out.stdout


def test_report_csv_and_the_model_options(essay):
    table = list(csv.DictReader(io.StringIO(rig("report", "essay", "--csv").stdout)))
    assert len(table) == 9 and float(table[0]["distance_m"]) == pytest.approx(3.5423, abs=1e-4)
    physics = rig_json("report", "essay", "--json", "--profile", "physics", "--model", "roll")
    assert physics[0]["predicted_m"] == pytest.approx(
        sim.predict(-12.0, profile="physics", model="roll").distance_m, abs=1e-9
    )
    assert "unknown profile 'nope'" in one_line_error(rig("report", "essay", "--profile", "nope"), 2)
    assert "--set" in one_line_error(rig("report", "essay", "--set", "mu=abc"), 2)
    assert "model must be one of" in one_line_error(rig("report", "essay", "--compare", "bounce"), 2)


def test_report_plot_is_a_png_of_graph_4(essay, tmp_path):
    path = tmp_path / "graph4.png"
    out = rig("report", "essay", "--plot", path, "--compare", "slide/physics", "--compare", "roll")
    assert out.exit_code == 0, out.stderr
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 30_000


def test_report_refuses_a_session_without_measurements(xdg):
    rig_json("--json", "session", "new", "empty", "--spins", "4")
    assert "no measured shots yet" in one_line_error(rig("report", "empty"), 2)


def test_calibrate_on_the_essay_reproduces_the_shipped_rig_profile(essay):
    fitted = rig_json("calibrate", "essay", "--json")
    shipped = sim.load_profile("rig")
    assert fitted["fit"] == list(RIG_FIT) == ["mu", "launch_vy_per_hz2"] and fitted["model"] == "slide"
    for name in fitted["fit"]:
        assert fitted["values"][name] == pytest.approx(shipped.params[name], rel=1e-6)
        assert fitted["standard_errors"][name] == pytest.approx(shipped.uncertainty[name], rel=1e-4)
    assert fitted["rms_m"] == pytest.approx(shipped.provenance["rms_m"], abs=1e-4)
    assert fitted["loo_rms_m"] == pytest.approx(shipped.provenance["loo_rms_m"], abs=1e-4)
    assert fitted["setting_rms_m"] == pytest.approx(shipped.provenance["setting_rms_m"], abs=1e-4)
    assert fitted["loo_setting_rms_m"] == pytest.approx(shipped.provenance["loo_setting_rms_m"], abs=1e-4)
    assert fitted["n_shots"] == 27 and fitted["n_settings"] == 9
    assert [s["setting_hz"] for s in fitted["settings"]] == [-12, -10, -7, -4, 0, 4, 7, 10, 12]
    text = rig("calibrate", "essay").stdout
    assert f"leave-one-setting-out RMS {shipped.provenance['loo_rms_m']:.3f} m per shot" in text
    assert "correlation" in text


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--fit", "mu,e_y,launch_vy_per_hz"], "do not determine e_y"),
        (["--fit", "e_x"], "e_x does not change the predicted distance"),
        (["--fit", "mu,wobble"], "unknown parameter wobble"),
        (["--fit", "mu,mu"], "twice"),
        (["--save-profile", "rig"], "built-in profile"),
        (["--save-profile", "bad/name"], "profile name"),
        (["--fit", "mu", "--set", "mu=0.3"], "mu cannot be both fitted (--fit) and held (--set)"),
    ],
)
def test_calibrate_refuses_what_the_data_cannot_determine(essay, args, fragment):
    line = one_line_error(rig("calibrate", "essay", *args), 2)
    assert fragment in line and line.startswith("rig calibrate")


def test_calibrate_refuses_too_few_settings(xdg, tmp_path):
    path = tmp_path / "two.csv"
    path.write_text("setting_hz,trial,spin_hz,distance_m\n4,1,4,3.2\n4,2,4,3.1\n4,3,4,3.15\n")
    assert rig("session", "import", path).exit_code == 0
    assert "measure more settings" in one_line_error(rig("calibrate", "two"), 2)


def test_a_saved_profile_records_its_provenance_and_works_with_every_profile_option(essay, xdg):
    out = rig("calibrate", "essay", "--save-profile", "court1", "--description", "indoor court, March")
    assert out.exit_code == 0, out.stderr
    assert "saved profile court1" in out.stdout and "--profile court1" in out.stdout
    path = xdg["config"] / "spinrig" / "profiles" / "court1.toml"
    doc = tomllib.loads(path.read_text())
    assert doc["profile"] == {"name": "court1", "description": "indoor court, March", "model": "slide"}
    assert doc["params"]["mu"] == pytest.approx(sim.load_profile("rig").params["mu"], rel=1e-6)
    prov = doc["provenance"]
    assert prov["session"] == "essay" and prov["n_shots"] == 27 and prov["date"].startswith("20")
    assert prov["rms_m"] == pytest.approx(sim.load_profile("rig").provenance["rms_m"], abs=1e-4)
    assert "loo_rms_m" in prov and "setting_rms_m" in prov
    predicted = rig_json("predict", "10", "--profile", "court1", "--json")["distance_m"]
    assert predicted == pytest.approx(sim.predict(10).distance_m, abs=1e-6)
    assert len(rig_json("table", "--profile", "court1", "--json")) == 17
    assert rig_json("aim", "3.3", "--profile", "court1", "--json")["spins_hz"]
    assert rig_json("report", "essay", "--json", "--profile", "court1")[0]["predicted_m"] == pytest.approx(
        rig_json("report", "essay", "--json")[0]["predicted_m"], abs=1e-6
    )
    again = rig("calibrate", "essay", "--save-profile", "court1")
    assert again.exit_code == 0 and "replaced the earlier profile court1" in again.stdout, "never silently"


def test_a_setting_with_one_shot_claims_no_scatter(xdg, tmp_path):
    path = tmp_path / "few.csv"
    path.write_text("setting_hz,trial,spin_hz,distance_m\n4,1,4,3.2\n-4,1,-4,3.3\n-4,2,-4,3.4\n")
    assert rig("session", "import", path).exit_code == 0
    rows = {row["setting_hz"]: row for row in rig_json("report", "few", "--json")}
    assert rows[4.0]["n"] == 1 and rows[4.0]["distance_unc_m"] is None and rows[4.0]["spin_unc_hz"] is None
    assert rows[4.0]["distance_std_m"] is None
    assert rows[-4.0]["distance_unc_m"] == pytest.approx(0.05)
    text = rig("report", "few", "--plot", tmp_path / "few.png")
    assert text.exit_code == 0, text.stderr
    assert "3 measured shots at 2 settings" in text.stdout
    single = next(line for line in text.stdout.splitlines() if line.lstrip().startswith("4.00"))
    assert "0.000" not in single, "(max - min)/2 of one shot is no uncertainty of 0"
    assert (tmp_path / "few.png").stat().st_size > 10_000
