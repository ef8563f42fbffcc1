"""The live view's server over real HTTP: read-only by construction, assets from the package, the hub coalescing for slow clients, `--view` refusals."""

import hashlib
import http.client
import json
import os
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from experiment_support import one_line_error, rig, xdg  # noqa: F401  (fixture)

from spinrig.host.view.hub import Hub
from spinrig.host.view.live import LiveView

PAGES = ("/", "/view.css", "/view.js", "/api/state", "/events")
METHODS = ("POST", "PUT", "DELETE", "PATCH", "HEAD", "OPTIONS", "TRACE", "FIRE", "PROPFIND")


@pytest.fixture
def served():
    with LiveView(("127.0.0.1", 0), "rig spin -10") as view:
        yield view


def request(view, method, path, body=None):
    connection = http.client.HTTPConnection(view.server.host, view.server.port, timeout=5)
    try:
        connection.request(method, path, body=body)
        reply = connection.getresponse()
        return reply.status, dict(reply.getheaders()), reply.read(4096) if path != "/events" else b""
    finally:
        connection.close()


def test_every_method_but_get_is_refused_on_every_path(served):
    for path in (*PAGES, "/nope", "/api/fire"):
        for method in METHODS:
            status, headers, _ = request(served, method, path, body=b'{"fire": true}')
            assert status == 405, (method, path, status)
            assert headers["allow"] == "GET"


def test_unknown_paths_are_404_and_nothing_reaches_the_file_system(served):
    for path in (
        "/nope",
        "/static/view.js",
        "/index.html",
        "/../pyproject.toml",
        "/%2e%2e/server.py",
        "/events/x",
        "/api",
    ):
        status, _, body = request(served, "GET", path)
        assert status == 404, (path, status, body)


def test_the_page_and_its_assets_come_from_the_package_and_may_talk_to_this_server_only(served):
    from importlib import resources

    static = resources.files("spinrig.host.view").joinpath("static")
    for path, name in (("/", "index.html"), ("/view.css", "view.css"), ("/view.js", "view.js")):
        status, headers, body = request(served, "GET", path)
        assert status == 200 and body == static.joinpath(name).read_bytes()[:4096]
        assert "default-src 'self'" in headers["content-security-policy"]
    html = static.joinpath("index.html").read_text()
    assert "http://" not in html.replace('xmlns="http://www.w3.org', "") and "https://" not in html


def test_the_snapshot_holds_the_newest_value_of_every_topic(served):
    served.hub.publish("state", {"state": "SPINUP"})
    served.hub.publish("state", {"state": "READY"})
    status, _, body = request(served, "GET", "/api/state")
    assert status == 200
    doc = json.loads(body)
    assert doc["state"] == {"state": "READY"} and doc["command"]["command"] == "rig spin -10"


def read_events(stream, until):
    """Server-sent events read from a stream until `until(events)` is true: [(name, data)]."""
    events, fields = [], {}
    while not until(events):
        line = stream.readline()
        if not line:
            raise AssertionError(f"the stream ended; events so far: {events}")
        line = line.decode().rstrip("\n")
        if line == "":
            if "event" in fields:
                events.append((fields["event"], json.loads(fields["data"])))
            fields = {}
        elif not line.startswith(":"):
            key, _, value = line.partition(": ")
            fields[key] = value
    return events


def open_stream(view):
    """GET /events; the reply with its headers read (its body is what the test reads, or not)."""
    connection = http.client.HTTPConnection(view.server.host, view.server.port, timeout=10)
    connection.request("GET", "/events")
    reply = connection.getresponse()
    assert reply.status == 200 and reply.getheader("content-type") == "text/event-stream"
    reply.connection = connection
    return reply


def test_a_client_that_stalls_gets_the_newest_values_not_a_backlog(served):
    sock = open_stream(served)
    try:
        read_events(sock, lambda events: any(name == "command" for name, _ in events))
        # the client reads nothing while a thousand samples are published, 20 MB in all: more
        # than the socket buffers hold, so what it is sent later is what the server chose
        for i in range(1000):
            served.hub.publish("tel", {"t": i, "filler": "x" * 20_000})
        served.hub.publish("state", {"state": "READY"})
        events = read_events(sock, lambda events: any(name == "state" for name, _ in events))
    finally:
        sock.connection.close()
    tel = [data["t"] for name, data in events if name == "tel"]
    assert tel[-1] == 999, "the newest sample must arrive"
    assert len(tel) < 1000, "a slow reader is sent the newest values, not every one it missed"


