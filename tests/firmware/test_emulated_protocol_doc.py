"""What PROTOCOL.md says the device does where a client could guess wrong, checked on the real
firmware in the emulated rig: CLEAR with nothing latched, the config key set and list, when
config may change, the reply cache and the lease, event numbering, the manual-valve window."""

import time

import pytest

from spinrig import protocol as P
from spinrig.host.device.client import Client, NakError
from spinrig.host.device.tap import PortTap

pytestmark = pytest.mark.emulator

MANUAL_VALVE_WINDOW_S = P.MANUAL_FIRE_MS / 1000  # the spec's constant (PROTOCOL.md, "Values a client meets")


def frame(seq: int, name: str, *values: int) -> bytes:
    """A frame spelt by hand (the codec would refuse the values the device is asked to refuse)."""
    body = ",".join([str(seq), name, *map(str, values)])
    return b"$%s*%04X\n" % (body.encode(), P.crc16(body.encode()))


def exchange(port, data: bytes, seq: int, wait_s: float = 1.0) -> P.Message | None:
    """Write data, return the first reply with that seq (raw port, no client threads)."""
    decoder = P.FrameDecoder()
    port.reset_input_buffer()
    port.write(data)
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        for message in decoder.feed(port.read(256)):
            if message.kind in ("ack", "nak") and message.seq == seq:
                return message
    return None


def code(message: P.Message | None) -> str:
    assert message is not None, "no reply"
    return "ACK" if message.kind == "ack" else message.error.name


def test_clear_with_nothing_latched_changes_nothing(rig):
    rig.client.spin(6.0)
    cleared = rig.client.clear()
    assert (cleared.was, cleared.faults) == ("IDLE", [])
    status = rig.client.status()
    assert status.state in ("SPINUP", "READY") and status.target_hz == 6.0
    assert all(rig.motor(m)["duty"] != 0 for m in ("a", "b")), "CLEAR stopped nothing"


def test_valve_pin_takes_exactly_the_values_of_the_spec(rig):
    key = P.config_key("valve_pin")
    with rig.raw_port() as port:
        answers = {pin: code(exchange(port, frame(100 + pin, "CFG_SET", key.id, pin), 100 + pin)) for pin in range(20)}
        exchange(port, frame(120, "CFG_SET", key.id, 0), 120)
    assert {pin for pin, answer in answers.items() if answer == "ACK"} == set(key.values)
    assert {answers[pin] for pin in range(20) if pin not in key.values} == {"OUT_OF_RANGE"}
    assert answers[1] == answers[9] == answers[13] == "OUT_OF_RANGE"


def test_tel_ms_and_tel_rate_take_0_or_the_floor_up_as_the_spec_says(rig):
    key = P.config_key("tel_ms")
    tries = (0, 1, 5, key.min_nonzero - 1, key.min_nonzero, key.max, key.max + 1)
    with rig.raw_port() as port:
        by_cfg_set = {v: code(exchange(port, frame(60 + i, "CFG_SET", key.id, v), 60 + i)) for i, v in enumerate(tries)}
        by_tel_rate = {v: code(exchange(port, frame(80 + i, "TEL_RATE", v), 80 + i)) for i, v in enumerate(tries)}
        exchange(port, frame(99, "CFG_SET", key.id, key.default), 99)
    expected = {v: "ACK" if key.allows(v) else "OUT_OF_RANGE" for v in tries}
    assert by_cfg_set == by_tel_rate == expected
    assert [v for v, answer in expected.items() if answer == "ACK"] == [0, 20, 5000]


def test_caps_and_flags_follow_a_config_change_at_once(rig):
    rig.client.config_set("valve_pin", 8)
    assert "VALVE" in rig.client.status().flags and "VALVE" in rig.client.hello().caps
    rig.client.config_set("enc_ppr", 0)
    status, hello = rig.client.status(), rig.client.hello()
    assert "OPEN_LOOP" in status.flags and "ENCODERS" not in status.flags and "ENCODERS" not in hello.caps


def test_cfg_list_index_runs_to_count_minus_one(rig):
    count = rig.client.request("CFG_LIST", index=0)["count"]
    assert count == len(P.CONFIG)
    assert rig.client.request("CFG_LIST", index=count - 1)["key"] == list(P.CONFIG.values())[-1].id
    with pytest.raises(NakError) as refused:
        rig.client.request("CFG_LIST", index=count)
    assert refused.value.name == "OUT_OF_RANGE"


