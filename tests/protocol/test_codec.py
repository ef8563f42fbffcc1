"""spinrig.protocol's Python API: spec-checked builders, encode, the decoder's counters, table helpers."""

import pytest

import spinrig.protocol as P


def test_version_and_hash_come_from_the_spec():
    from spinrig.protocol.gen import schema

    spec = schema.load()
    assert P.PROTOCOL_VERSION == spec.version
    assert P.SCHEMA_HASH == spec.schema_hash


def test_request_builder_checks_ranges_and_names_the_field_and_range():
    spin = P.encode(P.request("SPIN", 3, spin_mhz=-16000, lease=9))
    assert spin == b"$3,SPIN,-16000,9*" + b"%04X\n" % P.crc16(b"3,SPIN,-16000,9")
    with pytest.raises(P.ProtocolError, match=r"SPIN: spin_mhz=16001 is outside -16000\.\.16000 mHz"):
        P.request("SPIN", 1, spin_mhz=16001, lease=9)
    with pytest.raises(P.ProtocolError, match=r"MOTOR: missing duty_pm \(expects motor, duty_pm, lease\)"):
        P.request("MOTOR", 1, motor=0, lease=9)
    with pytest.raises(P.ProtocolError, match=r"PING: lease=0 is outside 1\.\.65535"):
        P.request("PING", 1, lease=0)
    with pytest.raises(P.ProtocolError, match=r"PING: unknown speed"):
        P.request("PING", 1, lease=9, speed=3)
    with pytest.raises(P.ProtocolError, match=r"must be an integer, got 1\.5"):
        P.request("SPIN", 1, spin_mhz=1.5, lease=9)
    with pytest.raises(P.ProtocolError, match=r"must be an integer, got True"):
        P.request("TEL_RATE", 1, period_ms=True)
    with pytest.raises(P.ProtocolError, match=r"no request 'SPINN'"):
        P.request("SPINN", 1)
    with pytest.raises(P.ProtocolError, match=r"seq must be an integer 0\.\.255"):
        P.request("PING", 256)


def test_config_values_are_checked_against_their_key():
    lease = P.config_key("lease_ms")
    assert P.request("CFG_SET", 1, key=lease.id, value=lease.max).fields == {"key": lease.id, "value": lease.max}
    with pytest.raises(P.ProtocolError, match=r"value=99 is outside lease_ms's range 100\.\.10000 ms"):
        P.request("CFG_SET", 1, key=lease.id, value=99)
    with pytest.raises(P.ProtocolError, match=r"key=200 is no config key id"):
        P.request("CFG_GET", 1, key=200)
    pin = P.config_key("valve_pin")
    assert P.request("CFG_SET", 1, key=pin.id, value=12)["value"] == 12
    with pytest.raises(P.ProtocolError, match=r"value=13 is outside valve_pin's range 0, 8, 11, 12, 14\.\.19 pin"):
        P.request("CFG_SET", 1, key=pin.id, value=13)


def test_enum_and_bit_fields_accept_only_table_values():
    assert P.ack("SPIN", 1, spin_mhz=0, state=P.STATES.value("READY"))["state"] == 3
    with pytest.raises(P.ProtocolError, match="state=99 is not a value of states"):
        P.ack("SPIN", 1, spin_mhz=0, state=99)
    with pytest.raises(P.ProtocolError, match="has bits outside faults"):
        P.ack("CLEAR", 1, was=0, faults=1 << 12)


def test_nak_by_error_name_or_code():
    by_name = P.nak("FIRE", 9, "NOT_ARMED")
    assert by_name == P.nak("FIRE", 9, P.error_by_name("NOT_ARMED").code)
    assert by_name.error.name == "NOT_ARMED" and by_name.fields == {"code": 7}
    assert P.encode(P.nak(None, 4, "BAD_CRC")).startswith(b"$4,NAK,?,2*")
    with pytest.raises(P.ProtocolError, match="no error named 'OOPS'"):
        P.nak("FIRE", 1, "OOPS")


def test_encode_refuses_messages_the_builders_would_not_make():
    with pytest.raises(P.ProtocolError, match="outside"):
        P.encode(P.Message("request", 1, "SPIN", {"spin_mhz": 10**6, "lease": 9}, "SPIN"))
    with pytest.raises(P.ProtocolError, match="unknown message kind"):
        P.encode(P.Message("reply", 1, "SPIN", {}))


def test_table_helpers_name_states_faults_and_errors():
    assert P.state_name(3) == "READY" and P.state_name(77) == "states#77"
    assert P.fault_names(P.FAULTS.mask("STALL_A", "OVERSPEED_B")) == ["STALL_A", "OVERSPEED_B"]
    assert P.fault_names(1 << 20) == ["bit20"]
    assert P.flag_names(P.FLAGS.mask("open_loop")) == ["OPEN_LOOP"]
    assert P.reason_name(P.REASONS.value("LEASE_EXPIRED")) == "LEASE_EXPIRED"
    assert P.error_by_code(7).name == "NOT_ARMED" and "ARM" in P.error_by_code(7).doc
    assert P.error_by_code(201).name == "ERROR_201"
    with pytest.raises(P.ProtocolError, match="no states entry 'FLYING'"):
        P.STATES.value("FLYING")


def test_config_key_metadata_by_name_or_id():
    key = P.config_key("lease_ms")
    assert (key.unit, key.min, key.max, key.default) == ("ms", 100, 10000, 1000) and key.doc
    assert P.config_key(key.id) is key
    with pytest.raises(P.ProtocolError, match="no config key 'lease'"):
        P.config_key("lease")


def test_decoder_counts_every_drop_and_reports_lines():
    lines = []
    decoder = P.FrameDecoder(on_line=lambda line, outcome, message: lines.append((line, outcome)))
    good = P.encode(P.request("PING", 1, lease=9))
    bad_crc = good[:-3] + (b"0" if good[-3:-2] != b"0" else b"1") + good[-2:]
    out = decoder.feed(b"xx" + good + bad_crc + b"$" + b"9" * 200 + b"\n" + good)
    assert [m.name for m in out] == ["PING", "PING"]
    assert (decoder.frames_ok, decoder.crc_errors, decoder.overruns, decoder.junk_bytes) == (2, 1, 1, 2)
    assert [outcome for _, outcome in lines] == ["ok", "crc_errors", "overruns", "ok"]
    assert lines[0][0] == good.rstrip(b"\n")


def test_decoder_reset_forgets_a_partial_line_but_keeps_counters():
    decoder = P.FrameDecoder()
    frame = P.encode(P.request("STOP", 5))
    decoder.feed(b"$garbage" + b"\x00" * 3)
    decoder.reset()
    assert decoder.feed(frame[1:]) == []  # no '$' since the reset: junk
    assert decoder.feed(frame)[0].name == "STOP"
    assert decoder.bad_frames == 0 and decoder.junk_bytes == len(frame) - 2


def test_message_str_is_one_readable_line():
    assert str(P.ack("PING", 4, uptime_ms=1234, renewed=0)) == "#4 ACK PING uptime_ms=1234 renewed=0"
    assert str(P.nak(None, 4, "BAD_CRC")) == "#4 NAK ? BAD_CRC"
