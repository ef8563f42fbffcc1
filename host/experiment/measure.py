"""Measurements as the essay took them from video, and the notation the operator types.

Spin from a high-speed video of a marked ball: one revolution takes N frames at `fps` frames
per second, so

    spin = fps / N                       (e.g. 240 fps, 24 frames per turn -> 10 Hz)

The essay counted the frames for a QUARTER turn (a marked line going from horizontal to
vertical) and multiplied by 4: spin = fps / (4 N_quarter), so 6 frames -> 10 Hz. Its spins
4.29, 3.75, 6.67, 7.50, 8.57 Hz are 240/56, 240/64, 240/36, 240/32, 240/28 (quarter counts 14,
16, 9, 8, 7).

Distance from a video against a ruler in the same plane: the ruler's reference mark of known
length `ruler_m` spans R pixels, the distance spans P pixels, so distance = P / R * ruler_m.

Entry notation at the `session run` prompts (case-insensitive, spaces ignored):

    distance      3.31   3,31   3.31m   331cm   3310mm   px:1490/ruler:45   (ruler length from --ruler-m)
                  video:PATH   (`rig measure video` on the shot's video: 2nd, 1st bounce and spin)
    spin          -9.6   -9,6   -9.6hz  frames:24   frames:6x4   240/24

A decimal comma is read as a decimal point in these single values (`3,31` is 3.31 m); lists
such as `--spins -12,-7,0` keep the comma as their separator, so no list takes one.

`frames:N` is one revolution in N frames at --fps; `frames:6x4` is the essay's count, 6 frames
per quarter turn times 4; `240/24` is fps / frames written out. A frame count gives the spin's
magnitude and takes the setting's sense (the video shows the rate; the rig knows the direction).
Entries start with a digit, '-', '.' or a unit word, never with s, r or q, which are the
prompts' skip/redo/quit keys.
"""

from __future__ import annotations

import math
import re

from spinrig.host.base.errors import BadInput
from spinrig.host.device.replies import SPIN_LIMIT_HZ

DEFAULT_FPS = 240.0
DEFAULT_RULER_M = 0.10
MAX_DISTANCE_M = 20.0  # nothing this rig launches lands further: a typo or a cm value
SPIN_RANGE_TEXT = f"spin must be between {-SPIN_LIMIT_HZ:g} and {SPIN_LIMIT_HZ:g} Hz"
PER_FRACTIONS = {"rev": 1, "quarter": 4, "half": 2}


class EntryError(BadInput, ValueError):
    """A refused entry (exit 2 where it reaches the command line); the message says why and what
    to type instead."""


def spin_from_frames(frames: float, fps: float = DEFAULT_FPS, per: str = "rev") -> float:
    """Spin in Hz from the frames one revolution (or one quarter/half turn) takes."""
    if per not in PER_FRACTIONS:
        raise EntryError(f"per must be one of {', '.join(PER_FRACTIONS)}, got {per!r}")
    if not frames > 0 or not fps > 0:
        raise EntryError("frames and fps must be positive")
    return fps / (frames * PER_FRACTIONS[per])


def distance_from_pixels(pixels: float, ruler_pixels: float, ruler_m: float = DEFAULT_RULER_M) -> float:
    """Distance in m from its length in pixels and the ruler's reference length in pixels."""
    if not ruler_pixels > 0 or not ruler_m > 0:
        raise EntryError("the ruler's pixel length and its length in m must be positive")
    if pixels < 0:
        raise EntryError("the pixel distance must not be negative")
    return pixels / ruler_pixels * ruler_m


_DECIMAL_COMMA = re.compile(r"([-+]?\d*),(\d+)")


def _number(text: str, what: str) -> float:
    if match := _DECIMAL_COMMA.fullmatch(text):
        text = f"{match[1]}.{match[2]}"
    try:
        value = float(text)
    except ValueError:
        raise EntryError(f"{text!r} is not a number: type the {what}") from None
    if not math.isfinite(value):
        raise EntryError(f"{text!r} is not a finite number: type the {what}")
    return value


