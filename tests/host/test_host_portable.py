"""The host on Windows and macOS: every module imports and the non-device commands run without
termios and tty, on Windows also without fcntl (POSIX only) and the signals and os calls Windows
lacks, with sys.platform as each OS reports it; the run lock takes Windows' msvcrt.locking path
there; and the shot log and profiles land in that OS's own folders (platformdirs)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

# Run in a fresh interpreter: the POSIX-only modules made unimportable before anything of
# spinrig is imported, sys.platform set as the OS in question reports it.
# The libraries that pick their own backend by OS (pyserial: serialwin32 on Windows, serialposix
# here, which needs fcntl and termios; click: its Windows console; asyncio: its Windows event
# loop; numpy, scipy, matplotlib: their build's paths) are imported first, as this machine's own: only spinrig's code then
# meets the missing modules and the other sys.platform (platformdirs reads it when spinrig
# first imports it).
PRELUDE = """
import os, sys
import asyncio, click, numpy, scipy.optimize, sqlite3, matplotlib
import serial, serial.tools.list_ports, serial.rs485

matplotlib.use("Agg")
import matplotlib.pyplot
for name in ("termios", "tty") + (("fcntl",) if {platform!r} == "win32" else ()):
    sys.modules[name] = None  # `import termios` now raises ImportError, as on Windows
sys.platform = {platform!r}
if sys.platform == "win32":
    # Windows' msvcrt.locking: a byte range of a file, exclusive across its handles; here one
    # process plays every holder, so a dict of the locked ranges is the kernel
    import errno, types

    held = {{}}

    def locking(fd, mode, nbytes):
        info = os.fstat(fd)
        where = (info.st_dev, info.st_ino, os.lseek(fd, 0, os.SEEK_CUR), nbytes)
        if mode == msvcrt.LK_UNLCK:
            if held.pop(where, None) != fd:
                raise PermissionError(errno.EACCES, "Permission denied")
        elif where in held:
            raise OSError(errno.EDEADLK, "Resource deadlock avoided")
        else:
            held[where] = fd

    msvcrt = types.ModuleType("msvcrt")
    msvcrt.LK_UNLCK, msvcrt.LK_LOCK, msvcrt.LK_NBLCK, msvcrt.LK_RLCK, msvcrt.LK_NBRLCK = range(5)
    msvcrt.locking = locking
    sys.modules["msvcrt"] = msvcrt

    # Windows' signal module knows only these signals, and none of the POSIX timers and masks;
    # its os has no fork, pty, process groups or user ids
    import signal

    windows_signals = ("SIGABRT", "SIGFPE", "SIGILL", "SIGINT", "SIGSEGV", "SIGTERM", "SIGBREAK")
    signal.SIGBREAK = 21
    for name in [n for n in dir(signal) if n.startswith("SIG") and not n.startswith(("SIG_", "SIGBREAK"))]:
        if name not in windows_signals:
            delattr(signal, name)
    for name in ("alarm", "pause", "setitimer", "getitimer", "siginterrupt", "pthread_kill", "pthread_sigmask", "sigwait"):
        if hasattr(signal, name):
            delattr(signal, name)
    for name in ("fork", "openpty", "setsid", "killpg", "getpgid", "getuid", "geteuid", "getppid", "WNOHANG"):
        if hasattr(os, name):
            delattr(os, name)
    # this machine has no Windows known-folder API: platformdirs reads the folders from the
    # environment variables Windows sets (%LOCALAPPDATA%, %APPDATA%)
    import platformdirs.windows as windows

    windows.get_win_folder = windows.get_win_folder_from_env_vars
"""

SCRIPT = """
import importlib, json, pkgutil
import spinrig.host, spinrig.sim, spinrig.protocol

from spinrig.host.cli.main import main
from spinrig.host.base.folders import data_dir
from spinrig.sim.profiles import user_profile_dir

commands = [
    ["--help"],
    ["session", "import", "--essay", "essay"],
    ["session", "list"],
    ["session", "show", "essay"],
    ["session", "new", "sweep", "--spins", "-10,10", "--trials", "2"],
    ["session", "export", "essay", "--json"],
    ["report", "essay"],
    ["report", "essay", "--json"],
    ["calibrate", "essay", "--save-profile", "court"],
    ["predict", "-10", "--profile", "court"],
    ["table", "--model", "essay"],
    ["table", "--measured", "--session", "essay"],
    ["aim", "330cm"],
    ["measure", "spin", "--frames", "24"],
    ["session", "rename", "sweep", "sweep2", "--yes"],
    ["session", "delete", "sweep2", "--yes"],
    ["session", "delete", "essay", "--force", "--yes"],
    ["session", "import", "--essay", "essay"],
    ["report", "essay", "--bundle", "bundle", "--dpi", "50"],
]
codes = {" ".join(args): main(args) for args in commands}

# the run lock of `session run`, taken through a second name of the log (a hard link)
from spinrig.host.base.errors import ShotLogError
from spinrig.host.experiment.campaign import run_lock

log = data_dir() / "shots.sqlite3"
twin = log.with_name("twin.sqlite3")
os.link(log, twin)
with run_lock(log, "essay"):
    try:
        with run_lock(twin, "essay"):
            lock = "not held"
    except ShotLogError as exc:
        lock = str(exc)
with run_lock(twin, "essay"):  # released with its holder
    pass

imported = []  # after the commands: a submodule imported by name shadows sim's lazy function of that name
for package in (spinrig.host, spinrig.sim, spinrig.protocol):
    for module in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
        if not module.name.endswith("__main__"):
            importlib.import_module(module.name)
            imported.append(module.name)
print(json.dumps({"imported": imported, "codes": codes, "lock": lock, "data": str(data_dir()), "profiles": str(user_profile_dir())}))
"""


def _run(platform, tmp_path):
    home = tmp_path / "home"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("XDG_", "RIG_"))}
    env |= {"HOME": str(home), "LOCALAPPDATA": str(home / "Local"), "APPDATA": str(home / "Roaming")}
    proc = subprocess.run(
        [sys.executable, "-c", PRELUDE.format(platform=platform) + SCRIPT],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1]), home, proc


@pytest.mark.parametrize(
    "platform, data, profiles",
    [
        ("win32", "Local/spinrig", "Local/spinrig/profiles"),
        ("darwin", "Library/Application Support/spinrig", "Library/Application Support/spinrig/profiles"),
        ("linux", ".local/share/spinrig", ".config/spinrig/profiles"),
    ],
)
def test_every_module_imports_and_the_non_device_commands_run_without_posix_modules(tmp_path, platform, data, profiles):
    result, home, proc = _run(platform, tmp_path)
    assert "spinrig.host.device.keys" in result["imported"] and "spinrig.host.experiment.campaign" in result["imported"]
    assert {args: code for args, code in result["codes"].items() if code != 0} == {}, proc.stderr[-2000:]
    assert "internal error" not in proc.stderr
    assert Path(result["data"]) == home / data
    assert (home / data / "shots.sqlite3").is_file()
    assert Path(result["profiles"]) == home / profiles
    assert (home / profiles / "court.toml").is_file()
    assert "is being run by another process" in result["lock"], result["lock"]
    assert (tmp_path / "bundle" / "README.md").is_file() and (tmp_path / "bundle" / "graph4.png").is_file()
    assert len(list((home / data / "deleted").glob("essay-*.json"))) == 1
