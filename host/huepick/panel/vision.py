"""The panel's camera loop: frames -> detection -> world positions -> annotated JPEGs.

One thread reads the camera, detects the configured colours, projects what it finds
onto the table and draws the calibrated geometry over the frame (arm base, reach,
plates, world axes, the arm's chain as the firmware reports it). Every frame is kept
as two JPEGs, the annotated view and the mask of the colours, for the MJPEG streams.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, Iterator, List, Optional, Tuple

import cv2
import numpy as np

from .. import arm
from ..calib import CalibrationError, check_frame_size
from ..camera import Board, CameraModel
from ..colors import ColorRange
from ..detect import Detector, annotate, clean_mask, color_mask
from ..project import ProjectionError, TableProjector
from ..tune import suggest_range
from .controller import joint_angles, plates_of

FRAME_RATE = 30.0          # frames/s the loop aims for; a camera that is slower sets its own pace
JPEG_QUALITY = 80
MAX_PER_COLOR = 8          # objects of one colour reported per frame
PLATE_RADIUS_MM = 30.0     # an object this near a plate's centre is on it: sorted, not picked again
MASK_OPENING = 2           # px of the half-size mask: the detector's 3 px opening at full size
TUNE_RADIUS_PX = 6         # half side of the region a "tune" click measures
AXIS_MM = 50.0
ARM_KEYS = ("arm_x", "arm_y", "arm_yaw", "base_h", "L1", "L2", "L3")   # what drawing the arm takes
REACH_POINTS = 96

PLATE_BGR = (40, 60, 140)
REACH_BGR = (200, 120, 0)
ARM_BGR = (30, 30, 30)
MARK_BGR = (255, 0, 255)


class CameraFeed:
    """Frames of an ``open_source`` iterator; a still image or a finished video stays on its last frame."""

    def __init__(self, frames: Iterator):
        self._frames = frames
        self._last: Optional[np.ndarray] = None
        self.ended = False

    def read(self) -> Optional[np.ndarray]:
        if not self.ended:
            frame = next(self._frames, None)
            if frame is None:
                self.ended = True
            else:
                self._last = frame.image
        return self._last


@dataclass
class View:
    """One processed frame."""

    index: int
    frame: np.ndarray
    objects: List[dict]
    jpeg: bytes
    mask_jpeg: bytes
    problem: Optional[str] = None      # why the frame has no world positions, when it has none
    time: float = field(default_factory=time.monotonic)


def _pixels(model: CameraModel, points) -> np.ndarray:
    """Integer pixels of world points (N, 3) or (N, 2) on the table, in one projection."""
    points = np.asarray(points, dtype=np.float64).reshape(len(points), -1)
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    return np.round(model.project(points)).astype(np.int32)


def _circle(x: float, y: float, radius: float, count: int) -> np.ndarray:
    angles = np.linspace(0, 2 * math.pi, count, endpoint=False)
    return np.column_stack([x + radius * np.cos(angles), y + radius * np.sin(angles)])


def draw_geometry(canvas: np.ndarray, model: CameraModel, settings: dict, status: Optional[dict]) -> None:
    """Arm base, reach circle, plates, world axes and the arm's chain, through the calibration."""
    origin, *ends = (tuple(p) for p in _pixels(model, [(0, 0, 0), (AXIS_MM, 0, 0), (0, AXIS_MM, 0), (0, 0, AXIS_MM)]))
    for end, colour, label in zip(ends, ((0, 0, 255), (0, 200, 0), (255, 0, 0)), "xyz"):
        cv2.arrowedLine(canvas, origin, end, colour, 2, cv2.LINE_AA, tipLength=0.15)
        cv2.putText(canvas, label, end, cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv2.LINE_AA)
    for number, (px, py) in plates_of(settings).items():
        rim = _pixels(model, _circle(px, py, PLATE_RADIUS_MM, 48))
        cv2.polylines(canvas, [rim], True, PLATE_BGR, 2, cv2.LINE_AA)
        u, v = _pixels(model, [(px, py)])[0]
        cv2.putText(canvas, f"plate {number}", (int(u) - 26, int(v) + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.42,
                    PLATE_BGR, 1, cv2.LINE_AA)
    if not all(key in settings for key in ARM_KEYS):
        return  # a firmware that reports no arm geometry: the frame goes on without the arm
    base_x, base_y = settings["arm_x"], settings["arm_y"]
    reach = settings["L1"] + settings["L2"] + settings["L3"]
    cv2.polylines(canvas, [_pixels(model, _circle(base_x, base_y, reach, REACH_POINTS))], True, REACH_BGR, 1,
                  cv2.LINE_AA)
    base = tuple(int(c) for c in _pixels(model, [(base_x, base_y)])[0])
    cv2.drawMarker(canvas, base, (0, 0, 0), cv2.MARKER_SQUARE, 14, 2)
    cv2.putText(canvas, "arm base", (base[0] + 10, base[1] + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                (0, 0, 0), 1, cv2.LINE_AA)
    if status and status.get("angles"):
        chain = arm.chain_points(settings, joint_angles(status))
        points = _pixels(model, [chain[name] for name in arm.CHAIN_POINTS])
        cv2.polylines(canvas, [points], False, ARM_BGR, 3, cv2.LINE_AA)
        for point in points[1:-1]:
            cv2.circle(canvas, tuple(int(c) for c in point), 4, (255, 255, 255), -1, cv2.LINE_AA)
        cv2.drawMarker(canvas, tuple(int(c) for c in points[-1]), (0, 0, 255), cv2.MARKER_TRIANGLE_DOWN, 12, 2)


class Vision:
    """Runs the camera loop on its own thread; the latest ``View`` is always at hand."""

    def __init__(self, feed, model: Optional[CameraModel], colors: Dict[str, ColorRange],
                 arm_state: Callable[[], Tuple[dict, Optional[dict]]], frame_rate: float = FRAME_RATE):
        self.feed = feed
        self.model = model
        self.projector = TableProjector(model) if model is not None and model.has_pose else None
        self.marks: List[List[float]] = []                # world points the wizard asks to touch
        self.coverage_points: Optional[np.ndarray] = None  # board corners of the captured views, px
        self.colors = dict(colors)          # name -> range; edited by the HSV sliders
        self.arm_state = arm_state          # () -> (settings, latest status)
        self.frame_rate = frame_rate
        self.view: Optional[View] = None
        self._new_view = threading.Condition()
        self._closing = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.frame_times: List[float] = []  # of the last frames, for the frames/s shown
        self.error: Optional[str] = None     # what is wrong with the latest frame, if anything

    # -- life -------------------------------------------------------------
    def start(self) -> "Vision":
        self._thread = threading.Thread(target=self._loop, name="vision", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._closing.set()
        if self._thread:
            self._thread.join(timeout=2)

    @property
    def closed(self) -> bool:
        return self._closing.is_set()

    def wait_newer(self, index: int, timeout: float) -> Optional[View]:
        """The first view after ``index``, or None after ``timeout`` s."""
        with self._new_view:
            self._new_view.wait_for(lambda: self.view is not None and self.view.index > index or
                                    self._closing.is_set(), timeout)
            view = self.view
        return view if view is not None and view.index > index else None

    def set_model(self, model: CameraModel) -> None:
        self.model = model
        self.projector = TableProjector(model) if model.has_pose else None

    # -- colours ----------------------------------------------------------
    def set_color(self, color: ColorRange) -> None:
        self.colors = {**self.colors, color.name: color}

    def suggest(self, u: float, v: float, name: str):
        """The ``tune`` suggestion for the object around pixel (u, v) of the latest frame."""
        view = self.view
        if view is None:
            raise ValueError("no camera frame yet")
        height, width = view.frame.shape[:2]
        r = TUNE_RADIUS_PX
        x, y = int(round(u)) - r, int(round(v)) - r
        if x < 0 or y < 0 or x + 2 * r + 1 > width or y + 2 * r + 1 > height:
            raise ValueError(f"pixel ({u:.0f}, {v:.0f}) is too near the edge of the {width}x{height} image")
        return suggest_range(view.frame, (x, y, 2 * r + 1, 2 * r + 1), name=name)

    # -- the loop ---------------------------------------------------------
    def _objects(self, detections, projector: Optional[TableProjector],
                 plates: Dict[int, List[float]]) -> Tuple[List[dict], list]:
        objects, worlds = [], []
        for detection in detections:
            world = None
            if detection.found and projector is not None:
                try:
                    world = projector.locate(detection)
                except ProjectionError:
                    world = None
            worlds.append(world)
            if not detection.found:
                continue
            record = {"color": detection.color,
                      "pixel": [round(detection.pixel[0], 1), round(detection.pixel[1], 1)],
                      "bbox": list(detection.bbox),
                      "world": [round(world[0], 1), round(world[1], 1)] if world else None}
            record["on_plate"] = next((n for n, (px, py) in plates.items() if world and
                                       math.hypot(world[0] - px, world[1] - py) <= PLATE_RADIUS_MM), None)
            objects.append(record)
        return objects, worlds

    def _projector_for(self, frame: np.ndarray) -> Tuple[Optional[TableProjector], Optional[str]]:
        """The projector, when the frame has the calibrated size (else its pixels mean other rays)."""
        if self.projector is None:
            return None, None
        try:
            check_frame_size(frame, self.model, "the camera's frame")
        except CalibrationError as error:
            return None, str(error)
        return self.projector, None

    def process(self, frame: np.ndarray, index: int) -> View:
        settings, status = self.arm_state()
        projector, problem = self._projector_for(frame)
        colors = list(self.colors.values())
        detections = Detector(colors).detect(frame, max_objects=MAX_PER_COLOR) if colors else []
        objects, worlds = self._objects(detections, projector, plates_of(settings))
        canvas = annotate(frame, detections, None, worlds)
        if projector is not None:
            draw_geometry(canvas, self.model, settings, status)
            for number, centre in enumerate(_pixels(self.model, self.marks) if self.marks else []):
                centre = (int(centre[0]), int(centre[1]))
                cv2.circle(canvas, centre, 9, MARK_BGR, 2, cv2.LINE_AA)
                cv2.putText(canvas, str(number), (centre[0] + 10, centre[1] - 8), cv2.FONT_HERSHEY_SIMPLEX,
                            0.6, MARK_BGR, 2, cv2.LINE_AA)
        if self.coverage_points is not None:
            for u, v in self.coverage_points:
                cv2.circle(canvas, (int(u), int(v)), 2, MARK_BGR, -1)
        now = time.monotonic()
        self.frame_times = [t for t in self.frame_times if now - t < 1.0] + [now]
        cv2.putText(canvas, f"frame {index}  {len(self.frame_times)} fps", (8, canvas.shape[0] - 8),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        # the mask is shown at half the frame's size, so it is made at that size
        height, width = frame.shape[:2]
        hsv = cv2.cvtColor(cv2.resize(frame, (width // 2, height // 2), interpolation=cv2.INTER_AREA),
                           cv2.COLOR_BGR2HSV)
        mask = np.zeros(hsv.shape[:2], np.uint8)
        for color in colors:
            mask |= clean_mask(color_mask(hsv, color), MASK_OPENING)
        quality = [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY]
        return View(index, frame, objects, cv2.imencode(".jpg", canvas, quality)[1].tobytes(),
                    cv2.imencode(".jpg", mask, quality)[1].tobytes(), problem)

    def _loop(self) -> None:
        index = 0
        period = 1.0 / self.frame_rate
        next_time = time.monotonic()
        while not self._closing.is_set():
            try:
                frame = self.feed.read()
                view = None if frame is None else self.process(frame, index + 1)
                self.error = view.problem if view else None
            except Exception as error:  # the panel keeps running; the page shows why frames stopped
                self.error = f"{type(error).__name__}: {error}"
                view = None
            if view is not None:
                index = view.index
                with self._new_view:
                    self.view = view
                    self._new_view.notify_all()
            # a late frame is made up for by the next ones, but a long stall is not caught up
            next_time = max(next_time + period, time.monotonic() - period)
            self._closing.wait(max(0.0, next_time - time.monotonic()))
