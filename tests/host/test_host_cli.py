"""The `rig` command line without a rig: help, parsing, validation, one-line errors and exit codes."""

import json

import click
import pytest
from host_support import scripted_rig, usb_port

import spinrig.host.cli.exitcodes as errors
from spinrig import protocol as P
from spinrig.host.cli.main import COMMANDS, cli, main


def one_line(text):
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1, f"expected one line, got:\n{text}"
    return lines[0]


@pytest.fixture
def scripted():
    made = []

    def make(handlers=None, **kwargs):
        peer = scripted_rig(handlers, **kwargs)
        made.append(peer)
        return peer

    yield make
    for peer in made:
        peer.close()


def _all_command_paths():
    ctx = click.Context(cli)
    for name in sorted(COMMANDS):
        command = cli.get_command(ctx, name)
        yield (name,)
        if isinstance(command, click.Group):
            for sub in command.list_commands(ctx):
                yield (name, sub)


def test_rig_help_lists_every_command_and_the_exit_codes(rig):
    result = rig("--help")
    assert result.exit_code == 0
    listed = result.stdout.split("Commands:")[1]
    for name in COMMANDS:
        assert f"  {name} " in listed, name
    assert "unavailable" not in listed
    assert "3 not READY in time" in result.stdout and "5 device fault" in result.stdout


@pytest.mark.parametrize("path", list(_all_command_paths()), ids=" ".join)
def test_every_command_has_help_with_examples(rig, path):
    result = rig(*path, "--help")
    assert result.exit_code == 0, result.output
    assert "Examples:" in result.stdout


def test_main_returns_the_exit_code_instead_of_exiting(capsys):
    assert main(["spin", "abc"]) == errors.USAGE
    assert main(["--version"]) == errors.OK
    assert f"protocol {P.PROTOCOL_VERSION[0]}." in capsys.readouterr().out


@pytest.mark.parametrize(
    "args,fragment",
    [
        (["spin", "abc"], "spin must be a number"),
        (["spin", "99"], "between -16 and 16 Hz"),
        (["spin", "-17"], "between -16 and 16 Hz"),
        (["spin", "10", "--set", "mu"], "expected NAME=VALUE"),
        (["spin", "10", "--set", "nope=1"], "nope"),
        (["spin", "10", "--set", "mu=abc"], "not a number"),
        (["spin", "10", "--profile", "nosuch"], "nosuch"),
        (["spin", "10", "--hold", "5"], "--hold needs --until-ready"),
        (["spin", "10", "--until-ready", "--timeout", "soon"], "not a duration"),
        (["--port", "foo://x", "status"], "unknown URL scheme 'foo'"),
        (["--port", "", "status"], "empty port"),
        (["--baud", "12", "status"], "not a standard rate"),
        (["--port", "emu://?bogus=1", "status"], "option 'bogus' unknown; valid options: ppr"),
        (["--port", "emu://?ppr=lots", "status"], "ppr='lots' is invalid"),
        (["--port", "emu://?speed=-1", "status"], "speed='-1' is invalid: simulated / real time 0..1000"),
        (["--port", "emu://?ppr=65", "status"], "ppr='65' is invalid: encoder pulses per revolution 0..64"),
        (["config", "set", "kp", "99999"], "kp must be within 0..2000"),
        (["config", "set", "kp", "fast"], "not an integer"),
        (["config", "set", "kp", "-1"], "kp must be within 0..2000 permille/Hz, got -1"),
        (["config", "get", "lease"], "did you mean lease_ms"),
        (["tune", "--levels", "5"], "at least two levels"),
        (["nosuchcommand"], "No such command"),
    ],
)
def test_bad_input_exits_2_with_one_line_naming_the_fix(rig, args, fragment):
    result = rig(*args)
    assert result.exit_code == errors.USAGE, result.output
    line = one_line(result.stderr)
    assert line.startswith("rig")
    assert fragment in line
    assert "Traceback" not in result.output


def test_an_env_var_is_named_in_an_error_only_when_the_value_came_from_it(rig):
    typed = one_line(rig("--port", "foo://x", "status").stderr)
    assert "Invalid value for '--port': 'foo://x'" in typed and "env var" not in typed
    from_env = one_line(rig("status", env={"RIG_PORT": "foo://x"}).stderr)
    assert "Invalid value for '--port' (env var: 'RIG_PORT'): 'foo://x'" in from_env


