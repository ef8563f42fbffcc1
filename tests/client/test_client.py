"""The device client against a scripted device on a real pty: replies, retransmits, NAKs, events,
keepalive, connect through the auto-reset, version checks, sessions that stop the motors."""

import dataclasses
import threading
import time
import warnings

import pytest
from client_support import IDLE, ScriptedDevice, wait_until

import spinrig.host.device.client as C
import spinrig.protocol as P
from spinrig.host.device.motion import motion_guard


def test_request_returns_the_ack(device, open_client):
    client = open_client(device)
    reply = client.request("PING")
    assert reply.kind == "ack" and reply.request == "PING" and reply["uptime_ms"] == 12345
    assert device.received("PING")[0].seq == reply.seq


def test_timeout_after_resending_the_same_frame(device, open_client):
    device.handlers["PING"] = lambda m: None  # a device that never answers
    client = open_client(device, timeout=0.1, retries=2)
    with pytest.raises(C.DeviceTimeout, match=r"no reply to PING #\d+ after 3 tries"):
        client.request("PING")
    assert wait_until(lambda: len(device.frames) == 3)
    raws = {raw for _, raw, _ in device.frames}
    assert len(raws) == 1  # same seq, same bytes, three times


def test_a_dropped_frame_is_retransmitted_with_the_same_seq(device, open_client):
    device.drop_frames["SPIN"] = 1
    client = open_client(device, timeout=0.15, retries=3)
    assert client.spin(-10.5).target_hz == -10.5
    first, second = device.frames
    assert first[1] == second[1] and first[2].seq == second[2].seq and first[2]["spin_mhz"] == -10500
    assert device.executed == ["SPIN"]


def test_a_lost_reply_is_resent_from_the_devices_cache_without_executing_twice(device, open_client):
    device.lose_replies["SPIN"] = 1
    client = open_client(device, timeout=0.15, retries=3)
    assert client.spin(4).target_hz == 4.0
    assert device.executed.count("SPIN") == 1 and len(device.received("SPIN")) == 2


def test_nak_becomes_a_nak_error_named_from_the_spec(device, open_client):
    device.handlers["FIRE"] = lambda m: P.nak("FIRE", m.seq, "NOT_ARMED")
    client = open_client(device)
    with pytest.raises(C.NakError) as err:
        client.fire()
    exc = err.value
    assert isinstance(exc, C.DeviceError)
    assert (exc.name, exc.code, exc.request) == ("NOT_ARMED", P.error_by_name("NOT_ARMED").code, "FIRE")
    assert exc.description == P.error_by_name("NOT_ARMED").doc
    assert str(exc) == f"FIRE refused: NOT_ARMED (7): {exc.description}" and "\n" not in str(exc)
    assert len(device.received("FIRE")) == 1  # a final NAK is not retried


def test_nak_bad_crc_is_resent_then_acked(device, open_client):
    naks = []

    def first_bad_crc(m):
        if not naks:
            naks.append(m)
            return P.nak(None, m.seq, "BAD_CRC")  # as the device answers a corrupted frame
        return P.ack("STOP", m.seq, state=1)

    device.handlers["STOP"] = first_bad_crc
    client = open_client(device, timeout=0.3)
    assert client.stop() == "IDLE"
    assert len(device.received("STOP")) == 2 and len({raw for _, raw, _ in device.frames}) == 1


def test_a_nak_without_request_is_resent_and_a_late_second_ack_is_dropped_and_counted(device, open_client):
    """As PROTOCOL.md's example: `$N,NAK,?,3` (the line's request could not be read), the client
    resends, the ACK comes, and a second ACK for N arrives after the client has moved on."""
    tries = []

    def bad_frame_then_ack(m):
        tries.append(m)
        if len(tries) == 1:
            return P.nak(None, m.seq, "BAD_FRAME")
        late = P.ack("STOP", m.seq, state=IDLE)
        threading.Timer(0.1, device.send, (late,)).start()  # the answer to the first copy, late
        return P.ack("STOP", m.seq, state=IDLE)

    device.handlers["STOP"] = bad_frame_then_ack
    client = open_client(device, timeout=0.5)
    assert P.encode(P.nak(None, 9, "BAD_FRAME")).startswith(b"$9,NAK,?,3*")
    assert client.stop() == "IDLE"
    assert len(tries) == 2 and tries[0].seq == tries[1].seq and tries[0] == tries[1]
    assert wait_until(lambda: client.stale_replies == 1)
    assert client.request("PING")["uptime_ms"] == 12345  # the late ACK was not taken for anything
    assert client.stale_replies == 1


