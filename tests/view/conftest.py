"""Fixtures of the live-view tests: Debian's Chromium through Playwright, `rig` on a pty with --view.

Nothing here skips: where `make setup` ran, the view's libraries and the browser are installed,
so a missing one fails its tests with one line naming `make setup`.
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiment"))
from view_support import require_chromium, require_view_extra  # noqa: E402


@pytest.fixture(autouse=True, scope="session")
def view_extra():
    require_view_extra()


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium for the module (Debian's: Playwright's own download is not used)."""
    path = require_chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=path, args=["--no-sandbox"])
        yield launched
        launched.close()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1920, "height": 1080})
    yield context.new_page()
    context.close()
