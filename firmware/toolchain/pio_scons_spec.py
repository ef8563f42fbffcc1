"""Prints "<tool-scons version> <SCons package dir>" after checking that the installed scons
is the one this PlatformIO core asks for. PlatformIO versions its tool-scons package as
X.(X*10000 + Y*100 + Z).0 for scons X.Y.Z, so scons 4.11.1 is tool-scons 4.41101.0."""

import os
import sys

import SCons
from platformio.dependencies import get_core_dependencies
from semantic_version import SimpleSpec, Version

wanted = get_core_dependencies()["tool-scons"]
x, y, z = (int(p) for p in SCons.__version__.split(".")[:3])
as_package = Version(f"{x}.{x * 10000 + y * 100 + z}.0")
if not SimpleSpec(wanted).match(as_package):
    print(
        f"scons {SCons.__version__} (tool-scons {as_package}) does not satisfy this PlatformIO's "
        f"tool-scons {wanted}: pin the matching scons in pyproject.toml's 'firmware' extra"
    )
    sys.exit(1)
print(as_package, os.path.dirname(SCons.__file__))
