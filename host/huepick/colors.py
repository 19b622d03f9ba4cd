"""Colour ranges in OpenCV's HSV space (H 0..179, S and V 0..255).

A range is written ``H1-H2,S1-S2,V1-V2``, e.g. ``100-130,120-255,70-255``.
Hue is a circle: when H1 > H2 the range wraps through 0, so red is
``170-8,...`` and becomes two ``cv2.inRange`` intervals, [170, 179] and [0, 8].
A single ``H1-H2`` is accepted too and keeps the default S and V limits.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass
from typing import List, Tuple

HUE_PERIOD = 180  # OpenCV stores hue as degrees / 2 so that it fits a byte
DEFAULT_SATURATION = (100, 255)
DEFAULT_VALUE = (60, 255)


class ColorError(ValueError):
    """A colour name or range that cannot be used."""


@dataclass(frozen=True)
class ColorRange:
    """An HSV box; ``hue_lo > hue_hi`` means the hue range wraps through 0."""

    name: str
    hue_lo: int
    hue_hi: int
    sat_lo: int = DEFAULT_SATURATION[0]
    sat_hi: int = DEFAULT_SATURATION[1]
    val_lo: int = DEFAULT_VALUE[0]
    val_hi: int = DEFAULT_VALUE[1]

    def __post_init__(self):
        for label, value, top in (
            ("hue", self.hue_lo, HUE_PERIOD - 1), ("hue", self.hue_hi, HUE_PERIOD - 1),
            ("saturation", self.sat_lo, 255), ("saturation", self.sat_hi, 255),
            ("value", self.val_lo, 255), ("value", self.val_hi, 255),
        ):
            if not 0 <= value <= top:
                raise ColorError(f"{label} {value} of colour {self.name!r} is outside 0..{top}")
        if self.sat_lo > self.sat_hi or self.val_lo > self.val_hi:
            raise ColorError(f"colour {self.name!r}: saturation and value ranges must be low-high")

    @property
    def wraps(self) -> bool:
        return self.hue_lo > self.hue_hi

    def intervals(self) -> List[Tuple[Tuple[int, int, int], Tuple[int, int, int]]]:
        """The (lower, upper) bounds to pass to ``cv2.inRange``: one, or two for a wrapping hue."""
        hue_pieces = ([(self.hue_lo, HUE_PERIOD - 1), (0, self.hue_hi)] if self.wraps
                      else [(self.hue_lo, self.hue_hi)])
        return [((lo, self.sat_lo, self.val_lo), (hi, self.sat_hi, self.val_hi))
                for lo, hi in hue_pieces]

    def central_hue(self) -> float:
        span = (self.hue_hi - self.hue_lo) % HUE_PERIOD
        return (self.hue_lo + span / 2.0) % HUE_PERIOD

    def swatch_bgr(self, saturation: int = 220, value: int = 210) -> Tuple[int, int, int]:
        """A representative BGR colour inside this range (for drawing and the synthetic camera)."""
        saturation = min(max(saturation, self.sat_lo), self.sat_hi)
        value = min(max(value, self.val_lo), self.val_hi)
        r, g, b = colorsys.hsv_to_rgb(self.central_hue() / HUE_PERIOD, saturation / 255.0, value / 255.0)
        return int(round(b * 255)), int(round(g * 255)), int(round(r * 255))

    def spec(self) -> str:
        """The range in the command-line syntax, e.g. ``170-8,100-255,60-255``."""
        return (f"{self.hue_lo}-{self.hue_hi},{self.sat_lo}-{self.sat_hi},"
                f"{self.val_lo}-{self.val_hi}")


# Hue centres follow the usual colour wheel; the limits leave gaps between
# neighbours so that an orange object is not also reported as red or yellow.
NAMED_COLORS = {
    "red": ColorRange("red", 170, 8),
    "orange": ColorRange("orange", 10, 22),
    "yellow": ColorRange("yellow", 24, 36),
    "green": ColorRange("green", 40, 80),
    "cyan": ColorRange("cyan", 84, 98),
    "blue": ColorRange("blue", 100, 128),
    "purple": ColorRange("purple", 130, 150),
    "magenta": ColorRange("magenta", 152, 168),
}


def _parse_pair(text: str, what: str, name: str) -> Tuple[int, int]:
    parts = text.split("-")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ColorError(f"colour {name!r}: {what} must look like LOW-HIGH, got {text!r}")
    return int(parts[0]), int(parts[1])


def parse_color(spec: str) -> ColorRange:
    """A named colour (``red``, ``blue``, ...) or an explicit range ``H1-H2[,S1-S2,V1-V2]``."""
    key = spec.strip().lower()
    if key in NAMED_COLORS:
        return NAMED_COLORS[key]
    if not key or not key[0].isdigit():
        raise ColorError(f"unknown colour {spec!r}; use one of {', '.join(NAMED_COLORS)} "
                         "or a range like 100-130,120-255,70-255 (find one with `huepick tune`)")
    fields = key.split(",")
    if len(fields) not in (1, 3):
        raise ColorError(f"colour range {spec!r} needs H1-H2 or H1-H2,S1-S2,V1-V2")
    hue = _parse_pair(fields[0], "hue", spec)
    sat = _parse_pair(fields[1], "saturation", spec) if len(fields) == 3 else DEFAULT_SATURATION
    val = _parse_pair(fields[2], "value", spec) if len(fields) == 3 else DEFAULT_VALUE
    return ColorRange(key, hue[0], hue[1], sat[0], sat[1], val[0], val[1])


def parse_colors(specs: str) -> List[ColorRange]:
    """Several colours separated by ``+`` or ``;`` (commas belong to explicit ranges)."""
    pieces = [p for p in specs.replace(";", "+").split("+") if p.strip()]
    if not pieces:
        raise ColorError("no colour given; use e.g. --color red or --color red+blue")
    return [parse_color(p) for p in pieces]
