"""The live view in Debian's Chromium (Playwright) against the real firmware in the emulated rig, `rig` typed at on a pty.

Everything is read from the rendered page; the terminal (with -v, every frame the rig sent)
is what the page is checked against. Screenshots land in build/view/.
"""

import contextlib
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from experiment_support import rig_json, xdg  # noqa: F401  (fixture)
from playwright.sync_api import expect
from pty_operator import PtyOperator
from test_session_run import fire, results
from view_support import chromium_path

from spinrig.host.emulator.harness import default_binary
from spinrig.host.experiment.shotlog import ShotLog

pytestmark = [pytest.mark.emulator, pytest.mark.browser]

SHOTS = Path(__file__).resolve().parents[2] / "build" / "view"
TEL_FRAME = re.compile(r"< \$\d+,TEL,(\d+),\d+,\d+,(-?\d+),(-?\d+),(-?\d+),")
# records every text #state shows, with the page's clock, from the moment it is installed
RECORD_STATES = """() => {
  window.statesSeen = [];
  new MutationObserver(() => statesSeen.push([document.getElementById('state').textContent, Date.now()]))
    .observe(document.getElementById('state'), {childList: true, characterData: true, subtree: true});
}"""


@pytest.fixture(autouse=True)
def built(firmware_elf):
    if not default_binary().exists():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")


def viewed(*args):
    """`rig ARGS --view 127.0.0.1:0` on a pty, and the URL it printed."""
    op = PtyOperator(*args, "--view", "127.0.0.1:0")
    return op, op.expect(r"live view: (http://127\.0\.0\.1:\d+/)").group(1)


def text(page, selector):
    return page.locator(selector).inner_text()


def wait_text(page, selector, wanted, timeout_ms=10_000):
    # a locator assertion, not wait_for_function: the page's CSP forbids evaluating strings in it
    expect(page.locator(selector)).to_contain_text(wanted, timeout=timeout_ms)


def wait_until(page, expression, timeout_s=10.0):
    deadline = time.monotonic() + timeout_s
    while not page.evaluate(expression):
        assert time.monotonic() < deadline, f"{expression} never held"
        time.sleep(0.02)


# every element of every panel shown, against its panel's box: [(panel, element, its box, the panel's)]
OUTSIDE_ITS_PANEL = """() => {
  const box = (r) => [r.left, r.top, r.right, r.bottom].map(Math.round);
  const outside = [];
  for (const panel of document.querySelectorAll(".panel")) {
    if (!panel.getClientRects().length) continue;
    const p = panel.getBoundingClientRect();
    if (p.right > innerWidth + 0.5 || p.bottom > innerHeight + 0.5 || p.left < -0.5 || p.top < -0.5)
      outside.push([panel.id, "the window", box(p), [0, 0, innerWidth, innerHeight]]);
    for (const el of panel.querySelectorAll("*")) {
      if (!el.getClientRects().length) continue;
      const r = el.getBoundingClientRect();
      if (r.width === 0 && r.height === 0) continue;
      if (r.right > p.right + 0.5 || r.bottom > p.bottom + 0.5 || r.left < p.left - 0.5 || r.top < p.top - 0.5)
        outside.push([panel.id, el.tagName.toLowerCase() + (el.id ? "#" + el.id : "." + el.getAttribute("class")), box(r), box(p)]);
    }
  }
  return outside;
}"""


def assert_panels_fit(page):
    """Nothing clipped: every panel inside the window, everything in a panel inside the panel."""
    outside = page.evaluate(OUTSIDE_ITS_PANEL)
    size = page.viewport_size
    assert outside == [], f"at {size['width']}x{size['height']}, outside its panel: {outside[:5]}"


def screenshot(page, name):
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / name))


def telemetry(screen):
    """(state, target, A, B) of every TEL frame the terminal showed, in Hz."""
    return [(int(s), int(t) / 1000, int(a) / 1000, int(b) / 1000) for s, t, a, b in TEL_FRAME.findall(screen)]


