"""Valve/GPIO probe, EEPROM persistence, external and watchdog resets, sim-time waits."""

import pytest
from emulator_support import MCUSR_EXTRF, MCUSR_PORF, MCUSR_WDRF, Probe

from spinrig.host.emulator.harness import EEPROM_MAGIC

pytestmark = pytest.mark.emulator

CYCLE_S = 1 / 16e6
PROBE_OVERHEAD_S = 64 * CYCLE_S


@pytest.mark.parametrize(
    "pin, port, bit, micros",
    [
        (8, "B", 0, 5000),
        (12, "B", 4, 120000),
        (14, "C", 0, 250),
        (19, "C", 5, 40000),
    ],
)
def test_valve_pulse_length_is_measured_in_sim_time(probe, rig, pin, port, bit, micros):
    assert probe.cmd(f"p {port}{bit} {micros:x}") == "ok"
    g = rig.status()["gpio"][str(pin)]
    assert g["pulses"] == 1 and g["level"] == 0 and g["mode"] == "out"
    # the probe's delay loop takes 16 cycles per us, plus its setup and the port writes
    loop_overhead_s = 16 * CYCLE_S * (micros // 16000)  # one 16 ms chunk after the other
    assert micros * 1e-6 <= g["last_high_s"] <= micros * 1e-6 + PROBE_OVERHEAD_S + loop_overhead_s
    (t_up, up), (t_down, down) = g["edges"]
    assert (up, down) == (1, 0) and t_down - t_up == pytest.approx(g["last_high_s"], abs=1e-12)


def test_pulses_are_counted_per_pin(probe, rig):
    for _ in range(3):
        probe.cmd("p B5 64")
    probe.cmd("p C2 64")
    gpio = rig.status()["gpio"]
    assert gpio["13"]["pulses"] == 3 and gpio["16"]["pulses"] == 1
    assert all(gpio[p]["pulses"] == 0 for p in ("8", "11", "12", "14", "15", "17", "18", "19"))


def test_gpio_edges_are_traced_with_their_time(probe, rig):
    rig.trace(True)
    probe.cmd("p B3 3e8")  # D11, 1000 us
    edges = [e for e in rig.drain_events() if e["ev"] == "gpio"]
    assert [(e["pin"], e["level"]) for e in edges] == [(11, 1), (11, 0)]
    assert edges[1]["t"] - edges[0]["t"] == pytest.approx(edges[1]["high_s"])
    assert 1e-3 <= edges[1]["high_s"] <= 1e-3 + PROBE_OVERHEAD_S


def test_d13_does_not_blink_at_boot(probe, rig):
    rig.reset()
    rig.wait_sim(0.5)
    assert rig.status()["gpio"]["13"]["rises"] == 0


def test_eeprom_persists_across_runs(make_rig, tmp_path):
    image = tmp_path / "ee.bin"
    rig = make_rig(eeprom=image)
    probe = Probe(rig.port)
    assert probe.cmd("R 10") == "R 010=ff"  # no file yet: a blank chip
    assert probe.cmd("E 10 5a") == "ok"
    probe.close()
    assert rig.stop() == 0
    data = image.read_bytes()
    assert data.startswith(EEPROM_MAGIC)
    data = data[len(EEPROM_MAGIC) :]
    assert len(data) == 1024 and data[0x10] == 0x5A and data.count(0xFF) == 1023
    rig = make_rig(eeprom=image)
    probe = Probe(rig.port)
    assert probe.cmd("R 10") == "R 010=5a"
    probe.close()


@pytest.mark.parametrize("how", ["external", "watchdog"])
def test_eeprom_is_written_back_at_every_reset(make_rig, tmp_path, how):
    image = tmp_path / "ee.bin"
    rig = make_rig(eeprom=image)
    probe = Probe(rig.port)
    assert probe.cmd("E 3ff 42") == "ok"
    if how == "external":
        rig.reset()
    else:
        assert probe.cmd("d") == "watchdog"
        assert probe.readline() == f"probe boot mcusr={MCUSR_WDRF:02x}"
    assert image.read_bytes()[len(EEPROM_MAGIC) + 0x3FF] == 0x42  # on disk while the rig still runs
    probe.close()


def test_eeprom_commands_peek_and_poke(probe, rig):
    rig.eeprom_write(0x20, b"\x01\x02\x03")
    assert probe.cmd("R 21") == "R 021=02"
    assert probe.cmd("E 30 99") == "ok"
    assert rig.eeprom_read(0x30, 2) == b"\x99\xff"


def test_power_on_then_external_reset_flags(probe, rig):
    assert probe.boot_mcusr() == MCUSR_PORF
    reply = rig.reset()
    assert reply["mcusr"] == MCUSR_EXTRF  # the probe cleared MCUSR at boot, as firmware should
    assert probe.readline() == f"probe boot mcusr={MCUSR_EXTRF:02x}"
    resets = rig.status()["resets"]
    assert resets == {
        "power_on": 1,
        "external": 1,
        "watchdog": 0,
        "total": 2,
        "last_cause": "external",
        "last_mcusr": MCUSR_EXTRF,
    }


def test_mcusr_keeps_flags_the_firmware_did_not_clear(probe, rig):
    probe.write(0x54, MCUSR_PORF)  # as if the firmware had left PORF set
    assert rig.reset()["mcusr"] == MCUSR_PORF | MCUSR_EXTRF


def test_watchdog_reset_is_detected_and_counted(probe, rig):
    rig.trace(True)
    assert probe.cmd("d") == "watchdog"
    assert probe.readline() == f"probe boot mcusr={MCUSR_WDRF:02x}"
    resets = rig.status()["resets"]
    assert resets["watchdog"] == 1 and resets["external"] == 0 and resets["last_cause"] == "watchdog"
    events = [e for e in rig.drain_events() if e["ev"] == "reset"]
    assert [(e["cause"], e["mcusr"]) for e in events] == [("watchdog", MCUSR_WDRF)]
    assert probe.cmd("x alive") == "alive"


def test_reset_flush_discards_output_not_yet_read(probe, rig):
    for i in range(20):
        probe.port.write(f"x stale {i}\n".encode())
    rig.wait_sim(0.1)
    rig.reset(flush=True)
    assert probe.readline() == f"probe boot mcusr={MCUSR_EXTRF:02x}"


def test_motors_coast_through_a_reset(probe, rig):
    from emulator_support import IN1, PB1, PORTB

    probe.enable_outputs()
    probe.write(PORTB, PB1)
    probe.directions(IN1)
    rig.wait_sim(1.0)
    rig.reset()
    a = rig.status()["motors"]["a"]
    assert a["dir"] == "coast" and a["en_duty"] == 0 and a["hz"] > 15


def test_wait_and_until_reply_at_the_simulated_time(rig):
    t0 = rig.ping()
    reply = rig.wait_sim(0.25)
    assert reply["from"] >= t0 and reply["t"] - reply["from"] == pytest.approx(0.25, abs=CYCLE_S)
    reached = reply["t"]
    assert rig.wait_until(reached + 0.1)["t"] == pytest.approx(reached + 0.1, abs=CYCLE_S)
    late = rig.wait_until(0.0)  # a time already past replies at once
    assert late["t"] - late["from"] <= 2 * CYCLE_S and late["t"] >= reached + 0.1


def test_a_crashed_core_keeps_the_rig_running_until_reset(probe, rig):
    rig.trace(True)
    assert probe.cmd("k") == "crash"
    t = rig.ping()
    assert rig.wait_sim(0.1)["t"] >= t + 0.1  # simulated time goes on around the dead chip
    assert rig.status()["state"] == "crashed"
    assert [e["state"] for e in rig.drain_events() if e["ev"] == "cpu"] == ["crashed"]
    rig.reset()
    assert probe.readline() == f"probe boot mcusr={MCUSR_EXTRF:02x}"
    assert rig.status()["state"] == "running"
