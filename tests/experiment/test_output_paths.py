"""Every file a command writes is checked before work starts; every refused value is one line, exit 2."""

import subprocess
import sys

import pytest
from experiment_support import one_line_error, rig, rig_json, xdg  # noqa: F401  (fixture)

BAD_OUTPUTS = {
    "/proc/x.png": "cannot write /proc/x.png",
    "/no/such/folder/x.png": "folder /no/such/folder does not exist",
    "": "empty file name",
    ".": "is a folder",
}

# the commands that write a file named on their command line (monitor's needs a rig)
WRITERS = {
    "predict": ("predict", "3", "--plot"),
    "table": ("table", "--plot"),
    "report": ("report", "essay", "--plot"),
    "export": ("session", "export", "essay", "--csv"),
}


@pytest.fixture
def essay_session(xdg):
    assert rig("session", "import", "--essay", "essay").exit_code == 0
    return "essay"


@pytest.mark.parametrize("target", BAD_OUTPUTS, ids=list(BAD_OUTPUTS))
@pytest.mark.parametrize(
    "command",
    # monitor's file is refused before its port is tried
    [*WRITERS.values(), ("--port", "/nonexistent/tty", "monitor", "--csv")],
    ids=[*WRITERS, "monitor"],
)
def test_an_output_path_that_cannot_be_written_is_refused_before_any_work(essay_session, target, command):
    line = one_line_error(rig(*command, target), 2)
    assert BAD_OUTPUTS[target] in line, line


@pytest.mark.parametrize("command", WRITERS.values(), ids=list(WRITERS))
def test_a_full_device_is_reported_not_claimed_written(essay_session, command):
    line = one_line_error(rig(*command, "/dev/full"), 2)
    assert "cannot write /dev/full: No space left on device" in line


@pytest.mark.emulator
def test_monitor_logging_to_a_full_device_stops_with_one_line(xdg, firmware_elf):
    result = rig("--port", "emu://", "monitor", "--csv", "/dev/full", "--duration", "3")
    assert "cannot write /dev/full: No space left on device" in one_line_error(result, 2)


def test_a_checked_output_path_that_is_refused_leaves_no_file(essay_session, tmp_path):
    target = tmp_path / "never.png"
    one_line_error(rig("predict", "99", "--plot", target), 2)  # the spin is refused after --plot was checked
    assert not target.exists()


def test_the_plot_is_written_where_asked(essay_session, tmp_path):
    target = tmp_path / "flight.png"
    assert rig("predict", "3", "--plot", target).exit_code == 0
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "args, fragment",
    [
        (("measure", "spin", "--frames", "nan"), "not a finite number"),
        (("measure", "spin", "--frames", "inf"), "--frames"),
        (("measure", "spin", "--frames", "1e309"), "--frames"),
        (("measure", "spin", "--frames", "1e-320"), "--frames"),
        (("measure", "spin", "--frames", "24", "--fps", "nan"), "--fps"),
        (("measure", "distance", "--pixels", "inf", "--ruler-pixels", "45"), "--pixels"),
        (("measure", "distance", "--pixels", "100", "--ruler-pixels", "1e-320"), "--ruler-pixels"),
        (("measure", "distance", "--pixels", "100", "--ruler-pixels", "45", "--ruler-m", "nan"), "--ruler-m"),
        (("aim", "new\nline"), "is not a number"),
        (("table", "--step", "inf"), "--step"),
        (("table", "--step", "nan"), "not a finite number"),
        (("session", "new", "s", "--spins", "4", "--order", "random", "--seed", "1" + "0" * 26), "--seed"),
        (("session", "new", "s", "--spins", "4", "--seed", "1e26"), "--seed"),
        (("calibrate", "essay", "--save-profile", ""), "profile name ''"),
        (("calibrate", "essay", "--save-profile", "rig"), "built-in profile"),
        (("session", "list", "--db", "/dev/null"), "not a regular file"),
        (("session", "new", "s", "--spins", "4", "--db", "/dev/zero"), "not a regular file"),
    ],
)
def test_values_that_are_no_numbers_or_places_are_one_line_errors(essay_session, args, fragment):
    result = rig(*args)
    line = one_line_error(result, 2)
    assert fragment in line, line
    assert "Hz" not in result.stdout and "nan" not in result.stdout


def test_a_deeply_nested_profile_is_a_one_line_error(xdg):
    folder = xdg["config"] / "spinrig" / "profiles"
    folder.mkdir(parents=True)
    (folder / "deep.toml").write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    assert "nested too deeply" in one_line_error(rig("predict", "3", "--profile", "deep"), 2)


@pytest.mark.parametrize("args", [("table", "--step", "0.01"), ("--help",), ("session", "list")])
def test_a_reader_that_leaves_early_ends_rig_quietly_with_sigpipe_status(xdg, args):
    rig_command = [sys.executable, "-m", "spinrig.host.cli.main", *args]
    script = " ".join(f"'{a}'" for a in rig_command) + ' | true; echo "${PIPESTATUS[0]}"'
    done = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=120)
    assert done.stdout.strip() == "141" and done.stderr == ""


def test_measure_still_measures(xdg):
    assert rig_json("--json", "measure", "spin", "--frames", "24")["spin_hz"] == 10.0