_DISTANCE_UNITS = {"": 1.0, "m": 1.0, "cm": 0.01, "mm": 0.001}
_PIXELS = re.compile(r"px:([^/]+)/ruler:(.+)", re.S)
_UNIT = re.compile(r"(.*?)(cm|mm|m)?", re.S)


def parse_distance(text: str, *, ruler_m: float = DEFAULT_RULER_M, what: str = "distance") -> float:
    """Metres from `3.31`, `331cm`, `px:1490/ruler:45`; refuses non-numbers and impossible values."""
    entry = text.strip().lower().replace(" ", "")
    if match := _PIXELS.fullmatch(entry):
        pixels = _number(match[1], "pixel distance after px:")
        ruler = _number(match[2], "ruler's pixel length after ruler:")
        if pixels < 0:
            raise EntryError(f"{what} cannot be negative ({pixels:g} px)")
        value = distance_from_pixels(pixels, ruler, ruler_m)
    else:
        number, unit = _UNIT.fullmatch(entry).groups()
        value = _number(number, f"{what} in m (or 331cm, px:P/ruler:R)") * _DISTANCE_UNITS[unit or ""]
    if value < 0:
        raise EntryError(f"{what} cannot be negative ({value:g} m)")
    if value == 0:
        raise EntryError(f"{what} must be more than 0 m")
    if value > MAX_DISTANCE_M:
        raise EntryError(
            f"{value:g} m is beyond {MAX_DISTANCE_M:g} m, further than this rig reaches: "
            f"type metres (3.31) or give the unit (331cm)"
        )
    return value


VIDEO_PREFIX = "video:"


def video_entry(text: str):
    """The path of a `video:PATH` entry (as typed, quotes removed), or None for any other entry."""
    entry = text.strip()
    if not entry.lower().startswith(VIDEO_PREFIX):
        return None
    path = entry[len(VIDEO_PREFIX) :].strip().strip("'\"")
    if not path:
        raise EntryError("video: needs the path of the shot's video, e.g. video:clips/shot3.mp4")
    return path


_FRAMES = re.compile(r"frames:([^x]+)(?:x(.+))?")
_RATIO = re.compile(r"([^/]+)/([^/]+)")
_HZ = re.compile(r"(.*?)(hz)?", re.S)


def parse_spin(text: str, *, setting_hz: float, fps: float = DEFAULT_FPS) -> float:
    """Hz from `-9.6`, or video frames: `frames:24`, `frames:6x4` (per quarter turn x 4), `240/24`.

    A frame count gives a magnitude and takes the setting's sense. A typed number must have the
    setting's sign; every value must lie in the rig's range.
    """
    entry = text.strip().lower().replace(" ", "")
    counted = _FRAMES.fullmatch(entry) or _RATIO.fullmatch(entry)
    if counted:
        if entry.startswith("frames:"):
            frames = _number(counted[1], "frame count after frames:")
            times = _number(counted[2], "multiplier after x (frames:6x4)") if counted[2] else 1.0
            rate = fps
        else:
            rate = _number(counted[1], "frame rate before / (240/24)")
            frames, times = _number(counted[2], "frame count after / (240/24)"), 1.0
        if not frames > 0 or not times > 0 or not rate > 0:
            raise EntryError(f"frame counts and rates must be positive, got {text.strip()!r}")
        value = math.copysign(spin_from_frames(frames * times, rate), setting_hz if setting_hz else 1.0)
    else:
        value = _number(_HZ.fullmatch(entry)[1], "spin in Hz (or frames:N, frames:6x4, 240/24)")
        if setting_hz and value and math.copysign(1.0, value) != math.copysign(1.0, setting_hz):
            sense = "backspin, negative" if setting_hz < 0 else "topspin, positive"
            raise EntryError(f"{value:g} Hz has the wrong sign for the {setting_hz:g} Hz setting ({sense})")
    if abs(value) > SPIN_LIMIT_HZ:
        raise EntryError(f"{value:.2f} Hz is out of range: {SPIN_RANGE_TEXT}")
    return value
