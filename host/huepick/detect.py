"""Find coloured objects in a BGR frame (paper, section II).

    detector = Detector([parse_color("red")])
    [red] = detector.detect(frame)          # one Detection per colour
    if red.found: print(red.pixel, red.bbox, red.area)

Steps per colour: BGR -> HSV, ``cv2.inRange`` (two hue intervals for red,
whose hue wraps at 180), morphological opening to remove specks, external
contours, the largest ones above ``min_area``. The reported centre is the
contour's centroid from its moments (default, robust to ragged outlines) or,
as in the paper, the crossing of the bounding rectangle's diagonals.

Speed: with ``scale=2`` (default) the whole frame is thresholded at half
resolution only to find candidate blobs; each candidate is then measured
again at full resolution inside its padded bounding box, so centre, box and
area are full-resolution results at a fraction of the cost.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import cv2
import numpy as np

from .colors import ColorRange

CENTER_CENTROID = "centroid"
CENTER_BBOX = "bbox"

DEFAULT_MIN_AREA = 80.0      # px at full resolution; a 640x480 view of a 20 mm token is ~1000 px
DEFAULT_OPENING = 3          # kernel side in px; removes specks and 1-px threads
DEFAULT_SCALE = 2            # coarse pass downscale factor (1 = single full-resolution pass)
ROI_MARGIN = 6               # px around a coarse candidate, covers the coarse pass's rounding


@dataclass
class Detection:
    """One object of one colour, or a "not found" with its reason."""

    color: str
    found: bool
    pixel: Optional[Tuple[float, float]] = None      # the chosen centre (u, v) in px
    centroid: Optional[Tuple[float, float]] = None
    bbox_center: Optional[Tuple[float, float]] = None
    bbox: Optional[Tuple[int, int, int, int]] = None  # x, y, w, h
    area: float = 0.0
    contour: Optional[np.ndarray] = field(default=None, repr=False)
    reason: str = ""
    center: str = CENTER_CENTROID                       # how ``pixel`` was chosen
    at_border: bool = False                             # cut by the image edge: centre unreliable

    def to_dict(self) -> dict:
        if not self.found:
            return {"color": self.color, "found": False, "reason": self.reason}
        return {
            "color": self.color, "found": True,
            "pixel": [round(self.pixel[0], 2), round(self.pixel[1], 2)],
            "bbox": list(self.bbox), "area": round(self.area, 1), "at_border": self.at_border,
        }


def color_mask(hsv: np.ndarray, color: ColorRange) -> np.ndarray:
    """255 where the HSV image lies inside ``color`` (both hue pieces for a wrapping range)."""
    (lo, hi), *rest = color.intervals()
    mask = cv2.inRange(hsv, lo, hi)
    for lo, hi in rest:
        mask |= cv2.inRange(hsv, lo, hi)
    return mask


def clean_mask(mask: np.ndarray, opening: int) -> np.ndarray:
    if opening <= 1:
        return mask
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (opening, opening))
    return cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)


def external_contours(mask: np.ndarray) -> Sequence[np.ndarray]:
    # [-2] picks the contours on both the 3-tuple (OpenCV 3) and 2-tuple APIs
    return cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)[-2]


def measure_contour(contour: np.ndarray, color: str, center: str) -> Detection:
    """Centre, box and area of one contour in the frame's pixel coordinates."""
    moments = cv2.moments(contour)
    x, y, w, h = cv2.boundingRect(contour)
    # pixel indices are pixel centres, so the diagonals cross at x + (w - 1) / 2
    bbox_center = (x + (w - 1) / 2.0, y + (h - 1) / 2.0)
    if moments["m00"] > 0:
        centroid = (moments["m10"] / moments["m00"], moments["m01"] / moments["m00"])
    else:  # a degenerate (line-like) contour has no area; its box centre is all we have
        centroid = bbox_center
    return Detection(
        color=color, found=True,
        pixel=centroid if center == CENTER_CENTROID else bbox_center,
        centroid=centroid, bbox_center=bbox_center, bbox=(x, y, w, h),
        area=float(max(moments["m00"], 0.0)), contour=contour, center=center,
    )


