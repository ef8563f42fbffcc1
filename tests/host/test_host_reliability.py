"""The rig against a faulty environment: files emu:// must not overwrite, a second host's E-stop,
tune's edges, states said as they are (the real firmware in the emulated rig where a device is)."""

import subprocess
import sys

import pytest

from spinrig.host.emulator.harness import EEPROM_MAGIC

pytestmark = pytest.mark.emulator


def one_line(result, code):
    assert result.exit_code == code, (result.exit_code, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


# ---------------------------------------------------------------- emu://?eeprom=FILE


def test_emu_refuses_a_file_that_is_not_an_eeprom_image_and_leaves_it_untouched(rig, cache_dir, tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("x" * 420)
    line = one_line(rig("--port", f"emu://?eeprom={notes}", "status"), 2)
    assert "not an emulated EEPROM image" in line and str(notes) in line
    assert notes.read_text() == "x" * 420


def test_emu_never_replaces_a_symlink(rig, cache_dir, tmp_path):
    target = tmp_path / "real.bin"
    link = tmp_path / "link.bin"
    link.symlink_to(target)
    assert "symbolic link" in one_line(rig("--port", f"emu://?eeprom={link}", "status"), 2)
    assert link.is_symlink() and not target.exists()


def test_emu_creates_no_folders_and_refuses_a_folder(rig, cache_dir, tmp_path):
    missing = tmp_path / "no" / "such" / "ee.bin"
    assert "does not exist" in one_line(rig("--port", f"emu://?eeprom={missing}", "status"), 2)
    assert not (tmp_path / "no").exists()
    assert "is a folder" in one_line(rig("--port", f"emu://?eeprom={tmp_path}", "status"), 2)


def test_emu_writes_a_recognisable_image_and_reads_it_back(rig, cache_dir, tmp_path):
    image = tmp_path / "ee.bin"
    assert rig("--port", f"emu://?eeprom={image}", "config", "set", "valve_ms", 77, "--save").exit_code == 0
    data = image.read_bytes()
    assert data.startswith(EEPROM_MAGIC) and len(data) == len(EEPROM_MAGIC) + 1024
    shown = rig("--json", "--port", f"emu://?eeprom={image}", "config", "get", "valve_ms")
    assert shown.exit_code == 0 and "77" in shown.stdout


def test_the_harness_itself_refuses_a_foreign_file_and_a_symlink(firmware_elf, tmp_path):
    from spinrig.host.emulator.harness import default_binary

    foreign = tmp_path / "foreign.bin"
    foreign.write_bytes(b"\0" * 1024)
    link = tmp_path / "link.bin"
    link.symlink_to(tmp_path / "elsewhere.bin")
    for path, reason in ((foreign, "not an emulated EEPROM image"), (link, "a symbolic link")):
        done = subprocess.run(
            [default_binary(), "--elf", firmware_elf, "--eeprom", path], capture_output=True, text=True, timeout=20
        )
        assert done.returncode == 2 and reason in done.stderr, done.stderr
    assert foreign.read_bytes() == b"\0" * 1024 and link.is_symlink()


def test_rig_emulator_refuses_an_image_that_is_not_avr_firmware(rig, tmp_path):
    line = one_line(rig("emulator", "--elf", "/etc/passwd", "--eeprom", tmp_path / "ee.bin"), 2)
    assert "/etc/passwd is not an ELF file" in line
    assert not (tmp_path / "ee.bin").exists()
    line = one_line(rig("emulator", "--elf", sys.executable, "--eeprom", tmp_path / "ee.bin"), 2)
    assert "ELF file for another processor" in line