@pytest.mark.parametrize(
    "args,words",
    [
        (["table", "--step", "0"], "Invalid value for '--step': 0.0 must be between 0.01 and 32.0 (see `"),
        (["session", "new", "x", "--spins", "1", "--trials", "0"], "0 must be between 1 and 100 (see"),
        (["measure", "spin", "--frames", "0"], "0.0 must be between 0.1 and 1000000.0 (see"),
        (["spin"], "Missing argument 'HZ' (see `"),
    ],
)
def test_click_range_and_missing_errors_read_as_one_sentence(rig, args, words):
    result = rig(*args)
    assert result.exit_code == errors.USAGE
    line = one_line(result.stderr)
    assert words in line and ". (see" not in line and "x>" not in line


def test_a_device_path_that_does_not_exist_is_unreachable(rig):
    result = rig("--port", "/dev/ttyNOSUCH0", "status")
    assert result.exit_code == errors.UNREACHABLE
    assert "cannot open /dev/ttyNOSUCH0" in one_line(result.stderr)


def test_rig_port_environment_variable_is_the_default_port(rig):
    result = rig("status", env={"RIG_PORT": "/dev/ttyNOSUCH1"})
    assert result.exit_code == errors.UNREACHABLE
    assert "/dev/ttyNOSUCH1" in one_line(result.stderr)


def test_two_candidate_ports_exit_2_listing_both(rig, fake_ports):
    fake_ports(usb_port("/dev/ttyACM0", 0x2341, 0x0043, "Arduino Uno"), usb_port("/dev/ttyUSB0", 0x1A86, 0x7523))
    result = rig("status")
    assert result.exit_code == errors.USAGE
    line = one_line(result.stderr)
    assert "2 possible rigs found" in line and "/dev/ttyACM0" in line and "/dev/ttyUSB0" in line


def test_no_candidate_port_exits_2_saying_what_was_found(rig, fake_ports):
    fake_ports(usb_port("/dev/ttyS0"))
    result = rig("spin", "10", "--until-ready")
    assert result.exit_code == errors.USAGE
    line = one_line(result.stderr)
    assert "no rig found" in line and "/dev/ttyS0" in line and "--port" in line


def test_protocol_major_mismatch_exits_4_with_the_fix(rig, scripted):
    peer = scripted(hello={"proto_major": 9})
    result = rig("--port", peer.path, "status")
    assert result.exit_code == errors.UNREACHABLE
    major = P.PROTOCOL_VERSION[0]
    assert one_line(result.stderr) == f"rig: firmware speaks protocol 9.x, this host needs {major}.x: run `rig flash`"
    assert [m.name for m in peer.received()] == ["HELLO"], "nothing but HELLO goes to an incompatible firmware"


def test_json_works_after_the_command_too(rig, scripted):
    peer = scripted()
    before, after = rig("--json", "--port", peer.path, "status"), rig("--port", peer.path, "status", "--json")
    assert before.exit_code == after.exit_code == 0
    assert json.loads(before.stdout)["state"] == json.loads(after.stdout)["state"] == "IDLE"


def test_version_with_a_port_reports_the_firmware(rig, scripted):
    peer = scripted()
    result = rig("--json", "--port", peer.path, "--version")
    assert result.exit_code == 0
    doc = json.loads(result.stdout)
    assert doc["device"]["firmware"] == "1.2.3"
    assert doc["device"]["compatibility"] == "matches this host"


def test_no_hello_reply_exits_4(rig, scripted):
    peer = scripted({"HELLO": lambda message: None})
    result = rig("--port", peer.path, "status")
    assert result.exit_code == errors.UNREACHABLE
    assert "no HELLO from a rig on" in one_line(result.stderr)