def test_config_is_refused_while_moving_is_set_and_taken_once_it_clears(rig):
    rig.client.config_set("slew_pm_s", 1000)  # a ramp-down of about half a second
    assert rig.spin_ready(8.0) is not None
    rig.client.stop()
    status = rig.client.status()
    assert status.state == "IDLE" and "MOVING" in status.flags and status.duty_pm != (0, 0)
    with pytest.raises(NakError) as refused:
        rig.client.request("CFG_SET", key=P.config_key("kp").id, value=90)
    assert refused.value.name == "WRONG_STATE"
    assert rig.client.config_set("kp", 90) == 90  # waits for MOVING to clear
    status = rig.client.status()
    assert "MOVING" not in status.flags and status.duty_pm == (0, 0)


def test_a_retransmit_within_the_lease_is_answered_from_memory_and_after_it_run_again(rig):
    lease_s = P.config_key("lease_ms").default / 1000
    counters = frame(77, "COUNTERS")
    with rig.raw_port() as port:
        first = exchange(port, counters, 77)
        again = exchange(port, counters, 77)
        rig.emu.wait_sim(lease_s + 0.3)  # silence: the lease runs while idle too
        after = exchange(port, counters, 77)
    assert again.fields == first.fields, "a retransmit within the lease is not run again"
    assert after.fields["frames_ok"] == first.fields["frames_ok"] + 2, "run again: it counts itself"


def test_frames_ok_counts_retransmits_and_the_counters_request_itself(rig):
    with rig.raw_port() as port:
        before = exchange(port, frame(30, "COUNTERS"), 30)["frames_ok"]
        status = frame(31, "STATUS")
        exchange(port, status, 31)
        exchange(port, status, 31)  # answered from memory, still an accepted frame
        after = exchange(port, frame(32, "COUNTERS"), 32)["frames_ok"]
    assert after == before + 3


def test_boot_is_event_0_and_every_event_shares_one_counter(rig):
    rig.drain()
    rig.emu.reset()
    rig.emu.wait_sim(0.6)
    events = [m for m in rig.drain() if m.kind == "event"]
    names = [m.name for m in events]
    assert "BOOT" in names
    after_boot = events[names.index("BOOT") :]
    assert {"BOOT", "STATE", "TEL"} <= {m.name for m in after_boot}
    assert [m.seq for m in after_boot] == list(range(len(after_boot)))


def test_fire_without_a_valve_holds_the_operators_window_then_is_ready_again(rig):
    assert rig.spin_ready(6.0) is not None
    rig.client.arm()
    rig.drain()
    shot = rig.client.fire()
    fired = rig.now()
    assert shot.valve_s == 0
    ready = rig.wait_state("READY", MANUAL_VALVE_WINDOW_S + 1.0)
    assert ready is not None and ready["prev"] == P.STATES.value("FIRE")
    assert MANUAL_VALVE_WINDOW_S - 0.05 <= rig.now() - fired <= MANUAL_VALVE_WINDOW_S + 0.15


def test_the_client_drops_the_second_ack_of_a_request_cut_short_by_a_fragment(rig):
    """`$N,PI` then the whole `$N,PING`: NAK BAD_FRAME for N, the ACK, and after the client's
    resend a second ACK for N, which it must not take as the reply to anything else."""
    with rig.raw_port() as port:
        tap = PortTap(port)
        written = []
        tap.add_listener(lambda direction, line: written.append(line) if direction == ">" else None)
        with Client(tap) as client:
            client.connect()
            for _ in range(5):
                seq = (client._seq + 1) % (P.SEQ_MAX + 1)  # the seq of the next request
                before, sent = client.stale_replies, len(written)
                port.write(b"$%d,PI" % seq)
                reply = client.request("PING")
                assert (reply.kind, reply.seq, reply.request) == ("ack", seq, "PING")
                status = client.request("STATUS")
                assert status.request == "STATUS" and status.seq == (seq + 1) % (P.SEQ_MAX + 1)
                pings = sum(1 for line in written[sent:] if line.startswith(f"${seq},PING"))
                time.sleep(0.05)
                assert client.stale_replies - before == pings - 1
