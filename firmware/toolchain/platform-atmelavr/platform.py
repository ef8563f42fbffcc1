"""Offline stand-in for PlatformIO's atmelavr platform (Debian toolchain wrapped as packages)."""

from platformio.public import PlatformBase


class AtmelavrPlatform(PlatformBase):
    """PlatformIO looks this class up by name: it must be called exactly AtmelavrPlatform."""