@pytest.mark.parametrize("args", [["status"], ["spin", "5", "--until-ready"]])
def test_latched_device_fault_exits_5_naming_it(rig, scripted, args):
    peer = scripted(status={"state": 6, "faults": 1 << 2})  # FAULT, STALL_A
    result = rig("--port", peer.path, *args)
    assert result.exit_code == errors.DEVICE_FAULT
    line = one_line(result.stderr)
    assert "fault latched: STALL_A: motor driven but it never got turning (no pulses): " in line
    assert line.endswith("fix the cause, then `rig clear`")
    assert peer.received("SPIN") == [], "a faulted rig is never told to spin"


def test_faults_of_one_kind_on_both_motors_are_one_short_group(rig, scripted):
    peer = scripted(status={"state": 6, "faults": 1 << 2 | 1 << 3})  # FAULT, STALL_A + STALL_B
    line = one_line(rig("--port", peer.path, "status").stderr)
    assert "fault latched: STALL_A, STALL_B: motor driven but it never got turning (no pulses): fix" in line
    assert line.count("never got turning") == 1 and len(line) < 140


@pytest.mark.parametrize(
    "faults,described",
    [
        (["STALL_A", "STALL_B"], "STALL_A, STALL_B: motor driven but it never got turning (no pulses)"),
        (
            ["ENCODER_A", "OVERSPEED_A", "OVERSPEED_B"],
            "ENCODER_A: motor driven but its encoder pulses broke off; OVERSPEED_A, OVERSPEED_B: motor faster than max_mhz",
        ),
        (
            ["SPINUP_TIMEOUT"],
            "SPINUP_TIMEOUT: SPIN target not reached within spinup_timeout_ms (supply too weak? gains?)",
        ),
        (["bit9"], "bit9"),
    ],
)
def test_faults_are_described_by_the_first_clause_of_their_spec_doc(faults, described):
    from spinrig.host.device.spinning import describe_faults

    assert describe_faults(faults) == described


def test_estop_latched_exits_5(rig, scripted):
    peer = scripted(status={"state": 7})
    result = rig("--port", peer.path, "spin", "5", "--until-ready")
    assert result.exit_code == errors.DEVICE_FAULT
    assert "emergency stop latched" in one_line(result.stderr)


def test_nak_is_shown_by_its_spec_name(rig, scripted):
    from spinrig import protocol

    peer = scripted({"CFG_SET": lambda m: protocol.nak("CFG_SET", m.seq, "WRONG_STATE")})
    result = rig("--port", peer.path, "config", "set", "kp", "50")
    assert result.exit_code == errors.USAGE
    line = one_line(result.stderr)
    assert "device refused CFG_SET: WRONG_STATE" in line and "rig stop" in line


def test_a_config_value_outside_the_spec_set_is_refused_before_the_rig_is_asked(rig, scripted):
    peer = scripted()
    result = rig("--port", peer.path, "config", "set", "valve_pin", "13")
    assert result.exit_code == errors.USAGE
    line = one_line(result.stderr)
    assert "valve_pin must be one of 0, 8, 11, 12, 14..19 pin, got 13" in line
    assert peer.received("CFG_SET") == []


@pytest.mark.parametrize("value", ["5", "19"])
def test_a_telemetry_period_below_the_floor_is_refused_before_the_rig_is_asked(rig, scripted, value):
    peer = scripted()
    result = rig("--port", peer.path, "config", "set", "tel_ms", value)
    assert result.exit_code == errors.USAGE
    assert one_line(result.stderr).endswith(f"tel_ms must be 0 or 20..5000 ms, got {value}")
    assert peer.received("CFG_SET") == []


def test_monitor_rate_takes_the_telemetry_periods_of_the_spec(rig, scripted):
    peer = scripted()
    result = rig("--port", peer.path, "monitor", "--rate", "5ms")
    assert result.exit_code == errors.USAGE
    assert "5ms is out of range: give 0.02 to 5 s" in one_line(result.stderr)
    assert peer.received("TEL_RATE") == []


def test_a_config_value_the_firmware_refuses_is_explained_by_its_doc(rig, scripted):
    from spinrig import protocol

    peer = scripted({"CFG_SET": lambda m: protocol.nak("CFG_SET", m.seq, "OUT_OF_RANGE")})
    result = rig("--port", peer.path, "config", "set", "valve_pin", "12")
    assert result.exit_code == errors.USAGE
    line = one_line(result.stderr)
    assert "the rig refused valve_pin = 12 (OUT_OF_RANGE)" in line and "8, 11, 12 or A0..A5" in line