def test_spin_page_follows_the_rig_state_speeds_prediction_and_shot(xdg, page):
    op, url = None, None
    try:
        op = PtyOperator("-v", "--port", "emu://", "spin", "-10", "--view", "127.0.0.1:0")
        before = op.expect(
            r"predicted: 2nd bounce at ([\d.]+) m ± ([\d.]+) m \(minmax [\d.]+\.\.[\d.]+ m\), 1st bounce at ([\d.]+) m"
        )
        url = op.expect(r"live view: (http://127\.0\.0\.1:\d+/)").group(1)
        page.goto(url)
        after = op.expect(r"predicted at the measured ([+-][\d.]+) Hz: 2nd bounce at ([\d.]+) m ± ([\d.]+) m")
        wait_text(page, "#state", "READY")

        # the prediction: the terminal's numbers, at the set and at the measured spin
        wait_text(page, "#pred-measured-distance", after.group(2))
        assert text(page, "#pred-set-distance") == before.group(1)
        assert text(page, "#pred-set-spread") == before.group(2)
        assert text(page, "#pred-set-first") == before.group(3)
        assert text(page, "#pred-measured-spread") == after.group(3)
        assert text(page, "#pred-measured-spin") == after.group(1)

        # stop, then spin up again while the page watches: SPINUP, then READY within 1 s of the firmware's event
        op.expect(r"keys: f or Enter")
        op.send("s")
        wait_text(page, "#state", "IDLE")
        page.evaluate(RECORD_STATES)
        op.send("r")
        op.expect(r"< \$\d+,STATE,2,")  # SPINUP
        op.expect(r"< \$\d+,STATE,3,2,")  # READY, from SPINUP
        firmware_ready_at = time.time()
        wait_until(page, "statesSeen.some(([s]) => s === 'READY')")
        seen = page.evaluate("statesSeen")
        states = [s for s, _ in seen]
        assert "SPINUP" in states and states.index("SPINUP") < states.index("READY"), seen
        page_ready_at = next(at for s, at in seen if s == "READY") / 1000
        assert page_ready_at - firmware_ready_at < 1.0, (
            f"READY on the page {page_ready_at - firmware_ready_at:.3f} s late"
        )

        # the speeds shown are a telemetry frame's (within 1 %)
        page.wait_for_timeout(500)
        shown = float(text(page, "#speed-a")), float(text(page, "#speed-b"))
        op.expect(r"TEL")  # take in the frames printed meanwhile
        recent = telemetry(op.text)[-4:]
        assert any(
            abs(shown[0] - a) <= 0.01 * abs(a) and abs(shown[1] - b) <= 0.01 * abs(b) for _, _, a, b in recent
        ), (shown, recent)
        assert text(page, "#target") == "-10.00"

        # a shot: the page shows its record
        op.send("f")
        op.expect(r"press y to fire")
        op.send("y")
        op.expect(r"OPEN THE VALVE NOW")
        op.send("\r")
        number = op.expect(r"shot #(\d+) at").group(1)
        wait_text(page, "#last-shot", f"#{number} at")
        assert_panels_fit(page)
        screenshot(page, "spin.png")
        op.send("q")
        assert op.wait() == 0
    finally:
        if op is not None:
            op.close()


