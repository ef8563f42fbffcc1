"""UART0 <-> pty bridge: pyserial at 115200 against the probe sketch, byte timing, noise, unplug."""

import os
import time

import pytest
import serial
from emulator_support import Probe

pytestmark = pytest.mark.emulator

BYTE_S = 17 * 8 * 10 / 16e6  # 8N1 at UBRR0 = 16 with U2X0: 85 us


def test_many_echo_lines_arrive_complete_and_in_order(probe, rig):
    lines = [f"line {i:04d} {'abcdefghijklmnopqrstuvwxyz'[i % 26 :]}" for i in range(300)]
    for text in lines:
        assert probe.cmd(f"x {text}") == text
    received = probe.received()
    uart = rig.status()["uart"]
    assert uart["rx_dropped"] == 0 and uart["tx_dropped"] == 0
    assert uart["rx"] == received


def test_a_firmware_that_stops_reading_makes_bytes_late_and_loses_none(probe, rig):
    assert rig.status()["uart"]["rx_late"] == 0, "the echo loop reads each byte within its frame time"
    # a 5 ms pulse with interrupts off, then an echo sent right behind it: its bytes reach a
    # receiver nobody reads for ~60 frame times; the wire waits instead of overrunning
    probe.port.write(f"p B5 {5000:x}\nx behind the pulse\n".encode())
    assert probe.readline() == "ok"
    assert probe.readline() == "behind the pulse"
    uart = rig.status()["uart"]
    assert uart["rx_late"] >= 1 and uart["rx_dropped"] == 0


def test_output_waits_in_the_pty_while_the_client_does_not_read(probe, rig):
    for i in range(60):
        probe.port.write(f"x unread {i:02d} {'#' * 40}\n".encode())
    rig.wait_sim(0.5)  # the probe has long answered everything; nobody has read yet
    assert rig.status()["uart"]["tx_dropped"] == 0
    for i in range(60):
        assert probe.readline() == f"unread {i:02d} {'#' * 40}"


def test_clients_may_close_and_reopen_the_port(rig):
    for attempt in range(3):
        p = Probe(rig.port)
        assert p.cmd(f"x attempt {attempt}") == f"attempt {attempt}"
        p.close()
    assert rig.status()["uart"]["pty_opens"] == 1


def test_bytes_take_exactly_one_frame_time_on_the_wire(probe, rig):
    rig.trace(True)
    text = "0123456789" * 3
    assert probe.cmd(f"x {text}") == text
    rig.wait_sim(0.01)
    bursts = {e["ev"]: e for e in rig.drain_events() if e["ev"] in ("rx", "tx")}
    rx = bursts["rx"]
    assert bytes.fromhex(rx["hex"]) == f"x {text}\n".encode()
    assert (rx["t_end"] - rx["t"]) / (rx["n"] - 1) == pytest.approx(BYTE_S, abs=1e-9)
    tx = bursts["tx"]
    assert bytes.fromhex(tx["hex"]) == f"{text}\n".encode()
    # the reply starts after the request's last byte was received, bytes back to back
    assert tx["t"] > rx["t_end"]
    assert (tx["t_end"] - tx["t"]) / (tx["n"] - 1) == pytest.approx(BYTE_S, rel=0.05)
    assert rig.status()["uart"]["byte_us"] == pytest.approx(85.0)


def test_line_noise_reaches_the_firmware_and_is_counted(probe, rig):
    probe.port.write(b"x ")  # the noise lands in an echo command, whatever its bytes are
    rig.wait_sim(0.01)
    rig.inject("noise", count=500, exclude=[0x0A])
    rig.wait_sim(500 * BYTE_S + 0.01)
    uart = rig.status()["uart"]
    assert uart["rx_noise"] == 500 and uart["noise_pending"] == 0
    probe.port.write(b"\n")
    probe.sync()
    assert probe.received() == rig.status()["uart"]["rx"]


def test_noise_interleaves_with_the_hosts_bytes_and_honours_exclusions(make_rig):
    rig = make_rig(speed=1.0)
    probe = Probe(rig.port)
    rig.trace(True)
    rig.inject("noise", count=3000, exclude=[*range(0, 0x41), *range(0x42, 256)])  # only 'A'
    sent = b"x " + b"b" * 60 + b"\n"
    probe.port.write(sent)
    rig.wait_sim(3000 * BYTE_S + 0.05)
    wire = b"".join(bytes.fromhex(e["hex"]) for e in rig.drain_events() if e["ev"] == "rx")
    probe.close()
    assert wire.count(b"A") == 3000
    assert wire.replace(b"A", b"") == sent
    first, last = wire.index(b"x"), wire.index(b"\n")
    assert b"A" in wire[first:last]  # noise between the host's bytes, not only around them
    assert rig.status()["uart"]["rx_noise"] == 3000


def test_clear_noise_drops_what_is_still_pending(rig):
    rig.inject("noise", count=100000)
    assert rig.clear("noise")["ok"]
    rig.wait_sim(0.01)
    uart = rig.status()["uart"]
    assert uart["noise_pending"] == 0 and uart["rx_noise"] < 1000


def test_unplug_makes_the_port_vanish_and_replug_gives_a_new_one(probe, rig):
    old_path = rig.port
    assert rig.inject("unplug")["pty"] is None
    assert not os.path.exists(old_path)
    with pytest.raises(serial.SerialException):
        probe.port.write(b"x hello?\n")
        probe.port.read(1)
    t = rig.status()["t"]
    assert rig.wait_sim(0.2)["t"] >= t + 0.2  # the AVR keeps running without its cable
    status = rig.status()
    assert status["unplugged"] and status["pty"] is None and status["state"] == "running"
    new_path = rig.clear("unplug")["pty"]
    assert rig.port == new_path and os.path.exists(new_path)
    replugged = Probe(new_path)
    assert replugged.cmd("x back again") == "back again"
    replugged.close()
    assert rig.status()["uart"]["pty_opens"] == 2


def test_bytes_sent_while_the_receiver_is_off_are_lost_and_counted(probe, rig):
    probe.write(0xC1, 0x08)  # UCSR0B: TX only, receiver off
    probe.port.write(b"lost\n")
    rig.wait_sim(0.01)
    assert rig.status()["uart"]["rx_dropped"] == 5


def test_pacing_keeps_simulated_time_at_or_behind_the_wall_clock(make_rig):
    rig = make_rig(speed=1.0)
    wall = time.monotonic()
    start_t = rig.status()["t"]
    # `until` names the end in simulated time: the host's round trip does not count in it
    reached = rig.wait_until(start_t + 1.0)["t"]
    elapsed = time.monotonic() - wall
    status = rig.status()
    print(f"paced: {reached - start_t:.3f} sim s in {elapsed:.3f} wall s, rtf {status['rtf']:.3f}")
    # it ends at the first poll (250 us) past the mark; compared in microseconds, as the rig counts
    assert 1_000_000 <= round((reached - start_t) * 1e6) <= 1_001_000
    # never runs ahead of real time (slower is allowed: shared machine); a lag under 50 ms is
    # made up, so the window may close that much early
    assert elapsed >= 0.95
    assert status["speed"] == 1.0