def test_monitor_json_names_states_flags_and_faults(rig, scripted):
    from spinrig import protocol

    peer = scripted(
        status={
            "state": protocol.STATES.value("FAULT"),
            "flags": protocol.FLAGS.mask("ENCODERS"),
            "faults": protocol.FAULTS.mask("STALL_A"),
        }
    )
    result = rig("--json", "--port", peer.path, "monitor", "--duration", "0.5")
    assert result.exit_code == 0, result.stderr
    tel = [json.loads(line) for line in result.stdout.splitlines()]
    tel = [event for event in tel if event["event"] == "TEL"]
    assert tel, result.stdout
    assert {(e["state"], e["state_name"]) for e in tel} == {(protocol.STATES.value("FAULT"), "FAULT")}
    assert all(e["flag_names"] == ["ENCODERS"] and e["fault_names"] == ["STALL_A"] for e in tel)


def test_verbose_shows_frames_on_stderr(rig, scripted):
    peer = scripted()
    result = rig("-v", "--port", peer.path, "status")
    assert result.exit_code == 0
    assert " > $" in result.stderr and ",HELLO*" in result.stderr
    assert " < $" in result.stderr and ",ACK,STATUS," in result.stderr


def test_unexpected_errors_are_one_line_and_traceback_only_with_verbose(rig, scripted):
    from spinrig import protocol

    peer = scripted({"COUNTERS": lambda m: protocol.ack("PING", m.seq, uptime_ms=1, renewed=0)})
    quiet = rig("--port", peer.path, "status")
    assert quiet.exit_code == errors.UNREACHABLE
    assert "no reply" in one_line(quiet.stderr)
    loud = rig("-v", "--port", peer.path, "status")
    assert loud.exit_code == errors.UNREACHABLE
    assert "Traceback" in loud.stderr


@pytest.mark.parametrize(
    "args,code,fragment",
    [
        (["flash", "--port", "/dev/ttyNOSUCH2"], errors.UNREACHABLE, "no device at /dev/ttyNOSUCH2"),
        (["--port", "emu://", "flash"], errors.USAGE, "nothing to flash"),
        (["flash", "--port", "socket://localhost:9"], errors.USAGE, "not a URL"),
        (["flash", "--port", "/dev/null", "--project-dir", "/"], errors.USAGE, "no platformio.ini in /"),
    ],
)
def test_flash_fails_fast_before_building(rig, args, code, fragment, mocker):
    build = mocker.patch("subprocess.run")
    result = rig(*args)
    assert result.exit_code == code
    assert fragment in one_line(result.stderr)
    build.assert_not_called()


def test_flash_without_any_uno_plugged_in_exits_2(rig, fake_ports, mocker):
    build = mocker.patch("subprocess.run")
    fake_ports(usb_port("/dev/ttyS0"))
    result = rig("flash")
    assert result.exit_code == errors.USAGE and "no rig found" in one_line(result.stderr)
    build.assert_not_called()


def test_stop_and_clear_report_what_the_device_said(rig, scripted):
    from spinrig import protocol

    peer = scripted({"CLEAR": lambda m: protocol.ack("CLEAR", m.seq, was=7, faults=0)})
    stopped = rig("--port", peer.path, "stop")
    assert stopped.exit_code == 0 and stopped.stdout == "motors stopped: IDLE\n"
    cleared = rig("--port", peer.path, "clear")
    assert cleared.exit_code == 0 and cleared.stdout == "cleared the emergency stop; the rig is IDLE\n"


def test_a_request_the_spec_refuses_on_the_host_is_bad_input_with_its_message(scripted, capsys):
    """ProtocolError (the client's check of a request's arguments) exits 2 with its own line."""
    import serial

    from spinrig.host.device.client import Client

    peer = scripted()
    port = serial.Serial(peer.path, baudrate=P.BAUD, timeout=0.05)
    client = Client(port)
    try:
        with pytest.raises(P.ProtocolError) as refused:
            client.tel_rate(0.005)
    finally:
        client.close()
        port.close()
    assert errors.describe(refused.value) == (str(refused.value), errors.USAGE)
    assert errors.report(refused.value) == errors.USAGE
    assert capsys.readouterr().err == "rig: TEL_RATE: period_ms=5 is not allowed: tel_ms is 0 or 20..5000 ms\n"


