"""Parameter profiles: built-in `physics` (the essay's constants) and `rig` (fitted), plus user TOML files.

A profile file (the shipped sim/data/rig.toml is one):

    [profile]        name, description, model (optional default bounce law)
    [params]         values that replace the defaults (sim/params.py)
    [uncertainty]    optional +- (one standard uncertainty) per parameter, for `rig predict --uncertainty`
    [correlation]    optional: names = [...], matrix = [[...]] between those parameters (a fit's)
    [provenance]     free-form: where the values come from (fit, data, date, rms_m, ...)

User profiles live in user_profile_dir() = $XDG_CONFIG_HOME/spinrig/profiles (default
~/.config/spinrig/profiles), one NAME.toml per profile.
"""

import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from spinrig.sim import params as P
from spinrig.sim.tomlwrite import dumps

BUILT_IN = ("physics", "rig")
DEFAULT_PROFILE = "rig"
MODELS = ("slide", "roll", "grip", "essay")
DATA_DIR = Path(__file__).resolve().parent / "data"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


class ProfileError(ValueError):
    """A profile that does not exist, cannot be read, or cannot be saved; str() is one line."""


@dataclass(frozen=True)
class Profile:
    name: str
    description: str
    params: dict
    model: str | None = None
    uncertainty: dict = field(default_factory=dict)
    correlation: dict | None = None  # {"names": [...], "matrix": [[...]]}
    provenance: dict = field(default_factory=dict)
    source: str = "built-in"

    def values(self):
        """Every parameter: the defaults with this profile's values on top."""
        return {**P.DEFAULTS, **self.params}

    def plus_minus(self):
        """+- per parameter: the essay's, replaced by this profile's where it gives one."""
        return {**P.PLUS_MINUS, **self.uncertainty}


PHYSICS = Profile(
    "physics",
    "the essay's constants (Appendix 1): pure physics, nothing fitted",
    params={},
    model="slide",
    uncertainty=dict(P.PLUS_MINUS),
    provenance={"source": "essay Appendix 1; physics notes (sim/PHYSICS.md)"},
)


def user_profile_dir():
    """$XDG_CONFIG_HOME/spinrig/profiles (~/.config/...) on Linux; the OS's config folder elsewhere."""
    import platformdirs

    return Path(platformdirs.user_config_dir("spinrig", appauthor=False)) / "profiles"


def list_profiles():
    """Names of every profile: the built-ins first, then the user's in alphabetical order."""
    folder = user_profile_dir()
    users = sorted(p.stem for p in folder.glob("*.toml") if p.stem not in BUILT_IN) if folder.is_dir() else []
    return list(BUILT_IN) + users


_cache = {}


def load_profile(name):
    """The Profile called `name` (a Profile passes through); ProfileError naming the choices."""
    if isinstance(name, Profile):
        return name
    if name == "physics":
        return PHYSICS
    if name == "rig":
        if "rig" not in _cache:
            _cache["rig"] = _read(DATA_DIR / "rig.toml", "built-in")
        return _cache["rig"]
    path = user_profile_dir() / f"{name}.toml"
    if not (isinstance(name, str) and _NAME.match(name)) or not path.is_file():
        raise ProfileError(f"unknown profile {name!r}; available: {', '.join(list_profiles())}")
    stamp = (str(path), path.stat().st_mtime_ns)  # re-read a user file after it changes
    if stamp not in _cache:
        _cache[stamp] = _read(path, str(path))
    return _cache[stamp]


def _read(path, source):
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ProfileError(f"cannot read profile {path}: {exc}") from None
    except RecursionError:
        raise ProfileError(f"cannot read profile {path}: nested too deeply") from None
    head = doc.get("profile", {})
    try:
        model = head.get("model")
        values, spread = _checked(doc.get("params", {}), doc.get("uncertainty", {}), model)
    except (ValueError, TypeError, AttributeError) as exc:
        raise ProfileError(f"profile {path}: {exc}") from None
    return Profile(
        name=head.get("name", path.stem),
        description=head.get("description", ""),
        params=values,
        model=model,
        uncertainty=spread,
        correlation=doc.get("correlation"),
        provenance=doc.get("provenance", {}),
        source=source,
    )


def _checked(params, uncertainty, model):
    """(params, uncertainty) as floats after checking names, ranges and the model; ValueError if not."""
    if model is not None and model not in MODELS:
        raise ValueError(f"model {model!r} is not one of {', '.join(MODELS)}")
    return (
        {name: P.check(name, value) for name, value in params.items()},
        {P.require_name(name): float(value) for name, value in uncertainty.items()},
    )


def profile_document(name, params, *, description, model=None, provenance=None, uncertainty=None, correlation=None):
    """The TOML document (nested dicts) of a profile, after checking every value."""
    try:
        values, spread = _checked(params, uncertainty or {}, model)
    except (ValueError, TypeError) as exc:
        raise ProfileError(f"profile {name!r}: {exc}") from None
    doc = {"profile": {"name": name, "description": description}}
    if model is not None:
        doc["profile"]["model"] = model
    doc["params"] = values
    if spread:
        doc["uncertainty"] = spread
    if correlation:
        doc["correlation"] = {
            "names": list(correlation["names"]),
            "matrix": [[float(x) for x in row] for row in correlation["matrix"]],
        }
    doc["provenance"] = dict(provenance or {})
    return doc


def check_new_name(name):
    """The name a new user profile may take (a file name; not a built-in one), else ProfileError."""
    if name in BUILT_IN:
        raise ProfileError(f"{name!r} is a built-in profile and cannot be overwritten; choose another name")
    if not (isinstance(name, str) and _NAME.match(name)):
        raise ProfileError(f"profile name {name!r}: use letters, digits, '.', '_' or '-' (at most 64)")
    return name


def save_user_profile(name, params, *, description, model=None, provenance=None, uncertainty=None, correlation=None):
    """Write NAME.toml into user_profile_dir() atomically (a same-folder temp file, then rename)
    and return its path. Refuses built-in names; an existing user profile is replaced."""
    check_new_name(name)
    doc = profile_document(
        name,
        params,
        description=description,
        model=model,
        provenance=provenance,
        uncertainty=uncertainty,
        correlation=correlation,
    )
    text = dumps(doc, header=f"spinrig simulation profile {name!r} (load with --profile {name})")
    return write_atomically(user_profile_dir() / f"{name}.toml", text)


def write_atomically(path, text):
    """Write `text` to `path` through a same-folder temp file and a rename (a reader never sees
    half a file). The file gets the permissions of a plain open(), 0o666 less the umask:
    tempfile's private 0o600 would leave the shipped rig.toml unreadable to other users."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temp = path.with_name(f".{path.name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")
    descriptor = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with open(descriptor, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temp, path)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise
    return path
