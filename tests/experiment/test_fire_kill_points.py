"""kill -9 of `session run` anywhere in the fire window: every ball that flew is in the log, none twice.

The real firmware in the emulated rig, both valve kinds: a manual valve (valve_pin 0, the operator
opens it at the prompt) and a fitted one (valve_pin 8, pulsed by the firmware). The emulator counts
what really happened on the device: the SHOT events it sent (decoded from its UART trace) and, with
the fitted valve, the valve pulses on D8. After each kill the log must hold a record for every one
of them; the next run shows the unfinished firing and the test answers "did the ball fly?" with the
emulator's truth, so at the end the log's fired shots are exactly the device's.
"""

import sqlite3
import time

import pytest
from experiment_support import rig, rig_json, xdg  # noqa: F401  (fixture)
from pty_operator import PtyOperator

from spinrig.host.emulator.harness import Emulator
from spinrig.host.experiment.shotlog import ShotLog
from spinrig.protocol.codec import FrameDecoder

pytestmark = [pytest.mark.emulator, pytest.mark.slow]  # about 3 min

KILL_POINTS_PER_VALVE = 50  # 100 over both valve kinds
VALVE_MS = 40
FIRED = ("pending", "ok", "redone")  # records of a ball that flew


class DeviceTruth:
    """What the emulated rig did: SHOT events sent (UART trace) and valve pulses started (D8)."""

    def __init__(self, emu, valve_pin):
        self.emu, self.valve_pin = emu, valve_pin
        self.decoder = FrameDecoder()
        self.shots = []  # device shot numbers, in order

    def settle(self):
        """Let bytes already written reach the AVR and the valve pulse end, then count."""
        self.emu.wait_sim(0.3)
        bursts = sorted((e for e in self.emu.drain_events() if e.get("ev") == "tx"), key=lambda e: e["t"])
        for burst in bursts:
            self.shots += [m["shot"] for m in self.decoder.feed(bytes.fromhex(burst["hex"])) if m.name == "SHOT"]
        if self.valve_pin:
            assert self.emu.status()["gpio"][str(self.valve_pin)]["rises"] == len(self.shots), "a pulse without SHOT"
        return len(self.shots)


def records():
    with ShotLog() as log:
        return log.shots(log.session("kills"))


def resolve_unfinished(op, fired_on_device):
    """At the start of a run: answer for the firing the last kill left, then give results."""
    seen = op.expect(r"(did the ball fly\? y = yes.*|but its result was not entered|Enter = spin up)", timeout=60)
    if seen.group(1).startswith("did the ball fly"):
        confirmed = sum(r.status in FIRED for r in records())
        flew = fired_on_device - confirmed
        assert flew in (0, 1), f"{flew} shots fired beyond the log's one unfinished record"
        op.send("y" if flew else "n")
        if not flew:
            op.expect(r"kept as not fired")
            op.expect(r"Enter = spin up")
            return
        op.expect(r"kept as fired: enter its result")
    if not seen.group(1).startswith("Enter"):
        op.expect(r"distance to the 2nd bounce .*: $")
        op.send("3.3\r")
        op.expect(r"1st bounce.*: $")
        op.send("\r")
        op.expect(r"measured spin.*: $")
        op.send("\r")
        op.expect(r"logged \+8 Hz trial")
        op.expect(r"Enter = spin up")


def fire_until(op, valve_pin, kill_after_s=None):
    """Spin up, fire and confirm; with a manual valve open it at its prompt. Kill -9 `kill_after_s`
    after the confirmation; None: wait until the firing is logged and return the time that took."""
    op.send("\r")
    op.expect(r"f or Enter = fire", timeout=60)
    op.send("f")
    op.expect(r"press y to fire")
    op.send("y")
    confirmed_at = time.monotonic()
    deadline = None if kill_after_s is None else confirmed_at + kill_after_s
    opened = valve_pin != 0
    while True:
        now = time.monotonic()
        if deadline is not None and now >= deadline:
            op.kill9()
            return None
        op._read(0.001 if deadline is None else max(0.0, min(0.002, deadline - now)))
        if not opened and "OPEN THE VALVE NOW" in op.text[op._seen :]:
            op.send("\r")
            opened = True
        if deadline is None and "motors stopped while you measure" in op.text[op._seen :]:
            return time.monotonic() - confirmed_at


@pytest.mark.parametrize("valve_pin", [0, 8], ids=["manual-valve", "fitted-valve"])
def test_kill_9_anywhere_in_the_fire_window_loses_no_shot_and_logs_none_twice(xdg, firmware_elf, tmp_path, valve_pin):
    with Emulator(firmware_elf, eeprom=tmp_path / "eeprom.bin", ppr=20, speed=1.0, trace=True) as emu:
        for key, value in (("valve_pin", valve_pin), ("valve_ms", VALVE_MS)):
            assert rig("--port", emu.port, "config", "set", key, value, "--save").exit_code == 0
        rig_json("--json", "session", "new", "kills", "--spins", "8", "--trials", "100")
        truth = DeviceTruth(emu, valve_pin)
        truth.settle()

        # one whole shot measures the fire window: from the `y` to the motors stopping after it
        op = PtyOperator("--port", emu.port, "session", "run", "kills")
        try:
            resolve_unfinished(op, truth.settle())
            window_s = fire_until(op, valve_pin)
            op.kill9()
        finally:
            op.close()
        assert truth.settle() == 1

        kill_points = [window_s * 1.2 * i / (KILL_POINTS_PER_VALVE - 1) for i in range(KILL_POINTS_PER_VALVE)]
        lost = twice = 0
        for kill_after_s in kill_points:
            op = PtyOperator("--port", emu.port, "session", "run", "kills")
            try:
                resolve_unfinished(op, truth.settle())
                fire_until(op, valve_pin, kill_after_s)
            finally:
                op.close()
            fired = truth.settle()
            log = records()
            confirmed = [r for r in log if r.status in FIRED]
            unfinished = [r for r in log if r.status == "firing"]
            assert len(unfinished) <= 1
            lost += max(0, fired - len(confirmed) - len(unfinished))
            twice += max(0, len(confirmed) - fired)

        op = PtyOperator("--port", emu.port, "session", "run", "kills")
        try:
            resolve_unfinished(op, truth.settle())
            op.kill9()
        finally:
            op.close()
    log = records()
    confirmed = [r for r in log if r.status in FIRED]
    print(
        f"valve_pin {valve_pin}: {len(kill_points)} kill points over {window_s * 1.2 * 1000:.0f} ms, "
        f"{len(truth.shots)} shots fired, {len(confirmed)} logged, lost {lost}, twice {twice}"
    )
    assert (lost, twice) == (0, 0)
    assert len(confirmed) == len(truth.shots), "the log's fired shots are not the device's"
    numbers = [r.device_shot for r in confirmed if r.device_shot is not None]
    assert len(numbers) == len(set(numbers)), "one device shot logged twice"
    assert not [r for r in log if r.status == "firing"]
    assert 0 < len(truth.shots) < len(kill_points) + 1, "the kill points did not straddle the FIRE"
    db = sqlite3.connect(ShotLog().path)
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