def test_a_refused_measurement_entry_is_bad_input():
    from spinrig.host.base.errors import BadInput
    from spinrig.host.experiment.measure import EntryError, parse_distance

    with pytest.raises(EntryError) as refused:
        parse_distance("three metres")
    assert isinstance(refused.value, BadInput) and isinstance(refused.value, ValueError)
    assert errors.describe(refused.value) == (str(refused.value), errors.USAGE)


def test_the_simulations_out_of_reach_is_not_the_hosts_unreachable():
    from spinrig import sim
    from spinrig.host.base.errors import Unreachable

    assert sim.OutOfReach.__name__ != Unreachable.__name__ and not issubclass(sim.OutOfReach, Unreachable)
    assert "Unreachable" not in sim.__all__


def test_ranges_in_options_and_help_texts_come_from_the_protocol_tables(rig):
    from spinrig.host.cli.flash import emulator
    from spinrig.host.cli.params import DutyList
    from spinrig.host.device import client
    from spinrig.host.device.replies import SPIN_LIMIT_HZ

    ppr = next(p for p in emulator.params if p.name == "ppr")
    enc_ppr = P.CONFIG["enc_ppr"]
    assert (ppr.type.min, ppr.type.max, ppr.default) == (enc_ppr.min, enc_ppr.max, enc_ppr.default)
    duty = next(f for f in P.REQUESTS["MOTOR"].args if f.name == "duty_pm")
    assert DutyList.duty_max_pm == duty.max
    assert client.DEFAULT_LEASE_MS == P.CONFIG["lease_ms"].default
    slowest_ramp_s = duty.max / P.CONFIG["slew_pm_s"].min
    assert client.AT_REST_TIMEOUT_S == slowest_ramp_s + P.CONFIG["valve_ms"].max / 1000 + client.AT_REST_MARGIN_S
    limit = f"{SPIN_LIMIT_HZ:g}"
    for command, text in (
        ("spin", f"-{limit}..{limit}"),
        ("predict", f"−{limit}..{limit}"),
        ("aim", f"−{limit}..{limit}"),
    ):
        shown = rig(command, "--help").stdout
        assert text in " ".join(shown.split()) and "{limit}" not in shown


def test_config_get_json_tells_the_rule_of_tel_ms(rig, scripted):
    peer = scripted()
    doc = json.loads(rig("--json", "--port", peer.path, "config", "get", "tel_ms").stdout)
    assert (doc["min"], doc["min_nonzero"], doc["max"], doc["values"]) == (0, 20, 5000, None)
    shown = rig("--port", peer.path, "config", "get", "tel_ms").stdout
    assert shown.strip() == "tel_ms = 100 ms  (range 0 or 20..5000, default 100)"


@pytest.mark.parametrize(
    "args,line",
    [
        (
            ["--db", "x.sqlite", "session", "list"],
            "rig: --db is an option of `rig session list`: put it after the command, `rig session list --db x.sqlite`",
        ),
        (
            ["--json", "--db=my log.sqlite", "session", "show", "sweep"],
            "rig: --db is an option of `rig session show`: put it after the command, "
            "`rig --json session show sweep '--db=my log.sqlite'`",
        ),
        (
            ["--yes", "tune", "--levels", "200,300"],
            "rig: --yes is an option of `rig tune`: put it after the command, `rig tune --levels 200,300 --yes`",
        ),
        (
            ["--db", "x", "session"],
            "rig: --db is an option of the `rig session` commands: `rig session COMMAND --db ...`",
        ),
        (["--nosuch", "session", "list"], "No such option '--nosuch'"),  # no command has it: click's own line
    ],
)
def test_a_command_option_put_before_the_command_says_where_it_goes(rig, tmp_path, monkeypatch, args, line):
    monkeypatch.chdir(tmp_path)
    result = rig(*args)
    assert result.exit_code == errors.USAGE
    assert (one_line(result.stderr) == line or line in result.stderr) and result.stdout == ""
    assert list(tmp_path.iterdir()) == [], "nothing written"
