"""A small TOML writer for profile files (the standard library only reads TOML)."""
import json
import math
import re

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(key):
    return key if _BARE_KEY.match(key) else json.dumps(key, ensure_ascii=False)


def _value(value):
    if hasattr(value, "tolist"):                       # numpy scalars and arrays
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
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} to TOML: {value!r}")


def dumps(document, header=""):
    """TOML text for {table: {key: value or sub-table}}; `header` lines become # comments."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]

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