def test_tel_rate_below_the_floor_is_refused_before_anything_is_sent(device, open_client):
    client = open_client(device)
    with pytest.raises(P.ProtocolError, match=r"period_ms=5 is not allowed: tel_ms is 0 or 20..5000 ms"):
        client.tel_rate(0.005)
    assert device.received("TEL_RATE") == []


def test_events_reach_subscribers_queues_and_the_latest_slot(device, open_client):
    client = open_client(device)
    seen = []
    client.subscribe(seen.append)
    q = client.event_queue()
    tel = device.event(
        "TEL",
        state=3,
        flags=4,
        faults=0,
        spin_mhz=-10000,
        meas_a_mhz=-9990,
        meas_b_mhz=-10010,
        duty_a_pm=-420,
        duty_b_pm=410,
    )
    state = device.event("STATE", state=3, prev=2, reason=P.REASONS.value("IN_TOLERANCE"))
    device.send(b"noise\r\n", tel, b"$9,TEL,1*0000\n", state)
    assert wait_until(lambda: len(seen) == 2)
    assert [m.name for m in seen] == ["TEL", "STATE"] and q.get(timeout=1).name == "TEL"
    status = client.latest_status
    assert status.state == "READY" and status.target_hz == -10.0 and status.measured_hz == (-9.99, -10.01)
    assert client.latest("STATE")["reason"] == P.REASONS.value("IN_TOLERANCE")
    assert client.decoder.crc_errors == 1 and client.decoder.junk_bytes == 5


def test_wait_event_and_a_failing_subscriber_do_not_stop_the_link(device, open_client):
    client = open_client(device)
    client.subscribe(lambda m: 1 / 0)
    threading.Timer(
        0.1, lambda: device.send(device.event("SHOT", shot=3, spin_mhz=0, meas_a_mhz=0, meas_b_mhz=0, valve_ms=0))
    ).start()
    shot = client.wait_event("SHOT", timeout=3, where=lambda m: m["shot"] == 3)
    assert shot is not None and shot["valve_ms"] == 0
    assert client.request("PING")["uptime_ms"] == 12345


def test_keepalive_pings_well_within_the_lease_and_stops_on_request(device, open_client):
    device.config[P.config_key("lease_ms").id] = 500
    client = open_client(device)
    period = client.start_keepalive()
    assert period == pytest.approx(0.15)
    assert wait_until(lambda: len(device.received("PING")) >= 6, timeout=5)
    times = [t for t, _, m in device.frames]
    assert max(b - a for a, b in zip(times, times[1:])) < 0.5  # the device's lease never runs out
    client.stop_keepalive()
    count = len(device.frames)
    time.sleep(0.5)
    assert len(device.frames) == count


def test_keepalive_pings_with_the_connections_token_however_busy_the_link_is(device, open_client):
    device.config[P.config_key("lease_ms").id] = 500
    client = open_client(device)
    client.start_keepalive()
    client.spin(3.0)
    end = time.monotonic() + 1.0
    while time.monotonic() < end:  # STATUS renews nothing: the keepalive must ping all the same
        client.status()
    client.stop_keepalive()
    pings = [(t, m) for t, _, m in device.frames if m.name == "PING"]
    assert len(pings) >= 5
    assert {m["lease"] for _, m in pings} == {device.received("SPIN")[0]["lease"]} == {client.lease_token}
    renewals = [t for t, _, m in device.frames if m.name in ("SPIN", "PING")]
    assert max(b - a for a, b in zip(renewals, renewals[1:])) < 0.5


def test_each_connection_picks_its_own_lease_token(device, open_client):
    tokens = {open_client(device).lease_token for _ in range(8)}
    assert len(tokens) > 1 and all(1 <= t <= 65535 for t in tokens)


def test_keepalive_defaults_to_1000_ms_when_lease_ms_cannot_be_read(device, open_client):
    device.handlers["CFG_GET"] = lambda m: P.nak("CFG_GET", m.seq, "UNKNOWN_KEY")
    client = open_client(device)
    assert client.start_keepalive() == pytest.approx(0.3)