def test_publishing_does_not_wait_for_clients_that_never_read(served):
    """Forty connections that never read a byte while a megabyte of values is published: the
    publishing returns (it only stores and wakes), and a new client is served the newest value."""
    stalled = [open_stream(served) for _ in range(40)]
    try:
        payload = {"filler": "x" * 1000}
        for i in range(1000):
            served.hub.publish("tel", {**payload, "t": i})
        fresh = open_stream(served)
        events = read_events(fresh, lambda events: any(name == "tel" for name, _ in events))
        fresh.connection.close()
        assert [data["t"] for name, data in events if name == "tel"] == [999]
    finally:
        for sock in stalled:
            sock.connection.close()


def test_the_hub_keeps_one_value_per_topic_for_whoever_has_not_read_it():
    hub = Hub()
    for i in range(500):
        hub.publish("tel", {"t": i})
    hub.publish("shot", {"shot": 1})
    news = hub.newer_than({})
    assert [(topic, json.loads(text)) for topic, _, text in news] == [("tel", {"t": 499}), ("shot", {"shot": 1})]
    seen = {topic: seq for topic, seq, _ in news}
    assert hub.newer_than(seen) == []


def test_a_value_that_is_not_json_is_dropped_not_raised():
    hub = Hub()
    hub.publish("tel", {"a_hz": float("nan")})
    assert hub.snapshot() == {}


def test_view_without_its_libraries_says_how_to_install_them(xdg, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "starlette", None)  # as if the extra were not installed
    result = rig("--port", "loop://", "spin", "-10", "--view", "0")
    line = one_line_error(result, 2)
    assert "starlette" in line and "pip install 'spinrig[view]'" in line


@pytest.mark.parametrize(
    "value, says", [("localhost:http", "give PORT or HOST:PORT"), ("70000", "0..65535"), ("", "give PORT")]
)
def test_a_bad_view_address_is_one_line_and_exit_2(xdg, value, says):
    line = one_line_error(rig("--port", "loop://", "spin", "-10", "--view", value), 2)
    assert says in line


def test_a_port_in_use_is_one_line_naming_another(xdg):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        line = one_line_error(rig("--port", "loop://", "spin", "-10", "--view", f"127.0.0.1:{port}"), 2)
    assert f"127.0.0.1:{port}" in line and "choose another port" in line


def test_rig_view_of_a_session_that_is_not_there_is_one_line(xdg):
    rig("session", "import", "--essay", "essay")
    line = one_line_error(rig("view", "esay"), 2)
    assert "esay" in line


@pytest.mark.parametrize("path", ["/", "/events", "/ws"])
def test_a_websocket_upgrade_is_refused_with_404_and_the_connection_closed(served, path):
    """A browser's WebSocket handshake, byte for byte: a clean 404 naming the event stream, the
    connection closed by the server, and the server serving on as before."""
    with socket.create_connection((served.server.host, served.server.port), timeout=5) as sock:
        sock.sendall(
            f"GET {path} HTTP/1.1\r\nHost: view\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n".encode()
        )
        reply = b""
        while chunk := sock.recv(4096):  # the server closes: recv returns b"" (a timeout would raise)
            reply += chunk
    head, _, body = reply.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 404 "), reply
    assert b"connection: close" in head.lower()
    assert body == b"no WebSocket here: the page's updates are server-sent events at /events\n"
    assert request(served, "GET", "/")[0] == 200


RIG = Path(sys.executable).with_name("rig")
FIXTURES = Path(__file__).resolve().parents[1] / "experiment" / "fixtures"


