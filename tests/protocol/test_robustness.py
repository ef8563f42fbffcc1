"""The decoder and the C receiver against garbage: property tests, random bytes, the native fuzzer."""

import random
import re
import subprocess

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import spinrig.protocol as P
from spinrig.protocol.catalog import CONFIG_BY_ID

FRAME_TAIL = re.compile(rb"\*([0-9A-F]{4})\r?$")


def _field_values(draw, fields):
    values = {}
    for f in fields:
        if f.kind == "config_value":
            key = CONFIG_BY_ID[values["key"]]
            # anywhere the key allows: its value set, or its range (less a gap such as tel_ms's 1..19)
            values[f.name] = draw(
                st.sampled_from(key.values) if key.values else st.integers(key.min, key.max).filter(key.allows)
            )
        elif f.kind == "enum:config":
            values[f.name] = draw(st.sampled_from(sorted(CONFIG_BY_ID)))
        elif f.kind.startswith("enum:"):
            values[f.name] = draw(st.sampled_from(sorted(P.ENUMS[f.table].by_value)))
        elif f.kind.startswith("bits:"):
            values[f.name] = draw(st.integers(0, P.BITS[f.table].all)) & P.BITS[f.table].all
        else:
            values[f.name] = draw(st.integers(f.min, f.max))
    return values


@st.composite
def messages(draw):
    """Any message the spec allows, fields anywhere in their ranges."""
    seq = draw(st.integers(0, P.SEQ_MAX))
    kind = draw(st.sampled_from(["request", "ack", "nak", "event"]))
    if kind == "event":
        evt = draw(st.sampled_from(list(P.EVENTS.values())))
        return P.event(evt.name, seq, **_field_values(draw, evt.fields))
    req = draw(st.sampled_from(list(P.REQUESTS.values())))
    if kind == "request":
        return P.request(req.name, seq, **_field_values(draw, req.args))
    if kind == "ack":
        return P.ack(req.name, seq, **_field_values(draw, req.reply))
    return P.nak(draw(st.sampled_from([req.name, None])), seq, draw(st.sampled_from(sorted(P.ERRORS))))


@settings(max_examples=400, deadline=None)
@given(messages())
def test_every_message_round_trips_through_encode_and_decode(message):
    frame = P.encode(message)
    assert frame.startswith(b"$") and frame.endswith(b"\n") and len(frame) <= P.MAX_FRAME_BYTES
    decoder = P.FrameDecoder()
    (decoded,) = decoder.feed(frame)
    assert decoded == message
    assert decoder.counters.frames_ok == 1


@settings(max_examples=200, deadline=None)
@given(st.lists(messages(), min_size=1, max_size=6), st.data())
def test_a_stream_split_anywhere_decodes_to_the_same_messages(stream, data):
    blob = b"".join(P.encode(m) for m in stream)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(blob)), max_size=8)))
    decoder = P.FrameDecoder()
    out = []
    for start, end in zip([0, *cuts], [*cuts, len(blob)]):
        out += decoder.feed(blob[start:end])
    assert out == stream


def _crc_ok(line: bytes) -> bool:
    tail = FRAME_TAIL.search(line)
    return tail is not None and P.crc16(line[1 : tail.start()]) == int(tail.group(1), 16)


def _spelling(message) -> bytes:
    """The canonical body of a decoded message, spelt without the codec (fields may be out of range)."""
    names = [message.name] + ([message.request or "?"] if message.kind in ("ack", "nak") else [])
    return ",".join([str(message.seq), *names, *map(str, message.fields.values())]).encode()


def _accepted_lines(data: bytes):
    """(line, message) for every frame the decoder accepts, via its on_line hook."""
    seen = []
    decoder = P.FrameDecoder(on_line=lambda line, outcome, msg: outcome == "ok" and seen.append((line, msg)))
    returned = decoder.feed(data)
    assert [m for _, m in seen] == returned
    return seen


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=400))
def test_random_bytes_never_raise_and_never_yield_a_bad_crc(data):
    for line, message in _accepted_lines(data):
        assert _crc_ok(line)
        assert line[1:-5] == _spelling(message)


@st.composite
def mutated_frames(draw):
    frame = bytearray(P.encode(draw(messages())))
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "set", "insert", "delete", "estop"]))
        at = draw(st.integers(0, len(frame)))
        if op == "flip" and at < len(frame):
            frame[at] ^= 1 << draw(st.integers(0, 7))
        elif op == "set" and at < len(frame):
            frame[at] = draw(st.sampled_from(list(b"$\n\r*,-09AF?")) | st.integers(0, 255))
        elif op == "insert":
            frame[at:at] = bytes([draw(st.integers(0, 255))])
        elif op == "delete" and at < len(frame):
            del frame[at]
        elif op == "estop":
            frame[at:at] = P.ESTOP
    return bytes(frame)


@settings(max_examples=400, deadline=None)
@given(mutated_frames(), messages())
def test_mutated_frames_are_dropped_or_correct_and_a_following_frame_survives(garbage, message):
    accepted = _accepted_lines(garbage)
    for line, decoded in accepted:
        assert _crc_ok(line) and line[1:-5] == _spelling(decoded)
    # Whatever the garbage left half-assembled, a '\n' then a good frame gets through.
    decoder = P.FrameDecoder()
    decoder.feed(garbage)
    assert decoder.feed(b"\n" + P.encode(message))[-1:] == [message]


def test_100000_random_byte_strings_raise_nothing_and_yield_only_good_frames():
    rng = random.Random(20240613)
    decoder = P.FrameDecoder()
    accepted = 0
    alphabet = b"$,*\r\n-0123456789ABCDEF" + bytes([P.ESTOP_BYTE]) + b"PINGACKNAKTEL"
    for i in range(100_000):
        n = rng.randrange(0, 80)
        # Half uniformly random bytes, half drawn from the frame alphabet (reaches the parser).
        data = bytes(rng.getrandbits(8) for _ in range(n)) if i % 2 else bytes(rng.choices(alphabet, k=n))
        for message in decoder.feed(data):
            accepted += 1
            assert message.kind in ("request", "ack", "nak", "event") and 0 <= message.seq <= P.SEQ_MAX
    c = decoder.counters
    assert c.frames_ok == accepted
    assert c.crc_errors + c.bad_frames + c.overruns > 1000  # the garbage did reach the checks


def test_native_fuzzer_short_run_is_clean(fuzz_frame):
    out = subprocess.run([str(fuzz_frame), "100000", "7"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    line = out.stdout.strip().splitlines()[-1]
    assert "0 failures" in line and "100000 inputs" in line
    accepted = int(re.search(r"(\d+) frames accepted", line).group(1))
    rejected = int(re.search(r"(\d+) lines rejected", line).group(1))
    clean_ok, clean_total = map(int, re.search(r"(\d+)/(\d+) clean requests", line).groups())
    assert accepted > 0 and rejected > accepted and clean_ok == clean_total > 0
    assert "runtime error" not in out.stderr and "AddressSanitizer" not in out.stderr
