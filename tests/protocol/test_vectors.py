"""The conformance vectors, run through the host codec and through the native build of frame.c."""

import random
import subprocess
from dataclasses import asdict

import pytest
from protocol_support import load_vectors, vector_bytes

import spinrig.protocol as P

VECTORS = load_vectors()
IDS = [f"{stem}:{v['name']}" for stem, v in VECTORS]


def test_every_vector_file_has_vectors_and_both_expectations():
    stems = {stem for stem, _ in VECTORS}
    assert {"generated", "edge_cases"} <= stems
    for _, v in VECTORS:
        assert set(v["host"]) == {"messages", "counters"} and set(v["device"]) == {"results", "counters"}


@pytest.mark.parametrize("vector", [v for _, v in VECTORS], ids=IDS)
def test_host_decoder_matches_vector(vector):
    decoder = P.FrameDecoder()
    messages = decoder.feed(vector_bytes(vector))
    assert [m.to_dict() for m in messages] == vector["host"]["messages"]
    assert asdict(decoder.counters) == vector["host"]["counters"]


@pytest.mark.parametrize("vector", [v for _, v in VECTORS], ids=IDS)
def test_host_decoder_byte_by_byte_matches_vector(vector):
    decoder = P.FrameDecoder()
    data = vector_bytes(vector)
    messages = [m for i in range(len(data)) for m in decoder.feed(data[i : i + 1])]
    assert [m.to_dict() for m in messages] == vector["host"]["messages"]
    assert asdict(decoder.counters) == vector["host"]["counters"]


ENCODE = [v for _, v in VECTORS if v.get("encode")]


@pytest.mark.parametrize("vector", ENCODE, ids=[v["name"] for v in ENCODE])
def test_encode_gives_the_vector_bytes(vector):
    (expected,) = vector["host"]["messages"]
    assert P.encode(P.from_dict(expected)) == vector_bytes(vector)


def _run_driver(driver, commands):
    out = subprocess.run(
        [str(driver)], input="".join(c + "\n" for c in commands), capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    answers = out.stdout.splitlines()
    assert len(answers) == len(commands), out.stdout + out.stderr
    return answers


def test_native_parser_matches_every_vector(vector_driver):
    answers = _run_driver(vector_driver, [f"feed {vector_bytes(v).hex()}" for _, v in VECTORS])
    mismatches = []
    for (stem, v), answer in zip(VECTORS, answers):
        results, counters = answer.split("|")
        c = v["device"]["counters"]
        expected = (
            ";".join(v["device"]["results"]),
            f"{c['frames_ok']} {c['crc_errors']} {c['bad_frames']} {c['overruns']}",
        )
        if (results, counters) != expected:
            mismatches.append(f"{stem}:{v['name']}: got {results}|{counters}, expected {'|'.join(expected)}")
    assert not mismatches, "\n".join(mismatches)


def test_native_formatter_gives_the_vector_bytes(vector_driver):
    commands = []
    for v in ENCODE:
        (m,) = v["host"]["messages"]
        name = m["request"] or "?" if m["kind"] in ("ack", "nak") else m["name"]
        commands.append(" ".join(["format", m["kind"], str(m["seq"]), name, *map(str, m["fields"].values())]))
    answers = _run_driver(vector_driver, commands)
    mismatches = [
        f"{v['name']}: got {bytes.fromhex(a) if a != 'NONE' else a!r}, expected {vector_bytes(v)!r}"
        for v, a in zip(ENCODE, answers)
        if a == "NONE" or bytes.fromhex(a) != vector_bytes(v)
    ]
    assert not mismatches, "\n".join(mismatches)


def test_native_formatter_refuses_what_the_spec_does_not_allow(vector_driver):
    spin_fields = len(P.REQUESTS["SPIN"].reply)
    answers = _run_driver(
        vector_driver,
        [
            "format ack 1 SPIN " + " ".join(["1"] * (spin_fields + 1)),  # a field too many
            "format event 1 TEL 1",  # too few fields
            "format ack 1 NOSUCH 1",
            "format request 1 SPIN " + " ".join(["-2147483648"] * 10),  # longer than MAX_FRAME_BYTES
        ],
    )
    assert answers == ["NONE"] * 4


def _bitwise_crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE straight from its definition, one bit at a time."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021 if crc & 0x8000 else crc << 1) & 0xFFFF
    return crc


def test_host_crc_matches_the_firmware_crc_and_the_definition(vector_driver):
    rng = random.Random(16)
    samples = [b"", b"123456789", bytes(range(256))] + [rng.randbytes(rng.randrange(1, 300)) for _ in range(200)]
    samples += [vector_bytes(v) for _, v in VECTORS]
    answers = _run_driver(vector_driver, [f"crc {s.hex()}" for s in samples])
    assert P.crc16(b"123456789") == 0x29B1
    for data, answer in zip(samples, answers):
        assert f"{P.crc16(data):04X}" == answer == f"{_bitwise_crc16(data):04X}", data
