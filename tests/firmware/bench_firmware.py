"""Benchmark of the real firmware in the emulated rig; the last line printed is one JSON object.

time_to_ready_s        rest -> READY at 10 Hz, encoders on (SPIN received -> STATE READY sent, sim time)
steady_state_error_pct RMS of the true shaft speeds' error (both motors) over 2 s after READY
overshoot_pct          largest true speed above the target, either motor, SPIN to 2 s after READY
lease_stop_ms          last byte of the last frame -> both duties 0, with no keepalive (sim time)
ack_latency_ratio      median PING round trip (host wall clock) / wire time of request + reply
                       at 115200 baud, with telemetry on at its default rate
loop_hz                control rate: 1 / median interval between duty updates while the slew
                       limiter ramps (each control tick writes a new duty there)
flash_bytes, ram_bytes the image's .text + .data and static .data + .bss
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from emulated_rig import EmulatedRig  # noqa: E402

from spinrig import protocol as P  # noqa: E402
from spinrig.host.emulator.harness import default_elf  # noqa: E402

TARGET_HZ = 10.0
PINGS = 60
BENCH_LEASE = 1  # a token that holds no lease: the PING is answered and renews nothing
BITS_PER_BYTE = 10  # 8N1


def image_size(elf: Path) -> tuple[int, int]:
    sections = {}
    for line in subprocess.run(
        ["avr-size", "-A", "-d", str(elf)], capture_output=True, text=True, check=True
    ).stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[1].isdigit():
            sections[parts[0]] = int(parts[1])
    text, data, bss = (sections.get(s, 0) for s in (".text", ".data", ".bss"))
    return text + data, data + bss


def byte_times(events: list[dict], direction: str) -> list[tuple[float, int]]:
    """(sim time, byte) for every byte of the rx or tx bursts, spread evenly over each burst."""
    out = []
    for e in events:
        if e["ev"] != direction:
            continue
        data = bytes.fromhex(e["hex"])
        step = (e["t_end"] - e["t"]) / max(1, len(data) - 1)
        out += [(e["t"] + i * step, b) for i, b in enumerate(data)]
    return out


def frame_times(events: list[dict], direction: str) -> list[tuple[float, P.Message]]:
    """Each decoded frame with the sim time of its last byte."""
    decoder, out = P.FrameDecoder(), []
    for t, b in byte_times(events, direction):
        out += [(t, m) for m in decoder.feed(bytes([b]))]
    return out


def spin_up(rig: EmulatedRig) -> dict:
    rig.emu.trace(True)
    rig.emu.drain_events()
    samples = []  # (sim time, spin-frame Hz of a, b)
    rig.client.spin(TARGET_HZ)
    ready_seen = None
    while ready_seen is None or samples[-1][0] < ready_seen + 2.0:
        rig.emu.wait_sim(0.01)
        status = rig.emu.status()
        samples.append((status["t"], status["motors"]["a"]["spin_hz"], status["motors"]["b"]["spin_hz"]))
        if ready_seen is None and any(m.name == "STATE" and m["state"] == P.STATES.value("READY") for m in rig.drain()):
            ready_seen = status["t"]
        if samples[-1][0] - samples[0][0] > 10:
            raise SystemExit("bench-firmware: no READY within 10 s")
    rig.emu.trace(False)
    events = rig.emu.drain_events()
    spin_at = next(t for t, m in frame_times(events, "rx") if m.name == "SPIN")
    ready_at = next(
        t for t, m in frame_times(events, "tx") if m.name == "STATE" and m["state"] == P.STATES.value("READY")
    )
    after = [(a, b) for t, a, b in samples if ready_at <= t <= ready_at + 2.0]
    errors = [((v - TARGET_HZ) / TARGET_HZ) ** 2 for pair in after for v in pair]
    peak = max(max(a, b) for _, a, b in samples)
    ramp = [e["t"] for e in events if e["ev"] == "duty" and e["motor"] == "a" and spin_at <= e["t"] <= spin_at + 0.08]
    return {
        "time_to_ready_s": round(ready_at - spin_at, 3),
        "steady_state_error_pct": round(100 * (sum(errors) / len(errors)) ** 0.5, 3),
        "overshoot_pct": round(max(0.0, 100 * (peak - TARGET_HZ) / TARGET_HZ), 3),
        "loop_hz": round(1 / statistics.median(b - a for a, b in zip(ramp, ramp[1:])), 1),
    }


def lease_stop(rig: EmulatedRig) -> float:
    rig.client.stop_keepalive()
    rig.emu.trace(True)
    rig.emu.drain_events()
    rig.drain()
    rig.client.spin(TARGET_HZ)
    if rig.wait_state("IDLE", 3.0) is None:
        raise SystemExit("bench-firmware: the lease never expired")
    rig.emu.trace(False)
    events = rig.emu.drain_events()
    last_rx = max(e["t_end"] for e in events if e["ev"] == "rx")
    cut = {}
    for e in events:
        if e["ev"] == "duty" and e["duty"] == 0 and e["t"] > last_rx:
            cut.setdefault(e["motor"], e["t"])
    rig.client.start_keepalive()
    return round(1000 * (max(cut.values()) - last_rx), 1)


def ack_latency(rig: EmulatedRig) -> float:
    ratios = []
    with rig.raw_port() as port:
        port.reset_input_buffer()
        decoder = P.FrameDecoder()
        for seq in range(PINGS):
            frame = P.encode(P.request("PING", seq, lease=BENCH_LEASE))
            start = time.perf_counter()
            port.write(frame)
            reply = None
            while reply is None:
                for m in decoder.feed(port.read(port.in_waiting or 1)):
                    if m.kind == "ack" and m.seq == seq:
                        reply = m
            elapsed = time.perf_counter() - start
            wire = (len(frame) + len(P.encode(reply))) * BITS_PER_BYTE / P.BAUD
            ratios.append(elapsed / wire)
            time.sleep(0.013)  # land at varying phases of the telemetry
    return round(statistics.median(ratios), 3)


def main() -> int:
    flash, ram = image_size(default_elf())
    with tempfile.TemporaryDirectory() as tmp:
        rig = EmulatedRig(Path(tmp) / "eeprom.bin", ppr=20)
        try:
            result = spin_up(rig)
            rig.client.stop()
            rig.emu.wait_sim(0.5)
            result["lease_stop_ms"] = lease_stop(rig)
            rig.client.stop()
            result["ack_latency_ratio"] = ack_latency(rig)
        finally:
            rig.close()
    result.update(flash_bytes=flash, ram_bytes=ram)
    order = [
        "time_to_ready_s",
        "steady_state_error_pct",
        "overshoot_pct",
        "lease_stop_ms",
        "ack_latency_ratio",
        "loop_hz",
        "flash_bytes",
        "ram_bytes",
    ]
    for key in order:
        print(f"{key:24s} {result[key]}")
    print(json.dumps({key: result[key] for key in order}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
