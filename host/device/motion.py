"""The one owner of STOP-on-exit: knows whether the motors may be running and stops them on the way out.

The client counts every SPIN, MOTOR, ARM or FIRE as it is sent (a lost ACK may still have
started the motors) and every acknowledged STOP. Whoever holds the rig — RigConnection for
the commands, `motion_guard()` for a script on a bare Client — calls release() on every way
out: STOP when motion is owed and the link still works, else the firmware's lease stops them.
"""

import contextlib
import logging
import threading

from spinrig.host.base.errors import MOTORS_LEASE, MOTORS_STOPPED

log = logging.getLogger(__name__)

MOTION_REQUESTS = frozenset({"SPIN", "MOTOR", "ARM", "FIRE"})
STOP_TIMEOUT_S = 0.5


class MotionTracker:
    """Whether a STOP is owed: set by a motion request sent, cleared by a STOP acknowledged."""

    def __init__(self):
        self._lock = threading.Lock()
        self.owed = False
        self.stopped = False  # a STOP of ours ended motion we had commanded

    def sent(self, request: str):
        if request in MOTION_REQUESTS:
            with self._lock:
                self.owed = True

    def acknowledged(self, request: str):
        if request == "STOP":
            with self._lock:
                self.stopped = self.stopped or self.owed
                self.owed = False

    def release(self, client, timeout=STOP_TIMEOUT_S):
        """STOP if motion is owed; what became of the motors: MOTORS_STOPPED (STOP acknowledged),
        MOTORS_LEASE (they may run until the firmware's lease stops them), None (nothing moved).
        Motion this process stopped itself before counts as MOTORS_STOPPED (an interrupt after
        `rig tune`'s own STOP says so)."""
        if not self.owed:
            return MOTORS_STOPPED if self.stopped else None
        if client.link_error is not None:
            return MOTORS_LEASE
        try:
            client.stop(timeout=timeout)
        except Exception as exc:  # the firmware's lease stops the motors when the link is gone
            log.warning("STOP on the way out failed: %s", exc)
            return MOTORS_LEASE
        return MOTORS_STOPPED


@contextlib.contextmanager
def motion_guard(client, timeout=STOP_TIMEOUT_S):
    """`with motion_guard(client): client.spin(-10)`: STOP on every exit if the block left the motors moving."""
    try:
        yield client
    finally:
        client.motion.release(client, timeout)
