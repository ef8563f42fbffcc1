"""The live view's publish/subscribe hub: the command publishes topics, each browser's stream reads the newest of each.

Every topic (state, telemetry, prediction, shot, session ...) keeps only its newest value with a
sequence number. A browser's stream remembers which sequence it sent last per topic, so what it
owes is at most one value per topic: a slow or stalled client is served the newest values when
it catches up (coalesced), never a growing backlog, and publishing costs the same whether one
browser watches or twenty. publish() takes a short lock and hands one wake-up to the server's
event loop: it never waits for a client, so the rig's reader thread and the shot log go on
untouched by whatever the browsers do.
"""

import asyncio
import collections
import json
import logging
import threading
import time

log = logging.getLogger(__name__)

TELEMETRY_HISTORY_S = 30.0  # what a browser that joins late gets for its rolling chart
TELEMETRY_HISTORY_MAX = 2000  # samples kept at most (20 Hz telemetry fills 30 s with 600)


class Hub:
    def __init__(self):
        self._lock = threading.Lock()
        self._topics = {}  # name -> (seq, JSON text)
        self._seq = 0
        self._loop = None
        self._changed = None  # asyncio.Event of the server's loop, replaced at every wake-up
        self._wake_pending = False
        self._history = collections.deque(maxlen=TELEMETRY_HISTORY_MAX)
        self.closed = False

    # -- the publishing side (any thread) ---------------------------------------------------
    def publish(self, topic, payload):
        """Make `payload` (JSON-able) the newest value of `topic` and wake the streams."""
        try:
            text = json.dumps(payload, separators=(",", ":"), allow_nan=False)
        except (TypeError, ValueError) as exc:  # a NaN or an odd value must not reach the command
            log.warning("live view: %s not published: %s", topic, exc)
            return
        with self._lock:
            self._seq += 1
            self._topics[topic] = (self._seq, text)
            loop, wake = self._loop, not self._wake_pending
            self._wake_pending = self._wake_pending or loop is not None
        if loop is not None and wake:
            try:
                loop.call_soon_threadsafe(self._wake)
            except RuntimeError:  # the server's loop has ended
                pass

    def publish_telemetry(self, sample):
        """A telemetry sample: the newest one as topic "tel", and kept for late joiners' charts."""
        now = time.monotonic()
        with self._lock:
            self._history.append((now, sample))
            while self._history and now - self._history[0][0] > TELEMETRY_HISTORY_S:
                self._history.popleft()
        self.publish("tel", sample)

    def history(self):
        with self._lock:
            return [sample for _, sample in self._history]

    def snapshot(self):
        """Every topic's newest value, decoded: what /api/state serves."""
        with self._lock:
            return {topic: json.loads(text) for topic, (_, text) in self._topics.items()}

    # -- the serving side (the server's event loop) -------------------------------------------
    def attach(self, loop):
        """Called in the server's loop once it runs: from then on publish() wakes it."""
        with self._lock:
            self._loop = loop
            self._changed = asyncio.Event()
            self._wake_pending = False

    def close(self):
        """Wake every stream so that it ends (the command is leaving)."""
        self.closed = True
        with self._lock:
            loop = self._loop
        if loop is not None:
            try:
                loop.call_soon_threadsafe(self._wake)
            except RuntimeError:
                pass

    def _wake(self):
        with self._lock:
            self._wake_pending = False
            changed, self._changed = self._changed, asyncio.Event()
        changed.set()

    def changed_event(self):
        """The event the next publish sets; take it BEFORE reading what is new, then wait on it."""
        with self._lock:
            return self._changed

    def newer_than(self, seen):
        """[(topic, seq, text)] of the topics whose newest value `seen` (topic -> seq) lacks, oldest first."""
        with self._lock:
            news = [(t, seq, text) for t, (seq, text) in self._topics.items() if seen.get(t, 0) < seq]
        return sorted(news, key=lambda item: item[1])  # in the order they were published
