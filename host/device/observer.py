"""What a running command reports as it goes (device events, predictions, logged shots), for watchers such as the live view."""


class RigObserver:
    """The observer interface the drivers call; every method does nothing here.

    Calls come from the command's own thread, except `device_event`, which runs in the client's
    reader thread for every event the rig sends: an implementation must return at once (queue
    or coalesce, never wait), or it would hold up the link.
    """

    def connected(self, hello, url):
        """The rig answered HELLO on `url`."""

    def device_event(self, message):
        """One event from the rig (TEL, STATE, FAULT, SHOT, BOOT ...), as the client decoded it."""

    def prediction(self, which, forecast):
        """A prediction was made: which = "set" (before spin-up) or "measured" (at READY)."""

    def shot(self, shot):
        """A shot was fired (spinning.Shot, with the host's view of the moment)."""

    def session_changed(self):
        """The shot log of the running session has a new commit (a firing, a result, a skip)."""


NO_OBSERVER = RigObserver()