class RigView:
    """`rig view ARGS --at 127.0.0.1:0` as its own process (`argv` may wrap it, e.g. in a namespace):
    the URL it printed, its /api/state, and Ctrl-C at the end."""

    def __init__(self, *args, argv=None):
        command = [str(RIG), "view", *map(str, args), "--at", "127.0.0.1:0"]
        self.proc = subprocess.Popen((argv or []) + command, stderr=subprocess.PIPE, text=True, start_new_session=True)
        line = self.proc.stderr.readline()
        assert line.startswith("live view: "), line + self.proc.stderr.read() if self.proc.poll() is not None else line
        self.url = line.split()[2]

    def state(self):
        import urllib.request

        return json.load(urllib.request.urlopen(self.url + "api/state", timeout=5))

    def session(self, wanted, timeout_s=10.0):
        """The page's campaign once `wanted(session)` holds."""
        deadline = time.monotonic() + timeout_s
        while True:
            session = self.state().get("session")
            if session is not None and wanted(session):
                return session
            assert time.monotonic() < deadline, f"the page never showed it; it shows {session}"
            time.sleep(0.1)

    def stop(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
        code = self.proc.wait(timeout=15)
        self.proc.stderr.close()
        return code


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def a_copied_log(path):
    """A shot log with a finished session, as a copy of one is: a single file (no WAL beside it)."""
    assert rig("session", "import", "--essay", "essay", "--db", path).exit_code == 0
    with sqlite3.connect(path) as db:
        db.execute("PRAGMA journal_mode=DELETE")
    return path


def test_rig_view_reads_a_read_only_copy_of_the_log_and_leaves_it_byte_for_byte(xdg, tmp_path):
    path = a_copied_log(tmp_path / "copy" / "shots.sqlite3")
    path.chmod(0o444)
    before = digest(path)
    view = RigView("essay", "--db", path)
    try:
        session = view.session(lambda s: s["measured"] == 27)
        assert len(session["rows"]) == 9 and len(session["shots"]) == 27
    finally:
        assert view.stop() == 0
    assert digest(path) == before, "the page only reads: not a byte of the log changes"
    assert sorted(p.name for p in path.parent.iterdir()) == ["shots.sqlite3"]


@pytest.mark.skipif(shutil.which("unshare") is None, reason="needs unshare(1)")
def test_rig_view_serves_a_log_on_a_read_only_mount(xdg, tmp_path):
    folder = tmp_path / "ro"
    path = a_copied_log(folder / "shots.sqlite3")
    with sqlite3.connect(path) as db:
        db.execute("PRAGMA journal_mode=WAL")  # the mode rig leaves a log in, with no -shm beside it
    before = digest(path)
    if subprocess.run(["unshare", "-rm", "true"], capture_output=True).returncode != 0:
        pytest.skip("no unprivileged mount namespaces here")
    # the mount is made in a namespace of its own, then `rig view` is exec'd there (the network is the test's)
    wrap = ["unshare", "-rm", "sh", "-ec", f'mount --bind -o ro "{folder}" "{folder}"; exec "$@"', "sh"]
    view = RigView("essay", "--db", path, argv=wrap)
    try:
        assert view.session(lambda s: s["measured"] == 27)["name"] == "essay"
    finally:
        assert view.stop() == 0
    assert digest(path) == before
    assert sorted(p.name for p in folder.iterdir()) == ["shots.sqlite3"]


def an_older_log(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = sqlite3.connect(path)
    raw.executescript((FIXTURES / "shotlog_v1.sql").read_text())
    raw.close()
    return path


def test_rig_view_reads_an_older_log_as_every_reader_does(xdg, tmp_path):
    """Writable: upgraded in place, as `session list` would; on a read-only mount: read from an
    upgraded copy in memory, the file left byte for byte."""
    writable = an_older_log(tmp_path / "rw" / "shots.sqlite3")
    view = RigView("court-march", "--db", writable)
    try:
        assert view.session(lambda s: s["name"] == "court-march")
    finally:
        assert view.stop() == 0
    with sqlite3.connect(writable) as db:
        assert db.execute("PRAGMA user_version").fetchone()[0] > 1
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-rm", "true"], capture_output=True).returncode:
        pytest.skip("no unprivileged mount namespaces here for the read-only half")
    folder = tmp_path / "ro"
    frozen = an_older_log(folder / "shots.sqlite3")
    before = digest(frozen)
    wrap = ["unshare", "-rm", "sh", "-ec", f'mount --bind -o ro "{folder}" "{folder}"; exec "$@"', "sh"]
    view = RigView("court-march", "--db", frozen, argv=wrap)
    try:
        assert view.session(lambda s: s["name"] == "court-march")
    finally:
        assert view.stop() == 0
    assert digest(frozen) == before and sorted(p.name for p in folder.iterdir()) == ["shots.sqlite3"]


@pytest.mark.emulator
def test_rig_view_follows_shots_that_another_process_logs(xdg, firmware_elf):
    """`rig view court` in one process, `rig session run court` on the emulated rig in another:
    each shot the second logs reaches the first's event stream within a second or two."""
    from pty_operator import PtyOperator
    from test_session_run import fire, results

    from spinrig.host.emulator.harness import default_binary

    if not default_binary().exists():
        pytest.fail(f"{default_binary()} is missing: run `make emulator`")
    assert rig("session", "new", "court", "--spins", "-10,10", "--trials", "2").exit_code == 0
    view = RigView("court")
    run = None
    try:
        host, port = view.url.split("//")[1].rstrip("/").split(":")
        connection = http.client.HTTPConnection(host, int(port), timeout=10)
        connection.request("GET", "/events")
        stream = connection.getresponse()

        def measured(n):
            events = read_events(stream, lambda ev: any(e == "session" and d["measured"] == n for e, d in ev))
            return next(d for e, d in reversed(events) if e == "session")

        assert measured(0)["planned"] == 4
        run = PtyOperator("--port", "emu://", "session", "run", "court")
        for n, distance in ((1, "3.52"), (2, "3.40")):
            fire(run)
            results(run, distance)
            logged_at = time.monotonic()
            session = measured(n)
            assert time.monotonic() - logged_at < 3.0, "the page follows the other process's log"
            assert session["last"]["distance_m"] == float(distance) and session["last"]["status"] == "ok"
        assert [d for _, d in session["shots"]] == [3.52, 3.40]
        connection.close()
    finally:
        if run is not None:
            run.close()
        assert view.stop() == 0


@pytest.mark.emulator
def test_the_rig_view_variable_starts_the_view_as_the_option_does(xdg, firmware_elf):
    """RIG_VIEW=127.0.0.1:0 and no --view: `rig monitor` serves the page and names its URL."""
    import urllib.request

    from pty_operator import PtyOperator

    op = PtyOperator("--port", "emu://", "monitor", env={"RIG_VIEW": "127.0.0.1:0"})
    try:
        url = op.expect(r"live view: (http://127\.0\.0\.1:\d+/)").group(1)
        deadline = time.monotonic() + 10
        while (state := json.load(urllib.request.urlopen(url + "api/state", timeout=5))).get("link") is None:
            assert time.monotonic() < deadline, state
            time.sleep(0.1)
        assert state["command"]["command"] == "rig monitor" and state["link"]["port"] == "emu://"
        op.send("\x03")
        assert op.wait() == 0
    finally:
        op.close()


def test_a_bad_rig_view_variable_is_one_line_and_exit_2(xdg, monkeypatch):
    monkeypatch.setenv("RIG_VIEW", "70000")
    line = one_line_error(rig("--port", "loop://", "spin", "-10"), 2)
    assert "70000" in line and "0..65535" in line


def test_a_missing_browser_fails_the_browser_tests_naming_make_setup(tmp_path, monkeypatch):
    from view_support import require_chromium

    monkeypatch.setenv("PATH", str(tmp_path))  # no chromium on PATH either
    with pytest.raises(pytest.fail.Exception) as failed:
        require_chromium(str(tmp_path / "chromium"))
    assert str(failed.value) == f"{tmp_path / 'chromium'} is missing: run `make setup` (it installs Debian's chromium)"


def test_missing_view_libraries_fail_the_view_tests_naming_make_setup(monkeypatch):
    from view_support import require_view_extra

    monkeypatch.setitem(sys.modules, "uvicorn", None)
    with pytest.raises(pytest.fail.Exception) as failed:
        require_view_extra()
    assert "uvicorn" in str(failed.value) and "make setup" in str(failed.value)
