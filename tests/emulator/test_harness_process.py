"""rig-emulator as a process: command line, control channel robustness, exit paths."""

import json
import signal
import subprocess

import pytest

from spinrig.host.emulator.harness import EEPROM_MAGIC, EmulatorError

pytestmark = pytest.mark.emulator


def run_harness(harness, *args, stdin=b"", timeout=30):
    return subprocess.run([str(harness), *map(str, args)], input=stdin, capture_output=True, timeout=timeout)


@pytest.mark.parametrize(
    "args, fragment",
    [
        ((), "--elf PATH is required"),
        (("--elf", "/no/such.elf"), "No such file"),
        (("--ppr", "x"), "--ppr"),
        (("--ppr", "2.5"), "integer"),
        (("--speed", "-1"), "--speed"),
        (("--tau", "0"), "--tau"),
        (("--no-load-hz", "25,x"), "--no-load-hz"),
        (("--deadband", "1.5"), "--deadband"),
        (("--bogus",), "unknown option '--bogus'"),
        (("stray",), "unexpected argument 'stray'"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(harness, probe_elf, args, fragment):
    full = args if args[:1] == ("--elf",) or not args else ("--elf", probe_elf, *args)
    result = run_harness(harness, *full)
    assert result.returncode == 2
    lines = result.stderr.decode().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rig-emulator: ") and fragment in lines[0]
    assert result.stdout == b""


def test_not_an_elf_is_refused(harness, tmp_path):
    bogus = tmp_path / "firmware.elf"
    bogus.write_text("not an image")
    result = run_harness(harness, "--elf", bogus)
    assert result.returncode == 2
    assert "not a readable AVR ELF image" in result.stderr.decode()


def test_a_bootloader_must_be_intel_hex_inside_the_boot_section(harness, probe_elf, tmp_path):
    missing = run_harness(harness, "--elf", probe_elf, "--bootloader", tmp_path / "none.hex")
    assert missing.returncode == 2 and "--bootloader" in missing.stderr.decode()
    garbage = tmp_path / "garbage.hex"
    garbage.write_text("not a hex file\n")
    result = run_harness(harness, "--elf", probe_elf, "--bootloader", garbage)
    assert result.returncode == 2 and "not a readable Intel HEX file" in result.stderr.decode()
    low = tmp_path / "low.hex"  # one byte at 0x0100: the application's space
    low.write_text(":01010000FFFF\n:00000001FF\n")
    result = run_harness(harness, "--elf", probe_elf, "--bootloader", low)
    assert result.returncode == 2
    assert "data at 0x0100, outside the boot section" in result.stderr.decode().splitlines()[-1]


def test_oversized_eeprom_file_is_refused(harness, probe_elf, tmp_path):
    image = tmp_path / "ee.bin"
    image.write_bytes(EEPROM_MAGIC + b"\0" * 1025)
    result = run_harness(harness, "--elf", probe_elf, "--eeprom", image)
    assert result.returncode == 2
    assert "larger than the 1024 bytes" in result.stderr.decode()


def test_first_line_names_the_pty_and_a_script_runs_to_its_end(harness, probe_elf):
    result = run_harness(harness, "--elf", probe_elf, "--speed", "0", stdin=b"wait 0.05\nstatus\nquit\n")
    assert result.returncode == 0
    lines = [json.loads(line) for line in result.stdout.decode().splitlines()]
    assert lines[0]["pty"].startswith("/dev/pts/")
    assert lines[0]["ppr"] == 20 and lines[0]["f_cpu"] == 16_000_000
    assert [line["cmd"] for line in lines[1:]] == ["wait", "status", "quit"]
    assert lines[2]["t"] >= 0.05


def test_garbage_on_the_control_channel_gets_error_replies(harness, probe_elf):
    garbage = (
        b"\xff\xfe\x00\x01 binary junk\n"
        b"fly to the moon\n"
        b"inject\n"
        b"inject stall c\n"
        b"inject sag 2\n"
        b"inject noise many\n"
        b"inject noise 5 exclude 300\n"
        b"inject noise 5 exclude 0-255\n"
        b"wait -1\n"
        b"until soon\n"
        b"trace maybe\n"
        b"reset now\n"
        b"eeprom write 0 zz\n"
        b"eeprom read 1000 100\n"
        b"eeprom save\n" + b"status " + b"x" * 5000 + b"\n" + b"a b c d e f g h i j k\n" + b"status\nquit\n"
    )
    result = run_harness(harness, "--elf", probe_elf, "--speed", "0", stdin=garbage)
    assert result.returncode == 0
    replies = [json.loads(line) for line in result.stdout.decode().splitlines()[1:]]
    *errors, status, quit_reply = replies
    assert len(errors) == 17
    assert all(r["ok"] is False and r["error"] for r in errors)
    assert "unknown command" in errors[0]["error"] and "try help" in errors[1]["error"]
    assert errors[15]["error"] == "line too long"
    assert status["ok"] and status["state"] == "running"
    assert quit_reply["cmd"] == "quit"


def test_help_lists_every_command(rig):
    usage = " ".join(rig.command("help")["commands"])
    for name in ("status", "ping", "reset", "inject", "clear", "trace", "wait", "until", "eeprom", "quit"):
        assert name in usage


def test_refused_command_raises_emulator_error(rig):
    with pytest.raises(EmulatorError, match="unknown command 'jump'"):
        rig.command("jump")
    assert rig.status()["ok"]


def test_stdin_eof_ends_the_harness(harness, probe_elf):
    proc = subprocess.Popen(
        [str(harness), "--elf", str(probe_elf), "--speed", "1"], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    try:
        assert b'"pty"' in proc.stdout.readline()
        proc.stdin.close()
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_saves_eeprom_and_exits_0(harness, probe_elf, tmp_path, sig):
    image = tmp_path / "ee.bin"
    proc = subprocess.Popen(
        [str(harness), "--elf", str(probe_elf), "--speed", "0", "--eeprom", str(image)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
    )
    try:
        proc.stdout.readline()
        proc.stdin.write(b"eeprom write 16 c0ffee\n")
        proc.stdin.flush()
        assert json.loads(proc.stdout.readline())["ok"]
        proc.send_signal(sig)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    data = image.read_bytes()
    assert data.startswith(EEPROM_MAGIC)
    data = data[len(EEPROM_MAGIC) :]
    assert len(data) == 1024 and data[16:19] == b"\xc0\xff\xee" and data[:16] == b"\xff" * 16
