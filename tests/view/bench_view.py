"""Benchmark of the live view inside `rig spin`: the last line printed is one JSON object.

`rig --json spin -10 --until-ready --hold ... --view` on the emulated rig (real firmware), measured
for PHASE_S seconds with no viewer, then with a crowd (twenty headless Chromium on the page at the
lowest CPU priority and thirty clients that never read their stream):

host_gap_max_s, host_gap_p50_s   pauses between the host's frames as the firmware received them
                                 (emulator trace, simulated time): the keepalive's pace (lease 1 s)
tel_to_viewer_p50_ms, _p95_ms    host wall clock from a TEL in `rig` to its event at a reading viewer
tel_per_s                        telemetry events that reader received per second
viewers                          event streams open during the crowd phase
"""

from __future__ import annotations

import http.client
import json
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent / "experiment")]

from pty_operator import PtyOperator  # noqa: E402
from test_view_browser import Crowd  # noqa: E402

from spinrig.host.emulator.harness import Emulator  # noqa: E402

PHASE_S = 8.0


def read_telemetry(url, seconds):
    """[(received wall clock, the TEL's at_ms)] for every tel event one reading viewer gets."""
    host, port = re.match(r"http://([\d.]+):(\d+)/", url).groups()
    connection = http.client.HTTPConnection(host, int(port), timeout=10)
    connection.request("GET", "/events")
    reply = connection.getresponse()
    got, name, end = [], None, time.monotonic() + seconds
    while time.monotonic() < end:
        line = reply.readline().decode().rstrip("\n")
        if line.startswith("event: "):
            name = line[7:]
        elif line.startswith("data: ") and name == "tel":
            got.append((time.time() * 1000, json.loads(line[6:])["at_ms"]))
    connection.close()
    return got


def phase(emu, url, seconds):
    start = emu.ping()
    tel = read_telemetry(url, seconds)
    end = emu.ping()
    received = sorted(e["t"] for e in emu.drain_events() if e.get("ev") == "rx" and start <= e["t"] <= end)
    gaps = [b - a for a, b in zip(received, received[1:])]
    delays = sorted(now - at for now, at in tel)
    return {
        "host_gap_max_s": round(max(gaps), 3),
        "host_gap_p50_s": round(statistics.median(gaps), 3),
        "tel_to_viewer_p50_ms": round(statistics.median(delays), 1),
        "tel_to_viewer_p95_ms": round(delays[int(0.95 * (len(delays) - 1))], 1),
        "tel_per_s": round(len(tel) / seconds, 1),
    }


def viewers(url):
    host, port = re.match(r"http://([\d.]+):(\d+)/", url).groups()
    connection = http.client.HTTPConnection(host, int(port), timeout=10)
    connection.request("GET", "/api/state")
    return json.loads(connection.getresponse().read())["viewers"]


def run():
    results = {}
    with tempfile.TemporaryDirectory() as tmp, Emulator(eeprom=Path(tmp) / "eeprom.bin", trace=True) as emu:
        op = PtyOperator(
            "--json", "--port", emu.port, "spin", "-10", "--until-ready", "--hold", "3600", "--view", "127.0.0.1:0"
        )
        crowd = None
        try:
            url = op.expect(r"live view: (http://127\.0\.0\.1:\d+/)").group(1)
            op.expect(r'"ready": true')
            results["alone"] = phase(emu, url, PHASE_S)
            crowd = Crowd(url, Path(tmp))
            crowd.wait_until_watching(pages_too=0)
            results["crowd"] = phase(emu, url, PHASE_S)
            results["crowd"]["viewers"] = viewers(url)
            op.send("\x03")
            op.wait(timeout=30)
        finally:
            if crowd is not None:
                crowd.close()
            op.close()
    return results


if __name__ == "__main__":
    print(json.dumps(run()))
