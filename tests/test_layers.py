"""The layers of the code: which package may import which (README "How the code is organised").

Every module under host/, sim/ and protocol/ is parsed (ast) and each import it makes — at the
top or inside a function — is checked against the rules below.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"host": "spinrig.host", "sim": "spinrig.sim", "protocol": "spinrig.protocol"}
HOST_LAYERS = ("base", "device", "emulator", "experiment", "view", "cli")
PROTOCOL_GENERATOR = "spinrig.protocol.gen"


def module_name(path: Path) -> str:
    """host/device/client.py -> spinrig.host.device.client; a package's __init__ is the package."""
    relative = path.relative_to(ROOT).with_suffix("")
    parts = [PACKAGES[relative.parts[0]], *relative.parts[1:]]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(source: str, module: str, is_package: bool = False) -> set[str]:
    """Every module `source` imports, relative imports resolved against `module`."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[: len(base) - node.level + (1 if is_package else 0)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            found.add(target)
            found.update(f"{target}.{alias.name}" for alias in node.names if alias.name != "*")
    return found


def within(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def host_layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[2] if len(parts) > 2 and parts[:2] == ["spinrig", "host"] else None


def crossings(module: str, imported: set[str]) -> list[str]:
    """The imports of `module` that cross a layer, each with the rule it breaks."""
    broken = []

    def forbid(packages, rule):
        broken.extend(
            f"{module} imports {name}: {rule}" for name in sorted(imported) if any(within(name, p) for p in packages)
        )

    if within(module, "spinrig.sim"):
        forbid(["spinrig.host", "spinrig.protocol"], "the simulation imports nothing from host or protocol")
    if within(module, "spinrig.protocol"):
        forbid(["spinrig.host", "spinrig.sim"], "protocol imports nothing from host or sim")
        if not within(module, PROTOCOL_GENERATOR):
            forbid([PROTOCOL_GENERATOR], "the protocol's runtime does not import its generator")
    layer = host_layer(module)
    others = {
        "base": ["spinrig.protocol", "spinrig.sim"]
        + [f"spinrig.host.{other}" for other in HOST_LAYERS if other != "base"],
        "device": [
            "spinrig.host.cli",
            "spinrig.host.experiment",
            "spinrig.host.emulator",
            "spinrig.host.view",
            "spinrig.sim",
        ],
        "emulator": ["spinrig.host.cli", "spinrig.host.experiment", "spinrig.host.view", "spinrig.sim"],
        "experiment": ["spinrig.host.cli", "spinrig.host.emulator", "spinrig.host.view"],
        # the live view is fed through device.observer: the drivers never import it
        "view": ["spinrig.host.cli", "spinrig.host.emulator"],
    }
    if layer in others:
        forbid(others[layer], f"host.{layer} may not import that layer")
    if layer != "cli":
        forbid(["click"], "only host.cli imports click")
    return broken


def modules():
    for folder in PACKAGES:
        for path in sorted((ROOT / folder).rglob("*.py")):
            yield path


def test_every_host_module_belongs_to_a_layer():
    stray = [str(path.relative_to(ROOT)) for path in (ROOT / "host").glob("*.py") if path.name != "__init__.py"]
    assert stray == [], "host/ modules live in one of " + ", ".join(HOST_LAYERS)
    assert {p.name for p in (ROOT / "host").iterdir() if (p / "__init__.py").exists()} == set(HOST_LAYERS)


@pytest.mark.parametrize("path", list(modules()), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_crosses_a_layer(path):
    module = module_name(path)
    assert crossings(module, imports(path.read_text(), module, path.name == "__init__.py")) == []


@pytest.mark.parametrize(
    "module, source, rule",
    [
        ("spinrig.sim.model", "def f():\n    import click\n", "only host.cli imports click"),
        ("spinrig.sim.model", "from spinrig.protocol import REQUESTS\n", "the simulation imports nothing"),
        ("spinrig.protocol.codec", "from spinrig.host.base import errors\n", "protocol imports nothing"),
        ("spinrig.protocol.catalog", "from .gen.schema import ConfigKey\n", "runtime does not import its generator"),
        ("spinrig.host.base.text", "import spinrig.host.device.client\n", "host.base may not"),
        (
            "spinrig.host.device.connection",
            "def f():\n    from spinrig.host.emulator.harness import register\n",
            "host.device may not",
        ),
        ("spinrig.host.device.client", "from spinrig.host.cli.exitcodes import USAGE\n", "host.device may not"),
        ("spinrig.host.emulator.harness", "from spinrig.host.experiment import run\n", "host.emulator may not"),
        ("spinrig.host.experiment.run", "from spinrig.host.cli.output import Screen\n", "host.experiment may not"),
        ("spinrig.host.experiment.run", "import click\n", "only host.cli imports click"),
        ("spinrig.host.experiment.run", "from spinrig.host.view.hub import Hub\n", "host.experiment may not"),
        ("spinrig.host.device.spinning", "import spinrig.host.view.feed\n", "host.device may not"),
        ("spinrig.host.view.server", "from spinrig.host.cli.view import announce\n", "host.view may not"),
        ("spinrig.host.view.server", "import click\n", "only host.cli imports click"),
    ],
)
def test_the_checker_catches_a_crossing(module, source, rule):
    found = crossings(module, imports(source, module))
    assert found and all(rule in line for line in found), found


@pytest.mark.parametrize(
    "module, source",
    [
        ("spinrig.host.cli.main", "import click\nfrom spinrig.host.device.connection import RigConnection\n"),
        (
            "spinrig.host.experiment.report",
            "from spinrig.sim import predict_many\nfrom spinrig.host.device import replies\n",
        ),
        ("spinrig.protocol.gen.generate", "from ..catalog import REQUESTS\nfrom . import schema\n"),
        ("spinrig.protocol.catalog", "from . import _tables\n"),
        (
            "spinrig.host.view.session_watch",
            "from spinrig.host.experiment.report import summarise\nfrom spinrig.host.device.replies import Status\n",
        ),
    ],
)
def test_the_checker_lets_the_allowed_directions_pass(module, source):
    assert crossings(module, imports(source, module)) == []