def _check_frame(frame: np.ndarray) -> None:
    if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError("expected a BGR image of shape (height, width, 3)")
    if frame.dtype != np.uint8:
        raise ValueError(f"expected an 8-bit BGR image, got dtype {frame.dtype}")


class Detector:
    """Detects objects of several colours in one pass over each frame."""

    def __init__(self, colors: Sequence[ColorRange], min_area: float = DEFAULT_MIN_AREA,
                 opening: int = DEFAULT_OPENING, center: str = CENTER_CENTROID,
                 scale: int = DEFAULT_SCALE):
        if not colors:
            raise ValueError("Detector needs at least one colour")
        if center not in (CENTER_CENTROID, CENTER_BBOX):
            raise ValueError(f"center must be {CENTER_CENTROID!r} or {CENTER_BBOX!r}")
        if scale < 1:
            raise ValueError("scale must be 1 or more")
        self.colors = list(colors)
        self.min_area = float(min_area)
        self.opening = int(opening)
        self.center = center
        self.scale = int(scale)

    # -- public -----------------------------------------------------------
    def detect(self, frame: np.ndarray, max_objects: int = 1) -> List[Detection]:
        """For each colour, its ``max_objects`` largest objects, largest first.

        A colour with nothing above ``min_area`` yields exactly one Detection
        with ``found=False`` and a reason; a colour never yields a guess.
        """
        _check_frame(frame)
        if self.scale == 1:
            hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
            return [d for color in self.colors
                    for d in self._full_resolution(hsv, color, max_objects)]
        height, width = frame.shape[:2]
        small = cv2.resize(frame, (width // self.scale, height // self.scale),
                           interpolation=cv2.INTER_NEAREST)
        small_hsv = cv2.cvtColor(small, cv2.COLOR_BGR2HSV)
        results: List[Detection] = []
        for color in self.colors:
            results.extend(self._coarse_to_fine(frame, small_hsv, color, max_objects))
        return results

    def mask(self, frame: np.ndarray, color: ColorRange) -> np.ndarray:
        """The cleaned full-resolution mask for one colour (for annotation and tuning)."""
        _check_frame(frame)
        hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
        return clean_mask(color_mask(hsv, color), self.opening)

    # -- internals --------------------------------------------------------
    def _not_found(self, color: ColorRange, largest_area: float, raw_pixels: int) -> Detection:
        if raw_pixels == 0:
            reason = "no pixels of this colour"
        elif largest_area <= 0:
            reason = f"only specks: {raw_pixels} scattered pixel(s), no blob survives the clean-up"
        else:
            reason = (f"only specks: largest blob {largest_area:.0f} px is below "
                      f"the minimum area {self.min_area:.0f} px")
        return Detection(color=color.name, found=False, reason=reason)

    def _select(self, contours, color: ColorRange, max_objects: int, largest_area: float,
                raw_pixels: int, size: Tuple[int, int]) -> List[Detection]:
        width, height = size
        measured = [measure_contour(c, color.name, self.center) for c in contours]
        kept = sorted((d for d in measured if d.area >= self.min_area),
                      key=lambda d: d.area, reverse=True)[:max_objects]
        for detection in kept:
            x, y, w, h = detection.bbox
            detection.at_border = x <= 0 or y <= 0 or x + w >= width or y + h >= height
        if not kept:
            largest = max([largest_area] + [d.area for d in measured])
            return [self._not_found(color, largest, raw_pixels)]
        return kept

    def _full_resolution(self, hsv, color, max_objects) -> List[Detection]:
        raw = color_mask(hsv, color)
        contours = external_contours(clean_mask(raw, self.opening))
        return self._select(contours, color, max_objects, 0.0, cv2.countNonZero(raw),
                            (hsv.shape[1], hsv.shape[0]))

    def _coarse_to_fine(self, frame, small_hsv, color, max_objects) -> List[Detection]:
        raw = color_mask(small_hsv, color)
        coarse = external_contours(clean_mask(raw, self.opening))
        if not coarse:
            return [self._not_found(color, 0.0, cv2.countNonZero(raw))]
        scale2 = self.scale * self.scale
        coarse_areas = [cv2.contourArea(c) * scale2 for c in coarse]
        # Coarse areas are rough, so keep generous candidates and let the
        # full-resolution measurement decide.
        order = np.argsort(coarse_areas)[::-1][: max(2 * max_objects, max_objects + 2)]
        candidates = [coarse[i] for i in order if coarse_areas[i] >= 0.3 * self.min_area]
        height, width = frame.shape[:2]
        contours = []
        claimed: List[Tuple[int, int, int, int]] = []
        for candidate in candidates:
            x, y, w, h = cv2.boundingRect(candidate)
            x0 = max(x * self.scale - ROI_MARGIN, 0)
            y0 = max(y * self.scale - ROI_MARGIN, 0)
            x1 = min((x + w) * self.scale + ROI_MARGIN, width)
            y1 = min((y + h) * self.scale + ROI_MARGIN, height)
            if any(cx0 <= x0 and cy0 <= y0 and x1 <= cx1 and y1 <= cy1
                   for cx0, cy0, cx1, cy1 in claimed):
                continue  # already measured inside a larger candidate's box
            claimed.append((x0, y0, x1, y1))
            roi_hsv = cv2.cvtColor(frame[y0:y1, x0:x1], cv2.COLOR_BGR2HSV)
            roi_contours = external_contours(clean_mask(color_mask(roi_hsv, color), self.opening))
            if roi_contours:
                best = max(roi_contours, key=cv2.contourArea)
                best = best + np.array([[[x0, y0]]], dtype=best.dtype)
                # two coarse pieces of one object lead to the same full-resolution outline
                if all(cv2.boundingRect(best) != cv2.boundingRect(c) for c in contours):
                    contours.append(best)
        return self._select(contours, color, max_objects, max(coarse_areas), cv2.countNonZero(raw),
                            (width, height))


def annotate(frame: np.ndarray, detections: Sequence[Detection], mask: Optional[np.ndarray] = None,
             worlds: Optional[Sequence[Optional[Tuple[float, float]]]] = None) -> np.ndarray:
    """The frame with boxes, centres and world coordinates, and the mask beside it."""
    canvas = frame.copy()
    worlds = list(worlds) if worlds is not None else [None] * len(detections)
    line = 0
    for detection, world in zip(detections, worlds):
        if not detection.found:
            cv2.putText(canvas, f"{detection.color}: not found", (8, 20 + 20 * line),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 255), 1, cv2.LINE_AA)
            line += 1
            continue
        x, y, w, h = detection.bbox
        cv2.rectangle(canvas, (x, y), (x + w - 1, y + h - 1), (0, 255, 0), 1)
        cv2.line(canvas, (x, y), (x + w - 1, y + h - 1), (0, 200, 0), 1)  # the paper's diagonals
        cv2.line(canvas, (x + w - 1, y), (x, y + h - 1), (0, 200, 0), 1)
        u, v = detection.pixel
        cv2.drawMarker(canvas, (int(round(u)), int(round(v))), (255, 255, 255),
                       cv2.MARKER_CROSS, 12, 2)
        label = f"{detection.color} ({u:.1f}, {v:.1f}) px"
        if world is not None:
            label = f"{detection.color} X={world[0]:.1f} Y={world[1]:.1f} mm"
        (text_width, _), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
        text_x = int(np.clip(x, 2, max(canvas.shape[1] - text_width - 2, 2)))
        cv2.putText(canvas, label, (text_x, max(y - 6, 14)), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    (255, 255, 255), 1, cv2.LINE_AA)
    if mask is None:
        return canvas
    return np.hstack([canvas, cv2.cvtColor(mask, cv2.COLOR_GRAY2BGR)])
