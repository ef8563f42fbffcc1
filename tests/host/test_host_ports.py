"""Port choice: explicit --port / RIG_PORT, else exactly one Uno by VID:PID; one-line errors otherwise."""

import pytest
from host_support import usb_port

import spinrig.host.cli.exitcodes as errors
import spinrig.host.device.ports as ports
from spinrig.host.base.errors import BadInput

UNO = usb_port("/dev/ttyACM0", 0x2341, 0x0043, "Arduino Uno", "8503631")
CLONE = usb_port("/dev/ttyUSB0", 0x1A86, 0x7523, "USB2.0-Serial")
MOUSE_ADAPTER = usb_port("/dev/ttyUSB1", 0x0403, 0x6001, "FT232R USB UART")
BUILTIN = usb_port("/dev/ttyS0")


@pytest.mark.parametrize(
    "vid,pid", [(0x2341, 0x0043), (0x2341, 0x0001), (0x2341, 0x0243), (0x2A03, 0x0043), (0x1A86, 0x7523)]
)
def test_every_documented_board_id_is_a_candidate(fake_ports, vid, pid):
    fake_ports(BUILTIN, usb_port("/dev/ttyACM3", vid, pid))
    assert ports.autodetect() == "/dev/ttyACM3"


def test_explicit_port_wins_without_looking(fake_ports):
    listing = fake_ports(UNO, CLONE)
    assert ports.resolve("socket://localhost:7000") == "socket://localhost:7000"
    listing.assert_not_called()


def test_one_uno_among_other_serial_ports_is_chosen(fake_ports):
    fake_ports(BUILTIN, MOUSE_ADAPTER, UNO)
    assert ports.resolve(None) == "/dev/ttyACM0"


def test_two_candidates_is_an_error_listing_both(fake_ports):
    fake_ports(UNO, CLONE, BUILTIN)
    with pytest.raises(BadInput) as caught:
        ports.autodetect()
    message = str(caught.value)
    assert "\n" not in message
    assert "2 possible rigs" in message
    assert "/dev/ttyACM0" in message and "/dev/ttyUSB0" in message and "SN 8503631" in message
    assert "--port" in message and "RIG_PORT" in message
    assert errors.exit_code(caught.value) == errors.USAGE


def test_no_candidate_lists_what_was_found(fake_ports):
    fake_ports(BUILTIN, MOUSE_ADAPTER)
    with pytest.raises(BadInput) as caught:
        ports.autodetect()
    message = str(caught.value)
    assert message.startswith("no rig found")
    assert "/dev/ttyS0" in message and "/dev/ttyUSB1 (FT232R USB UART 0403:6001)" in message
    assert "emu://" in message


def test_uno_port_helper_prints_the_device_for_make_flash(fake_ports, capsys):
    fake_ports(UNO)
    assert ports.main(["--uno-port"]) == 0
    assert capsys.readouterr().out == "/dev/ttyACM0\n"


@pytest.mark.parametrize("listing", [(), (UNO, CLONE)])
def test_uno_port_helper_fails_with_one_line(fake_ports, capsys, listing):
    fake_ports(*listing)
    assert ports.main(["--uno-port"]) == errors.USAGE
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1


def test_rig_ports_marks_the_likely_rig(rig, fake_ports):
    fake_ports(BUILTIN, UNO)
    result = rig("ports")
    assert result.exit_code == 0
    marked = [line for line in result.stdout.splitlines() if line.startswith("*")]
    assert len(marked) == 2 and "/dev/ttyACM0" in marked[0] and "Arduino Uno" in marked[0]
    assert "/dev/ttyACM0 is used when no --port is given" in marked[1]


def test_rig_ports_json_lists_every_port(rig, fake_ports):
    import json

    fake_ports(BUILTIN, UNO, CLONE)
    result = rig("--json", "ports")
    rows = json.loads(result.stdout)
    assert [r["device"] for r in rows] == ["/dev/ttyACM0", "/dev/ttyS0", "/dev/ttyUSB0"]
    assert [bool(r["rig"]) for r in rows] == [True, False, True]


@pytest.mark.parametrize(
    "device, platform",
    [("COM3", "win32"), ("/dev/cu.usbmodem14101", "darwin"), ("/dev/ttyACM0", "linux")],
)
def test_the_uno_is_found_by_usb_id_under_each_os_port_name(fake_ports, monkeypatch, device, platform):
    monkeypatch.setattr("sys.platform", platform)
    fake_ports(usb_port("COM1" if platform == "win32" else "/dev/ttyS0"), usb_port(device, 0x2341, 0x0043, "Uno"))
    assert ports.resolve(None) == device
