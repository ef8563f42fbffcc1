"""Where the live-view tests find Debian's Chromium."""

import shutil
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"


def chromium_path():
    """/usr/bin/chromium (Debian's package), else a chromium on PATH, else None."""
    return CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium")
