"""Suggest an HSV range from a region of an image (headless OpenCV has no trackbars).

    suggestion = suggest_range(image, (x, y, w, h))
    print(suggestion.color.spec())      # e.g. 171-6,118-255,96-255

Hue is circular, so its spread is measured around the region's circular mean
hue: a red object whose pixels sit at 178 and 2 gives the wrapping range 174-6,
not 2-178. Saturation and value get generous lower limits (shadows, lighting
gradients) and no upper limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import cv2
import numpy as np

from .colors import HUE_PERIOD, ColorRange
from .detect import color_mask

PERCENTILE = 2.0            # ignore this share of outliers on each side
SATURATION_SLACK = 40
VALUE_SLACK = 60


@dataclass
class Suggestion:
    color: ColorRange
    inside: float     # share of the region's pixels that the range matches
    outside: float    # share of the other pixels that it matches too


def circular_mean_hue(hue: np.ndarray) -> float:
    angle = hue.astype(np.float64) * (2 * np.pi / HUE_PERIOD)
    mean = np.arctan2(np.sin(angle).mean(), np.cos(angle).mean())
    hue = float(mean * HUE_PERIOD / (2 * np.pi)) % HUE_PERIOD
    return 0.0 if hue > HUE_PERIOD - 1e-9 else hue  # -0.0 % 180 would give 180


def suggest_range(image: np.ndarray, roi: Tuple[int, int, int, int], margin: int = 8,
                  name: str = "tuned") -> Suggestion:
    x, y, w, h = roi
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    region = hsv[y:y + h, x:x + w].reshape(-1, 3)
    if region.size == 0:
        raise ValueError("the region is empty")
    mean = circular_mean_hue(region[:, 0])
    half = HUE_PERIOD / 2
    offset = (region[:, 0].astype(np.float64) - mean + half) % HUE_PERIOD  # mean lands on 90
    lo = max(np.percentile(offset, PERCENTILE) - margin, 0.0)
    hi = min(np.percentile(offset, 100 - PERCENTILE) + margin, HUE_PERIOD - 1.0)
    hue_lo = int(np.floor(lo + mean - half)) % HUE_PERIOD
    hue_hi = int(np.ceil(hi + mean - half)) % HUE_PERIOD
    sat_lo = int(max(np.percentile(region[:, 1], PERCENTILE) - SATURATION_SLACK, 0))
    val_lo = int(max(np.percentile(region[:, 2], PERCENTILE) - VALUE_SLACK, 0))
    color = ColorRange(name, hue_lo, hue_hi, sat_lo, 255, val_lo, 255)
    mask = color_mask(hsv, color) > 0
    inside = float(mask[y:y + h, x:x + w].mean())
    total = mask.size - w * h
    outside = float((mask.sum() - mask[y:y + h, x:x + w].sum()) / total) if total else 0.0
    return Suggestion(color, inside, outside)
