"""The one safety rule in code: leaving a RigConnection that moved the motors sends STOP, however it ends."""

import os
import signal
import time

import pytest
from host_support import scripted_rig

import spinrig.host.base.errors as errors
import spinrig.host.cli.exitcodes as exitcodes
from spinrig.host.base.errors import NakError
from spinrig.host.device.connection import RigConnection


@pytest.fixture
def peer():
    device = scripted_rig()
    yield device
    device.close()


def test_normal_exit_after_spin_sends_stop(peer):
    with RigConnection(peer.path) as rig:
        rig.spin(10)
    assert peer.received()[-1].name == "STOP"


def test_exception_after_spin_sends_stop_and_propagates(peer):
    with pytest.raises(ZeroDivisionError):
        with RigConnection(peer.path) as rig:
            rig.spin(-10)
            1 / 0
    assert peer.received()[-1].name == "STOP"


def test_sigterm_unwinds_like_ctrl_c_and_sends_stop(peer):
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(errors.Terminated) as caught:
        with RigConnection(peer.path) as rig:
            rig.spin(5)
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # interrupted by the signal at once
    assert caught.value.signum == signal.SIGTERM
    assert peer.received()[-1].name == "STOP"
    assert signal.getsignal(signal.SIGTERM) is before, "the handler is put back afterwards"


def test_looking_without_moving_sends_no_stop(peer):
    with RigConnection(peer.path) as rig:
        rig.status()
    assert peer.received("STOP") == []


def test_a_refused_motion_request_still_owes_a_stop(peer):
    """Counted when sent: a lost or refused reply does not prove the motors did not start."""
    with RigConnection(peer.path) as rig:
        assert not hasattr(rig, "client"), "requests go through the connection, which settles STOP"
        with pytest.raises(NakError):
            rig.arm()  # the idle rig refuses: not READY
        assert rig.motion_commanded
    assert peer.received()[-1].name == "STOP"


def test_stop_is_not_owed_twice(peer):
    with RigConnection(peer.path) as rig:
        rig.spin(5)
        rig.stop()
    assert len(peer.received("STOP")) == 1


def _interrupted(peer, move):
    """Ctrl-C inside a RigConnection block after `move(rig)`; the message `rig` would print."""
    with pytest.raises(KeyboardInterrupt) as caught:
        with RigConnection(peer.path) as rig:
            move(rig)
            raise KeyboardInterrupt
    return exitcodes.describe(caught.value)


def test_ctrl_c_says_motors_stopped_only_when_a_stop_was_sent(peer):
    assert _interrupted(peer, lambda rig: rig.spin(5)) == ("interrupted: motors stopped", exitcodes.INTERRUPTED)
    assert peer.received()[-1].name == "STOP"
    assert _interrupted(peer, lambda rig: rig.status()) == ("interrupted", exitcodes.INTERRUPTED)
    # stopped by this process before the interrupt (as `rig tune` does in its cleanup): it says so
    stopped_first = _interrupted(peer, lambda rig: (rig.spin(5), rig.stop()))
    assert stopped_first == ("interrupted: motors stopped", exitcodes.INTERRUPTED)


def test_ctrl_c_when_stop_gets_no_reply_leaves_it_to_the_lease(peer):
    peer.handlers["STOP"] = lambda message: None
    message, code = _interrupted(peer, lambda rig: rig.spin(5))
    assert code == exitcodes.INTERRUPTED
    assert message == "interrupted: motors not confirmed stopped: the rig's lease stops them"
