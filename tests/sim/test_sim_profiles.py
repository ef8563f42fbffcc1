"""Profiles: the built-ins, user TOML files (save, load, list, errors), and --profile accepting them."""

import tomllib

import pytest
from click.testing import CliRunner

import spinrig.host.cli.simulation as cli
from spinrig import sim
from spinrig.sim.profiles import ProfileError


def test_built_ins_are_listed_and_loaded():
    assert sim.list_profiles()[:2] == ["physics", "rig"]
    physics = sim.load_profile("physics")
    assert physics.params == {} and physics.values()["mu"] == 0.654
    assert physics.plus_minus()["mu"] == 0.030
    rig = sim.load_profile("rig")
    assert rig.model == "slide" and set(rig.params) == {"mu", "launch_vy_per_hz2"}


def test_rig_is_the_default_and_physics_one_flag_away():
    assert sim.predict(0).profile == "rig"
    assert sim.predict(0).distance_m != sim.predict(0, profile="physics").distance_m


def test_a_saved_user_profile_loads_lists_and_predicts(isolated_profiles):
    provenance = {
        "session": "court-3",
        "n_shots": 12,
        "rms_m": 0.05,
        "settings": [-10.0, 0.0, 10.0],
        "fit": {"method": "least_squares", "loo_rms_m": 0.07},
    }
    path = sim.save_user_profile(
        "myrig",
        {"mu": 0.41, "e_y": 0.7, "launch_vy_per_hz": 0.04},
        description="court 3, new balls",
        model="roll",
        provenance=provenance,
    )
    assert path == isolated_profiles / "myrig.toml"
    doc = tomllib.loads(path.read_text())
    assert doc["profile"] == {"name": "myrig", "description": "court 3, new balls", "model": "roll"}
    assert doc["provenance"] == provenance
    assert "myrig" in sim.list_profiles()
    profile = sim.load_profile("myrig")
    assert profile.params == {"mu": 0.41, "e_y": 0.7, "launch_vy_per_hz": 0.04} and profile.model == "roll"
    r = sim.predict(-10, profile="myrig")
    assert r.model == "roll" and r.params["e_y"] == 0.7
    assert (
        r.distance_m
        == sim.predict(-10, model="roll", profile="physics", mu=0.41, e_y=0.7, launch_vy_per_hz=0.04).distance_m
    )
    assert list(isolated_profiles.iterdir()) == [path]  # no temp file left behind


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_a_saved_profile_gets_the_permissions_of_a_plain_file(isolated_profiles, umask):
    import os

    previous = os.umask(umask)
    try:
        path = sim.save_user_profile("perm", {"mu": 0.4}, description="x")
    finally:
        os.umask(previous)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_provenance_may_hold_numpy_values_lists_and_tables():
    import numpy as np

    provenance = {
        "rms_m": np.float64(0.05),
        "n": np.int64(27),
        "residuals_m": np.array([0.1, -0.2]),
        "ok": np.bool_(True),
        "table": {"names": ["a", "b"], "matrix": [[1.0, 0.5], [0.5, 1.0]]},
        "note": 'quotes " and \\ and ünïcode',
        "rows": [{"spin": -4.0}, {"spin": 4.0}],
    }
    path = sim.save_user_profile("np", {"mu": np.float64(0.41)}, description="x", provenance=provenance)
    doc = tomllib.loads(path.read_text())
    assert doc["params"]["mu"] == 0.41
    assert doc["provenance"] == {
        "rms_m": 0.05,
        "n": 27,
        "residuals_m": [0.1, -0.2],
        "ok": True,
        "table": {"names": ["a", "b"], "matrix": [[1.0, 0.5], [0.5, 1.0]]},
        "note": 'quotes " and \\ and ünïcode',
        "rows": [{"spin": -4.0}, {"spin": 4.0}],
    }
    with pytest.raises(TypeError, match="cannot write"):
        sim.save_user_profile("bad", {"mu": 0.4}, description="x", provenance={"when": object()})


def test_saving_again_replaces_the_user_profile():
    sim.save_user_profile("court", {"mu": 0.4}, description="first")
    sim.save_user_profile("court", {"mu": 0.5}, description="second")
    assert sim.load_profile("court").params == {"mu": 0.5}


@pytest.mark.parametrize(
    "name, params, message",
    [
        ("rig", {"mu": 0.4}, "built-in profile"),
        ("physics", {"mu": 0.4}, "built-in profile"),
        ("../evil", {"mu": 0.4}, "use letters, digits"),
        ("ok", {"friction": 0.4}, "unknown parameter 'friction'"),
        ("ok", {"mu": 7.0}, "out of range"),
    ],
)
def test_saving_refuses_bad_names_and_values(name, params, message):
    with pytest.raises(ProfileError, match=message):
        sim.save_user_profile(name, params, description="x")
    assert "ok" not in sim.list_profiles()


def test_unknown_profile_names_the_available_ones():
    with pytest.raises(ProfileError, match=r"unknown profile 'nope'; available: physics, rig"):
        sim.predict(0, profile="nope")


def test_a_broken_user_file_is_reported_with_its_path(isolated_profiles):
    isolated_profiles.mkdir(parents=True)
    (isolated_profiles / "broken.toml").write_text("[params\nmu = ")
    (isolated_profiles / "wrong.toml").write_text("[params]\nfriction = 0.3\n")
    with pytest.raises(ProfileError, match="broken.toml"):
        sim.load_profile("broken")
    with pytest.raises(ProfileError, match="wrong.toml.*unknown parameter 'friction'"):
        sim.load_profile("wrong")


def test_an_edited_user_profile_is_read_again():
    path = sim.save_user_profile("edit", {"mu": 0.4}, description="x")
    assert sim.load_profile("edit").params["mu"] == 0.4
    path.write_text(path.read_text().replace("mu = 0.4", "mu = 0.45"))
    import os

    os.utime(path, ns=(1, 10**18))
    assert sim.load_profile("edit").params["mu"] == 0.45


def test_cli_profile_option_accepts_user_profiles():
    sim.save_user_profile("mine", {"mu": 0.3}, description="x")
    result = CliRunner().invoke(cli.predict, ["4", "--profile", "mine", "--json"])
    assert result.exit_code == 0, result.output
    assert '"profile": "mine"' in result.output and '"mu": 0.3' in result.output