def test_connect_waits_for_boot_through_the_auto_reset(device, open_client):
    client = open_client(device)
    before_boot = []

    def reset_then_boot():
        time.sleep(0.4)  # the bootloader: silence, then the firmware
        before_boot.append(bytes(device.rx_bytes))
        device.send(b"\x00\xfe\x14", device.boot_event())

    threading.Thread(target=reset_then_boot, daemon=True).start()
    hello = client.connect(timeout=5)
    assert before_boot == [b""]  # nothing was sent into the bootloader
    assert hello.protocol == P.PROTOCOL_VERSION and hello.firmware == (1, 2, 3) and hello.boot_count == 7
    assert hello.encoders and hello.reset_cause == ["EXTERNAL"] and client.boots == 1
    assert [m.name for m in device.received()] == ["HELLO"]


def test_connect_retries_hello_when_no_boot_event_comes(device, open_client):
    ignored = []
    device.handlers["HELLO"] = lambda m: (
        (ignored.append(m), None)[1] if len(ignored) < 2 else P.ack("HELLO", m.seq, **device.hello_fields)
    )
    client = open_client(device)
    hello = client.connect(timeout=5, boot_wait=0.2)
    assert hello.motors == 2 and len(device.received("HELLO")) == 3


def test_connect_times_out_when_nothing_answers(device, open_client):
    device.handlers["HELLO"] = lambda m: None
    client = open_client(device)
    with pytest.raises(C.DeviceTimeout, match="no HELLO reply within 0.8 s"):
        client.connect(timeout=0.8, boot_wait=0.1)


def test_major_mismatch_refuses_with_one_line_saying_what_to_do(open_client):
    dev = ScriptedDevice(hello={"proto_major": P.PROTOCOL_VERSION[0] + 1})
    try:
        client = open_client(dev)
        with pytest.raises(C.ProtocolMismatch) as err:
            client.connect(timeout=3, boot_wait=0)
        major = P.PROTOCOL_VERSION[0]
        assert str(err.value) == f"firmware speaks protocol {major + 1}.x, this host needs {major}.x: run `rig flash`"
    finally:
        dev.close()


def test_older_device_minor_warns_and_newer_requests_are_refused_locally(monkeypatch, device, open_client):
    major, minor = P.PROTOCOL_VERSION
    monkeypatch.setattr(P, "PROTOCOL_VERSION", (major, minor + 1))  # this host knows one more minor,
    monkeypatch.setitem(P.REQUESTS, "TEL_RATE", dataclasses.replace(P.REQUESTS["TEL_RATE"], since=minor + 1))
    client = open_client(device)  # in which TEL_RATE was added
    with pytest.warns(C.ProtocolVersionWarning, match=rf"firmware speaks protocol {major}\.{minor}, this host"):
        client.connect(timeout=3, boot_wait=0)
    with pytest.raises(C.UnsupportedRequest, match=rf"TEL_RATE needs protocol {major}\.{minor + 1}.*run `rig flash`"):
        client.tel_rate(0.1)
    assert device.received("TEL_RATE") == []
    assert client.ping() == 12.345  # the common subset works


def test_newer_device_minor_warns_and_works(open_client):
    dev = ScriptedDevice(hello={"proto_minor": P.PROTOCOL_VERSION[1] + 1})
    try:
        client = open_client(dev)
        with pytest.warns(C.ProtocolVersionWarning, match="using what both know"):
            client.connect(timeout=3, boot_wait=0)
        assert client.stop() == "IDLE"
    finally:
        dev.close()


def test_schema_hash_mismatch_with_equal_versions_warns(open_client):
    dev = ScriptedDevice(hello={"schema_hash": P.SCHEMA_HASH ^ 0x5A5A})
    try:
        client = open_client(dev)
        with pytest.warns(C.ProtocolVersionWarning, match="different specs"):
            client.connect(timeout=3, boot_wait=0)
    finally:
        dev.close()


def test_matching_versions_connect_without_warnings(device, open_client):
    client = open_client(device)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert client.connect(timeout=3, boot_wait=0).schema_hash == P.SCHEMA_HASH


def test_motion_guard_stops_the_motors_when_an_exception_escapes(device, open_client):
    client = open_client(device)
    with pytest.raises(RuntimeError):
        with motion_guard(client):
            client.spin(10)
            raise RuntimeError("operator code failed")
    assert [m.name for m in device.received()] == ["SPIN", "STOP"]


