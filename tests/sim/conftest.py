"""Fixtures for the simulation tests: no user profiles or RIG_* settings from the developer's machine."""

import pytest


@pytest.fixture(autouse=True)
def isolated_profiles(monkeypatch, tmp_path):
    """User profiles in a temp dir; RIG_MODEL/RIG_AERO/RIG_PROFILE/RIG_JSON unset."""
    for name in ("RIG_MODEL", "RIG_AERO", "RIG_PROFILE", "RIG_JSON"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    return tmp_path / "config" / "spinrig" / "profiles"


@pytest.fixture
def show(request):
    """show(text): print to the terminal even while pytest captures output (figures for the log)."""
    capture = request.config.pluginmanager.getplugin("capturemanager")

    def write(text):
        with capture.global_and_fixture_disabled():
            print(f"\n{text}", flush=True)

    return write
