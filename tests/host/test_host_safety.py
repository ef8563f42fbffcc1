"""The one safety rule in code: leaving a RigConnection that moved the motors sends STOP, however it ends."""
import os
import signal
import time

import pytest

from spinrig.host import errors
from spinrig.host.connection import RigConnection

from host_support import ScriptedRig


@pytest.fixture
def peer():
    device = ScriptedRig()
    yield device
    device.close()


def test_normal_exit_after_spin_sends_stop(peer):
    with RigConnection(peer.port) as rig:
        rig.spin(10)
    assert peer.received[-1] == "STOP"


def test_exception_after_spin_sends_stop_and_propagates(peer):
    with pytest.raises(ZeroDivisionError):
        with RigConnection(peer.port) as rig:
            rig.spin(-10)
            1 / 0
    assert peer.received[-1] == "STOP"


def test_sigterm_unwinds_like_ctrl_c_and_sends_stop(peer):
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(errors.Terminated) as caught:
        with RigConnection(peer.port) as rig:
            rig.spin(5)
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)                        # interrupted by the signal at once
    assert caught.value.signum == signal.SIGTERM
    assert peer.received[-1] == "STOP"
    assert signal.getsignal(signal.SIGTERM) is before, "the handler is put back afterwards"


def test_looking_without_moving_sends_no_stop(peer):
    with RigConnection(peer.port) as rig:
        rig.client.status()
    assert "STOP" not in peer.received


def test_stop_is_not_owed_twice(peer):
    with RigConnection(peer.port) as rig:
        rig.spin(5)
        rig.stop()
    assert peer.received.count("STOP") == 1
