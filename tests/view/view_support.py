"""Where the live-view tests find Debian's Chromium, and the one-line failure when it is not there."""

import shutil
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"


def chromium_path(installed=CHROMIUM):
    """/usr/bin/chromium (Debian's package), else a chromium on PATH, else None."""
    return installed if Path(installed).exists() else shutil.which("chromium")


def require_chromium(installed=CHROMIUM):
    """The browser's path; a missing one fails the test (where `make setup` ran it is there, so
    its absence is a broken setup to fix, not a test to skip)."""
    path = chromium_path(installed)
    if path is None:
        pytest.fail(f"{installed} is missing: run `make setup` (it installs Debian's chromium)", pytrace=False)
    return path


def require_view_extra():
    """The live view's libraries (the view extra, which `make setup` installs), or a one-line failure."""
    from spinrig.host.base.errors import BadInput
    from spinrig.host.view.live import require_extra

    try:
        require_extra()
    except BadInput as exc:
        pytest.fail(str(exc), pytrace=False)
