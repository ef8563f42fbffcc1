"""Where spinrig keeps its files on each OS (platformdirs): Linux's XDG folders, macOS's Library, Windows' AppData."""

from pathlib import Path

APP = "spinrig"


def data_dir() -> Path:
    """The shot log's folder: $XDG_DATA_HOME/spinrig (~/.local/share/spinrig) on Linux,
    ~/Library/Application Support/spinrig on macOS, %LOCALAPPDATA%\\spinrig on Windows."""
    import platformdirs

    return Path(platformdirs.user_data_dir(APP, appauthor=False))


def cache_dir() -> Path:
    """Files that can be made anew (the emulated rig's EEPROM): $XDG_CACHE_HOME/spinrig
    (~/.cache/spinrig) on Linux, ~/Library/Caches/spinrig on macOS, %LOCALAPPDATA%\\spinrig\\Cache on Windows."""
    import platformdirs

    return Path(platformdirs.user_cache_dir(APP, appauthor=False))
