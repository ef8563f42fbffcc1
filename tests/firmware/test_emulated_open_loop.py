"""Open loop (no encoders fitted, enc_ppr = 0) on the real firmware in the emulated rig."""

import pytest

from spinrig import protocol as P

pytestmark = pytest.mark.emulator


@pytest.fixture(scope="module")
def open_loop(emulated):
    rig = emulated(ppr=0)
    rig.client.config_set("enc_ppr", 0)
    rig.client.config_set("settle_ms", 1500)
    return rig


@pytest.mark.parametrize("hz", [4.0, -4.0, 10.0, -10.0, 16.0, -16.0])
def test_spin_up_without_encoders_is_ready_unverified_after_settle_ms(open_loop, hz):
    rig = open_loop
    start = rig.now()
    ready = rig.spin_ready(hz)
    assert ready is not None
    assert ready["reason"] == P.REASONS.value("SETTLED")
    assert rig.now() - start >= 1.5
    status = rig.client.status()
    assert "OPEN_LOOP" in status.flags and "ENCODERS" not in status.flags
    assert status.measured_hz[0] == pytest.approx(hz, rel=0.01)  # the feed-forward model's estimate
    motors = rig.emu.status()["motors"]
    # Unverified indeed: the default feed-forward fits motor A; B is 3 % weaker.
    assert motors["a"]["spin_hz"] == pytest.approx(hz, rel=0.02, abs=0.1)
    assert motors["b"]["spin_hz"] == pytest.approx(hz, rel=0.06, abs=0.1)
