"""The device's events as the commands consume them: a queue fed by the client, with waiting helpers."""

import collections
import queue
import time

from spinrig.host.device.replies import Status
from spinrig.protocol import reason_name


class EventFeed:
    """The events as `rig spin`, campaigns and the monitor consume them.

    Every event taken from the queue is also kept in `recent` (until the next drain()), so a
    SHOT consumed while the console redraws is still found by the shot that waits for it.
    """

    def __init__(self, client):
        self._client = client  # re-reads STATUS after a STATE or FAULT event
        self.queue = client.event_queue()
        self.recent = collections.deque(maxlen=256)
        self.last_reason = None

    def drain(self):
        """Forget everything that arrived so far."""
        self.recent.clear()
        while True:
            try:
                self.queue.get_nowait()
            except queue.Empty:
                return

    def get(self, timeout):
        try:
            message = self.queue.get(timeout=max(0.0, timeout))
        except queue.Empty:
            return None
        if message.name == "STATE":
            self.last_reason = reason_name(message["reason"])
        self.recent.append(message)
        return message

    def next_reading(self, current, timeout):
        """The newest TEL (or a STATUS read after a STATE/FAULT event); `current` if none came.

        Takes every event already queued, then waits up to `timeout` s for one more.
        """
        deadline = time.monotonic() + timeout
        latest, changed = current, False
        while True:
            message = self.get(deadline - time.monotonic())
            if message is None:
                break
            if message.name == "TEL":
                latest = Status.from_fields(message.fields)
            elif message.name in ("STATE", "FAULT"):
                changed = True
            if self.queue.empty() and time.monotonic() >= deadline:
                break
        if changed:
            return self._client.status()
        return latest

    def wait_for(self, name, timeout, where=None):
        """The event called `name` (matching `where`) seen since drain() or arriving within `timeout` s."""

        def matches(message):
            return message.name == name and (where is None or where(message))

        for message in list(self.recent):
            if matches(message):
                return message
        deadline = time.monotonic() + timeout
        while (remaining := deadline - time.monotonic()) > 0:
            message = self.get(remaining)
            if message is not None and matches(message):
                return message
        return None