@pytest.mark.slow
def test_session_run_page_grows_graph_4_shot_by_shot_with_a_crowd_watching(xdg, browser, tmp_path):
    """Twenty browsers and thirty streams that are never read watch the campaign, five of the
    browsers are killed between the shots: the page shows every point, and no shot is lost."""
    rig_json("--json", "session", "new", "court", "--spins", "-10,10", "--trials", "2")
    op, url = viewed("--port", "emu://", "session", "run", "court")
    crowd = Crowd(url, tmp_path)
    # a context each, as two people's browsers (one browser keeps at most six connections to a
    # server over HTTP/1.1, and each page holds one open for its event stream)
    contexts = [browser.new_context(viewport={"width": 1920, "height": 1080}) for _ in range(2)]
    try:
        pages = [context.new_page() for context in contexts]
        for page in pages:
            page.goto(url)
            wait_text(page, "#session-progress", "0 of 4 measured")
        assert pages[0].locator("#graph4 circle.mean").count() == 0
        curve = pages[0].locator("#graph4 polyline.curve").get_attribute("points")
        assert len(curve.split()) == 129, "the model curve over -16..16 Hz"
        crowd.wait_until_watching(pages_too=len(pages))

        fire(op)
        logged = results(op, "3.52")
        for page in pages:
            wait_text(page, "#session-progress", "1 of 4 measured")
        point = pages[1].locator("#graph4 circle.mean")
        assert point.count() == 1
        assert float(point.get_attribute("data-distance")) == 3.52
        assert float(point.get_attribute("data-setting")) == float(logged.group(1))
        assert abs(float(point.get_attribute("data-spin")) - float(logged.group(4))) < 0.005
        assert "3.520" in text(pages[1], "#table4")

        crowd.kill(5)
        fire(op)
        results(op, "3.40")
        for page in pages:
            wait_text(page, "#session-progress", "2 of 4 measured")
        point = pages[0].locator("#graph4 circle.mean")
        assert point.count() == 1 and point.get_attribute("data-n") == "2"
        assert float(point.get_attribute("data-distance")) == pytest.approx(3.46)
        assert pages[0].locator("#graph4 line.errbar").count() >= 1, "two shots: an error bar"
        assert text(pages[0], "#last-shot").startswith("-10.0 Hz trial 2: 3.400 m")
        assert_panels_fit(pages[0])
        screenshot(pages[0], "session.png")
        op.send("q")
        assert op.wait() == 0
    finally:
        for context in contexts:
            context.close()
        crowd.close()
        op.close()
    with ShotLog() as log:
        measured = [s.distance_m for s in log.shots(log.session("court"), statuses=("ok",))]
    assert measured == [3.52, 3.40], "no shot lost while the crowd watched"


def test_monitor_page_shows_the_rig_without_a_prediction(xdg, page):
    op, url = viewed("--port", "emu://", "monitor")
    try:
        page.goto(url)
        wait_text(page, "#command", "rig monitor")
        wait_text(page, "#state", "IDLE")
        wait_text(page, "#speed-a", "+0.00")
        wait_text(page, "#flight", "no prediction")
        assert text(page, "#link").startswith("emu:// · firmware ")
        for width, height in ((1920, 1080), (1280, 720), (1024, 768)):
            page.set_viewport_size({"width": width, "height": height})
            wait_until(page, "Math.abs(document.body.getBoundingClientRect().width - innerWidth) < 1")
            assert_panels_fit(page)
        op.send("\x03")  # Ctrl-C ends `rig monitor` normally
        assert op.wait() == 0
        wait_text(page, "#connection", "offline")
    finally:
        op.close()


def test_a_page_left_open_follows_the_next_command_on_the_same_port(xdg, page):
    """The projector keeps its tab: when one command ends and the next serves the same port,
    the page reconnects by itself and shows the new command, nothing of the last one."""
    import socket

    rig_json("--json", "session", "import", "--essay", "essay")
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    first = PtyOperator("view", "essay", "--view", f"127.0.0.1:{port}")
    try:
        first.expect(r"live view: ")
        page.goto(f"http://127.0.0.1:{port}/")
        wait_text(page, "#session-progress", "27 of 27 measured")
        first.send("\x03")
        assert first.wait() == 0
        wait_text(page, "#connection", "offline")
    finally:
        first.close()
    second = PtyOperator("--port", "emu://", "monitor", "--view", f"127.0.0.1:{port}")
    try:
        second.expect(r"live view: ")
        wait_text(page, "#command", "rig monitor", timeout_ms=20_000)  # EventSource retries by itself
        wait_text(page, "#state", "IDLE")
        assert not page.locator("#session").is_visible(), "the last command's campaign is gone"
        assert page.locator("#rig").is_visible()
    finally:
        second.close()


