"""A small TOML writer for profile files (the standard library only reads TOML: tomllib).

Kept instead of a dependency (tomli-w would do) because it is this small and writes only what
profiles hold: tables, sub-tables, and str/int/float/bool/list/inline-table values (numpy scalars
and arrays included). tests/sim/test_sim_tomlwrite.py checks that tomllib reads every such
document back unchanged, escapes and odd keys included.
"""

import json
import math
import re

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_CONTROL = re.compile(r"[\x00-\x08\x0a-\x1f\x7f]")  # not allowed in a TOML comment (tab is)


def _string(text):
    """A TOML basic string: JSON's escapes are TOML's, except that TOML also escapes DEL."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _key(key):
    return key if _BARE_KEY.fullmatch(key) else _string(key)  # fullmatch: "$" would pass "a\n"


def _value(value):
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        value = value.tolist()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} to TOML: {value!r}")


def dumps(document, header=""):
    """TOML text for {table: {key: value or sub-table}}; `header` lines become # comments."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    if any(_CONTROL.search(line) for line in lines):
        raise ValueError(f"a TOML comment cannot hold control characters: {header!r}")

    def table(path, content):
        scalars = {k: v for k, v in content.items() if not isinstance(v, dict)}
        tables = {k: v for k, v in content.items() if isinstance(v, dict)}
        if lines:
            lines.append("")
        lines.append("[" + ".".join(_key(part) for part in path) + "]")
        lines.extend(f"{_key(k)} = {_value(v)}" for k, v in scalars.items())
        for name, sub in tables.items():
            table(path + (name,), sub)

    for name, content in document.items():
        table((name,), content)
    return "\n".join(lines) + "\n"