def test_motion_guard_stops_after_motion_and_sends_nothing_without_it(device, open_client):
    client = open_client(device)
    with motion_guard(client):
        client.status()
    assert device.received("STOP") == []
    with motion_guard(client):
        client.spin(-3)
    assert [m.name for m in device.received()] == ["STATUS", "SPIN", "STOP"]


def test_an_acknowledged_stop_settles_what_motion_owed(device, open_client):
    client = open_client(device)
    with motion_guard(client):
        client.spin(-3)
        client.stop()
    assert [m.name for m in device.received()] == ["SPIN", "STOP"]


def test_client_context_manager_stops_on_exception_and_close_ends_its_threads(device, open_client):
    client = open_client(device)
    client.start_keepalive(period=0.05)
    with pytest.raises(KeyError):
        with client:
            client.spin(4)
            raise KeyError("boom")
    assert device.received()[-1].name == "STOP"
    assert not any(t.name.startswith("spinrig-client") and t.is_alive() for t in threading.enumerate())


def test_a_lost_link_fails_the_waiting_request_and_every_later_one(device, open_client):
    device.handlers["STATUS"] = lambda m: None
    client = open_client(device, timeout=30.0, retries=0)
    threading.Timer(0.2, device.close).start()  # the cable is pulled while STATUS waits
    with pytest.raises(C.LinkError, match="link is down"):
        client.status()  # long before its 30 s timeout
    assert client.link_error is not None
    with pytest.raises(C.LinkError, match="link is down"):
        client.ping()


def test_typed_helpers_convert_units(device, open_client):
    device.handlers.update(
        {
            "STATUS": lambda m: P.ack(
                "STATUS",
                m.seq,
                state=P.STATES.value("FAULT"),
                flags=P.FLAGS.mask("OPEN_LOOP"),
                faults=P.FAULTS.mask("STALL_B"),
                spin_mhz=12500,
                meas_a_mhz=12000,
                meas_b_mhz=0,
                duty_a_pm=510,
                duty_b_pm=-990,
            ),
            "FIRE": lambda m: P.ack("FIRE", m.seq, shot=4, valve_ms=0),
            "ARM": lambda m: P.ack("ARM", m.seq, window_ms=5000),
            "CLEAR": lambda m: P.ack("CLEAR", m.seq, was=P.STATES.value("FAULT"), faults=P.FAULTS.mask("STALL_B")),
            "MOTOR": lambda m: P.ack("MOTOR", m.seq, motor=m["motor"], duty_pm=m["duty_pm"]),
            "TEL_RATE": lambda m: P.ack("TEL_RATE", m.seq, period_ms=m["period_ms"]),
            "CFG_LIST": lambda m: P.ack(
                "CFG_LIST", m.seq, index=m["index"], count=2, key=[1, 19][m["index"]], value=[20, 1000][m["index"]]
            ),
        }
    )
    client = open_client(device)
    status = client.status()
    assert (status.state, status.flags, status.faults) == ("FAULT", ["OPEN_LOOP"], ["STALL_B"])
    assert status.target_hz == 12.5 and status.measured_hz == (12.0, 0.0) and status.duty_pm == (510, -990)
    assert status.open_loop
    assert client.arm() == 5.0
    shot = client.fire()
    assert shot.shot == 4 and shot.manual
    assert client.clear() == C.Cleared("FAULT", ["STALL_B"])
    assert client.motor("B", -300) == {"motor": 1, "duty_pm": -300}
    assert client.tel_rate(0.25) == 0.25 and device.received("TEL_RATE")[0]["period_ms"] == 250
    assert client.config_list() == {"enc_ppr": 20, "lease_ms": 1000}
    assert client.config_set("lease_ms", 800) == 800 and client.config_get("lease_ms") == 800


def test_bad_arguments_are_refused_before_anything_is_sent(device, open_client):
    client = open_client(device)
    with pytest.raises(P.ProtocolError, match=r"spin_mhz=20000 is outside -16000\.\.16000 mHz"):
        client.spin(20)
    with pytest.raises(P.ProtocolError, match="outside lease_ms's range"):
        client.config_set("lease_ms", 5)
    with pytest.raises(P.ProtocolError, match="no config key 'lease'"):
        client.config_get("lease")
    assert device.frames == []


def test_estop_sends_the_single_byte_outside_framing(device, open_client):
    client = open_client(device)
    client.estop()
    assert wait_until(lambda: bytes(device.rx_bytes) == P.ESTOP)