def test_the_page_needs_no_network_but_its_server(xdg, page):
    """Every request that is not to the view's own server is blocked and recorded: none is made."""
    rig_json("--json", "session", "import", "--essay", "essay")
    op, url = viewed("view", "essay")
    elsewhere, served = [], []
    origin = url.rstrip("/")

    def only_the_server(route):
        request_url = route.request.url
        if request_url.startswith(origin + "/") or request_url == origin:
            served.append(request_url)
            route.continue_()
        else:
            elsewhere.append(request_url)
            route.abort()

    try:
        page.route("**/*", only_the_server)
        page.goto(url)
        wait_text(page, "#session-progress", "27 of 27 measured")
        assert page.locator("#table4 tr").count() == 10  # the heading and the essay's nine settings
        assert page.locator("#graph4 circle.mean").count() == 9
        assert page.locator("#graph4 circle.shot").count() == 27
        assert elsewhere == [], elsewhere
        assert {u[len(origin) :] for u in served} >= {"/", "/view.css", "/view.js", "/events"}
        assert_panels_fit(page)
        screenshot(page, "rig-view.png")
    finally:
        op.close()


@pytest.mark.slow
def test_slow_and_killed_clients_do_not_slow_the_control_loop(xdg, page, firmware_elf, tmp_path):
    """While `rig spin` holds READY: the crowd (twenty browsers, five of them killed mid-stream,
    and thirty streams never read). The emulator's trace of what the firmware received shows
    the host's keepalive kept its pace, and the lease never ran out."""
    from spinrig.host.emulator.harness import Emulator

    with Emulator(firmware_elf, eeprom=tmp_path / "eeprom.bin", ppr=20, speed=1.0, trace=True) as emu:
        # --json: no progress line, so the terminal needs no reading while the clients come and go;
        # the hold lasts until the test is done with them (Ctrl-C ends it)
        op, url = viewed("--json", "--port", emu.port, "spin", "-10", "--until-ready", "--hold", "3600")
        crowd = Crowd(url, tmp_path)
        try:
            op.expect(r'"ready": true')
            ready_t = emu.ping()
            page.goto(url)
            wait_text(page, "#state", "READY")
            crowd.wait_until_watching(pages_too=1)
            crowd.kill(5)
            time.sleep(2)
            end_t = emu.ping()
            op.send("\x03")
            assert op.wait(timeout=30) == 130, op.text[-2000:]
            assert "motors stopped" in op.text
        finally:
            crowd.close()
            op.close()
        received = sorted(e["t"] for e in emu.drain_events() if e.get("ev") == "rx" and ready_t <= e["t"] <= end_t)
    gaps = [b - a for a, b in zip(received, received[1:])]
    assert len(received) > 20 and max(gaps) < 0.5, (
        f"longest pause between host frames {max(gaps):.3f} s over {len(received)} frames (lease 1 s, keepalive 0.3 s)"
    )


