"""Fixtures of the protocol tests: native (gcc) builds of frame.c under build/protocol."""

import pytest
from protocol_support import build_native


@pytest.fixture(scope="session")
def vector_driver():
    return build_native("vector_driver")


@pytest.fixture(scope="session")
def fuzz_frame():
    return build_native("fuzz_frame")
