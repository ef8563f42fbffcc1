"""`--view` and `rig view` as one context manager: the hub, its web server and, for a session, the shot-log watcher."""

from spinrig.host.base.errors import BadInput
from spinrig.host.view.hub import Hub

EXTRA_HINT = "pip install 'spinrig[view]' (in a checkout: make setup)"


def require_extra():
    """BadInput (exit 2) naming the install command when the view's libraries are missing."""
    missing = []
    for name in ("starlette", "uvicorn"):
        try:
            __import__(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise BadInput(f"the live view needs {' and '.join(missing)}: {EXTRA_HINT}")


class LiveView:
    """Serves the page at `address` ((host, port)) while the `with` block runs.

    describe: the command as the page's heading names it. session: (db_path, name, sim_options,
    model_label) to show a campaign from the shot log. live=False: no rig (`rig view NAME`), so
    there is no observer to feed. predicts=False: the command makes no predictions (monitor). `observer` is what a command hands its rig connection.
    """

    def __init__(self, address, describe, session=None, live=True, predicts=True):
        self.address, self.describe, self.session, self.live = address, describe, session, live
        self.predicts = predicts
        self.hub = Hub()
        self.server = self.watcher = self.observer = None

    @property
    def url(self):
        return self.server.url if self.server else None

    def __enter__(self):
        require_extra()
        from spinrig.host.view.feed import ViewFeed
        from spinrig.host.view.server import ViewServer
        from spinrig.host.view.session_watch import SessionWatcher

        self.server = ViewServer(self.hub, *self.address).start()
        # the command first: a page that reconnects to a new command starts afresh from it
        if self.live:
            self.observer = ViewFeed(self.hub, self.describe, predicts=self.predicts)
        else:
            self.hub.publish("command", {"command": self.describe, "live": False, "predicts": False})
        if self.session is not None:
            self.watcher = SessionWatcher(self.hub, *self.session).start()
            if self.observer is not None:
                self.observer.session_watcher = self.watcher
        return self

    def __exit__(self, *exc):
        if self.watcher is not None:
            self.watcher.stop()
        if self.server is not None:
            self.server.stop()
        return False