class Crowd:
    """Twenty headless browsers on the page (at the lowest CPU priority: in a class they run on
    other computers) and thirty clients that open the event stream and never read it."""

    BROWSERS, STALLED = 20, 30

    def __init__(self, url, tmp_path):
        self.url = url
        self.browsers = [
            subprocess.Popen(
                ["nice", "-n", "19", chromium_path(), "--headless=new", "--no-sandbox", "--disable-gpu"]
                + [f"--user-data-dir={tmp_path / f'browser{i}'}", url],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
            for i in range(self.BROWSERS)
        ]
        self.stalled = [stalled_stream(url) for _ in range(self.STALLED)]
        self.killed = 0

    def wait_until_watching(self, pages_too):
        everyone = self.BROWSERS + self.STALLED + pages_too
        wait_for_viewers(self.url, lambda n: n >= everyone, f"{everyone} viewers")

    def kill(self, n):
        """SIGKILL n of the browsers, and wait until the server has ended their streams (counted
        from the streams open just before: a browser may briefly hold a second one while its
        EventSource reconnects)."""
        before = wait_for_viewers(self.url, lambda viewers: True, "a count")
        for proc in self.browsers[self.killed : self.killed + n]:
            os.killpg(proc.pid, signal.SIGKILL)
        self.killed += n
        wait_for_viewers(self.url, lambda viewers: viewers <= before - n, "the killed browsers' streams to end")

    def close(self):
        for proc in self.browsers:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for sock in self.stalled:
            sock.close()


def wait_for_viewers(url, condition, what, timeout_s=120.0):
    import json
    import urllib.request

    deadline = time.monotonic() + timeout_s
    while True:
        viewers = json.load(urllib.request.urlopen(url + "api/state", timeout=5))["viewers"]
        if condition(viewers):
            return viewers
        assert time.monotonic() < deadline, f"waited for {what}: {viewers} streams open"
        time.sleep(0.2)


def stalled_stream(url):
    """A client that asks for the event stream and never reads a byte of it."""
    import socket

    host, port = re.match(r"http://([\d.]+):(\d+)/", url).groups()
    sock = socket.create_connection((host, int(port)))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.sendall(b"GET /events HTTP/1.1\r\nHost: view\r\n\r\n")
    return sock


def campaign_document(name, settings, trials):
    """A session export with `settings` spins over -16..16 Hz, `trials` each, all measured but
    the last slot (so that `session run` has one to shoot)."""
    spins = [round(-16 + 32 * i / (settings - 1), 2) for i in range(settings)]
    plan = [
        {"position": i, "setting_hz": s, "trial": t}
        for i, (s, t) in enumerate((s, t) for s in spins for t in range(1, trials + 1))
    ]
    shots = [
        {
            **slot,
            "status": "ok",
            "spin_source": "video",
            "spin_hz": round(slot["setting_hz"] * 0.9 + 0.05 * slot["trial"], 2),
            "distance_m": round(3.3 - 0.02 * slot["setting_hz"] + 0.03 * slot["trial"], 3),
        }
        for slot in plan[:-1]
    ]
    session = {"name": name, "trials": trials, "spins": spins}
    return {"format": "spinrig-session", "schema": 4, "session": session, "plan": plan, "shots": shots}


@pytest.mark.parametrize("settings, trials", [(9, 1), (9, 10), (17, 1), (17, 10), (33, 2)])
@pytest.mark.parametrize("command", ["session run", "view"])
def test_a_campaign_of_any_size_fits_its_panel_on_a_projector_and_a_laptop(
    xdg, page, tmp_path, command, settings, trials
):
    """Beside the rig (`session run`) or alone (`rig view`): Table 4 and Graph 4 shrink to the
    room they have, at 1920x1080 and 1280x720; past what fits, the table shows the rows around
    the latest setting and says how many more there are, the graph shows every one."""
    import json

    file = tmp_path / "campaign.json"
    file.write_text(json.dumps(campaign_document("court", settings, trials)))
    rig_json("--json", "session", "import", str(file))
    args = ("--port", "emu://", "session", "run", "court") if command == "session run" else ("view", "court")
    op, url = viewed(*args)
    planned = settings * trials
    means = settings if trials > 1 else settings - 1  # the last setting's one slot is the one left
    try:
        for width, height in ((1920, 1080), (1280, 720), (1024, 768)):
            page.set_viewport_size({"width": width, "height": height})
            if page.url != url:
                page.goto(url)
            # the page has laid itself out again for the new size
            wait_until(page, "Math.abs(document.body.getBoundingClientRect().width - innerWidth) < 1")
            wait_text(page, "#session-progress", f"{planned - 1} of {planned} measured")
            expect(page.locator("#graph4 circle.mean")).to_have_count(means)
            assert page.locator("#graph4 circle.shot").count() == planned - 1
            assert_panels_fit(page)
            rows = page.locator("#table4 tr:not(.more)").count() - 1  # less the heading
            more = page.locator("#table4 tr.more")
            if more.count() == 0:
                assert rows == means, "no line saying so: every row is shown"
            else:
                hidden = int(re.match(r"\+(\d+) more settings", more.inner_text()).group(1))
                assert rows + hidden == means and rows >= 15
                assert "+16.00" in text(page, "#table4 tr.latest"), "the latest setting stays in view"
            if settings <= 17:
                assert more.count() == 0, "up to 17 settings every row is shown"
            elif width / height > 1.7:
                assert more.count() == 1, "33 settings do not all fit a 16:9 screen"
            graph, panel = page.locator("#graph4").bounding_box(), page.locator("#session").bounding_box()
            assert graph["height"] >= panel["height"] / 3, ("Graph 4 keeps a third of the panel at least", graph, panel)
            screenshot(page, f"campaign-{command.replace(' ', '-')}-{settings}x{trials}-{width}.png")
    finally:
        op.close()
