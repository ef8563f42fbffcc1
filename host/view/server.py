"""The live view's web server: Starlette on uvicorn in a background thread; GET only, the page, its two assets, a JSON snapshot and a server-sent event stream.

Read-only by construction: there is no route that takes input, every method but GET is refused
with 405 before any route is looked at, every other path is 404, and so is a request to upgrade
the connection to a WebSocket (or any other protocol). The page's assets ship in
the package (no CDN), and its Content-Security-Policy lets it talk to this server alone.
"""

import asyncio
import json
import os
import socket
import threading
from importlib import resources

from spinrig.host.base.errors import BadInput

SEND_TIMEOUT_S = 10.0  # a stream whose client takes longer than this to accept one event is closed
KEEPALIVE_S = 15.0  # an SSE comment this often keeps proxies and the browser's idle timers happy
MAX_STREAMS = 200  # more open event streams than this get 503 (a class needs 20 or so)
ASSETS = {"/": ("index.html", "text/html; charset=utf-8"), "/view.css": ("view.css", "text/css; charset=utf-8")}
ASSETS["/view.js"] = ("view.js", "text/javascript; charset=utf-8")
SECURITY_HEADERS = [
    (b"content-security-policy", b"default-src 'self'; img-src 'self' data:; object-src 'none'; base-uri 'none'"),
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),
    (b"cache-control", b"no-store"),
]


def parse_address(text, default_host="127.0.0.1"):
    """`[HOST:]PORT` -> (host, port); ValueError naming what is wrong. PORT 0 = any free port."""
    text = str(text).strip()
    host, _, port_text = text.rpartition(":")
    host = host.strip("[]") or default_host
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"{text!r}: give PORT or HOST:PORT, e.g. 8080 or 0.0.0.0:8080") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"{text!r}: the port must be 0..65535")
    return host, port


def _asset(name):
    return resources.files("spinrig.host.view").joinpath("static", name).read_bytes()


class ViewApp:
    """The ASGI application (Starlette's Response classes for the replies, routing by hand:
    five fixed paths need no router, and no path parameter can ever reach the file system)."""

    def __init__(self, hub):
        self.hub = hub
        self.assets = {path: (_asset(name), kind) for path, (name, kind) in ASSETS.items()}
        self.streams = 0

    async def __call__(self, scope, receive, send):
        from starlette.responses import JSONResponse, PlainTextResponse, Response

        if scope["type"] == "lifespan":
            return
        if scope["type"] != "http":  # no other kind comes: the server is started without WebSocket support
            return
        path = scope["path"]
        upgrade = dict(scope["headers"]).get(b"upgrade")
        if scope["method"] != "GET":
            reply = PlainTextResponse("read-only: only GET\n", status_code=405, headers={"Allow": "GET"})
        elif upgrade is not None:  # a WebSocket (or any other protocol): only GET and server-sent events here
            reply = PlainTextResponse(
                "no WebSocket here: the page's updates are server-sent events at /events\n",
                status_code=404,
                headers={"Connection": "close"},
            )
        elif path in self.assets:
            body, kind = self.assets[path]
            reply = Response(body, media_type=kind)
        elif path == "/api/state":
            reply = JSONResponse({**self.hub.snapshot(), "viewers": self.streams})
        elif path == "/events":
            await self.event_stream(receive, send)
            return
        else:
            reply = PlainTextResponse("not found\n", status_code=404)
        reply.raw_headers.extend(SECURITY_HEADERS)
        await reply(scope, receive, send)

    async def event_stream(self, receive, send):
        """Server-sent events: every topic's newest value now, then each newer one as it comes."""
        if self.streams >= MAX_STREAMS:
            await send({"type": "http.response.start", "status": 503, "headers": SECURITY_HEADERS})
            await send({"type": "http.response.body", "body": b"too many viewers\n"})
            return
        self.streams += 1
        gone = asyncio.Event()
        watcher = asyncio.create_task(self._end_on_disconnect(receive, asyncio.current_task(), gone))
        try:
            headers = [(b"content-type", b"text/event-stream"), *SECURITY_HEADERS]
            await asyncio.wait_for(
                send({"type": "http.response.start", "status": 200, "headers": headers}), SEND_TIMEOUT_S
            )
            history = json.dumps(self.hub.history(), separators=(",", ":"))
            await self._send(send, f"event: history\ndata: {history}\n\n")
            seen = {}
            while not self.hub.closed and not gone.is_set():
                changed = self.hub.changed_event()
                news = self.hub.newer_than(seen)
                if not news:
                    try:
                        await asyncio.wait_for(changed.wait(), KEEPALIVE_S)
                    except asyncio.TimeoutError:
                        await self._send(send, ": still here\n\n")
                    continue
                chunk = "".join(f"event: {topic}\ndata: {text}\n\n" for topic, _, text in news)
                await self._send(send, chunk)
                seen.update((topic, seq) for topic, seq, _ in news)
            await self._send(send, "", more=False)  # the command is leaving: end the response properly
        except (asyncio.TimeoutError, asyncio.CancelledError, OSError):
            pass  # a stalled or vanished client: drop it, the others go on
        finally:
            watcher.cancel()
            self.streams -= 1

    @staticmethod
    async def _end_on_disconnect(receive, stream, gone):
        """A browser that closed its tab or died: end its stream (the server would otherwise
        keep writing into a closed connection, which it silently discards). Both the flag and
        the cancel: Python 3.11's wait_for can swallow a cancel that meets a finishing send."""
        while (await receive())["type"] != "http.disconnect":
            pass
        gone.set()
        stream.cancel()

    @staticmethod
    async def _send(send, text, more=True):
        await asyncio.wait_for(
            send({"type": "http.response.body", "body": text.encode(), "more_body": more}), SEND_TIMEOUT_S
        )


class ViewServer:
    """The server in a daemon thread of the command's own process; start() binds (BadInput if it
    cannot), stop() ends it. `url` is what to open in a browser."""

    def __init__(self, hub, host="127.0.0.1", port=8080):
        self.hub, self.host, self.port = hub, host, port
        self.thread = None
        self.server = None
        self.url = None

    def start(self):
        import logging

        import uvicorn

        # the server's own log lines (a dropped connection ...) are not the operator's business
        logging.getLogger("uvicorn").addHandler(logging.NullHandler())
        logging.getLogger("uvicorn").propagate = False

        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        if os.name != "nt":  # on Windows it would let two servers share the port
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((self.host, self.port))
        except OSError as exc:
            sock.close()
            raise BadInput(
                f"--view {self.host}:{self.port}: cannot listen there ({exc.strerror or exc}): "
                "choose another port, e.g. --view 8081"
            ) from None
        sock.listen(64)
        self.port = sock.getsockname()[1]
        shown = f"[{self.host}]" if family == socket.AF_INET6 else self.host
        self.url = f"http://{shown}:{self.port}/"
        app = ViewApp(self.hub)
        hub = self.hub

        async def attach_then_serve():
            hub.attach(asyncio.get_running_loop())
            await self.server.serve(sockets=[sock])

        # ws="none": an upgrade request reaches the app as the plain GET it is (and is refused there),
        # whichever WebSocket library happens to be installed
        config = uvicorn.Config(
            app,
            log_config=None,
            log_level="warning",
            access_log=False,
            lifespan="off",
            ws="none",
            timeout_graceful_shutdown=1,
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(
            target=lambda: asyncio.run(attach_then_serve()), name="spinrig-view-server", daemon=True
        )
        self.thread.start()
        return self

    def stop(self):
        if self.server is None:
            return
        self.hub.close()
        self.server.should_exit = True
        self.thread.join(timeout=3)
