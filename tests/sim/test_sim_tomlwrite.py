"""sim/tomlwrite.py: tomllib reads back every document the writer produces, unchanged."""

import math
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spinrig.sim.tomlwrite import dumps

KEYS = st.text(max_size=8)
SCALARS = (
    st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.text(max_size=12)
    | st.floats(allow_nan=False, allow_infinity=False)
)
VALUES = st.recursive(
    SCALARS, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(KEYS, inner, max_size=3), max_leaves=12
)
TABLES = st.recursive(
    st.dictionaries(KEYS, VALUES, max_size=4),
    lambda inner: st.dictionaries(KEYS, VALUES | inner, max_size=4),
    max_leaves=6,
)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(KEYS, TABLES, max_size=3), st.text(st.characters(blacklist_categories=("Cc",)), max_size=30))
def test_every_document_reads_back_unchanged(document, header):
    text = dumps(document, header=header)
    assert tomllib.loads(text) == document


def test_a_header_with_control_characters_is_refused():
    with pytest.raises(ValueError, match="comment cannot hold control characters"):
        dumps({"t": {}}, header="escape \x1b here")
    assert tomllib.loads(dumps({"t": {"a": 1}}, header="line one\n\tline two")) == {"t": {"a": 1}}


def test_control_characters_and_del_are_escaped():
    text = dumps({"t": {"s": 'tab\t nul\x00 del\x7f bell\x07 quote" back\\ é'}})
    assert "\x7f" not in text and "\x00" not in text
    assert tomllib.loads(text)["t"]["s"] == 'tab\t nul\x00 del\x7f bell\x07 quote" back\\ é'


def test_numpy_values_and_special_floats():
    doc = tomllib.loads(
        dumps(
            {
                "t": {
                    "a": np.array([[1.5, 2.0]]),
                    "n": np.int64(3),
                    "b": np.bool_(False),
                    "inf": -math.inf,
                    "nan": math.nan,
                }
            }
        )
    )["t"]
    assert doc["a"] == [[1.5, 2.0]] and doc["n"] == 3 and doc["b"] is False
    assert doc["inf"] == -math.inf and math.isnan(doc["nan"])


def test_a_value_toml_cannot_hold_is_refused():
    with pytest.raises(TypeError, match="cannot write set"):
        dumps({"t": {"s": {1, 2}}})
