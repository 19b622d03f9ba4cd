"""Frame sources for the command line: ``SRC`` is a camera index, a video file, an image
file, a folder or glob of images, or ``synthetic``.

Every source yields ``Frame`` objects (index, name, BGR image, ground truth or None).
``synthetic`` means a different scene depending on the command: free-floating
chessboard views (calibrate), the board lying on the table (locate-table),
coloured tokens on the table that are moved now and then (detect, run), or
tokens that stay put until the arm carries them away (run --sort).
"""

from __future__ import annotations

import contextlib
import glob
import os
from dataclasses import dataclass
from typing import Iterator, List, Optional, Sequence, Tuple

import cv2
import numpy as np

from .camera import Board
from .synthetic import ArmScene, SceneFeed, SyntheticCamera, default_camera, random_objects

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm")
SYNTHETIC = "synthetic"
SYNTHETIC_BOARD_VIEWS = 16    # enough for a stable calibration, rendered in ~2 s
SYNTHETIC_HOLD = 12           # frames a synthetic scene stays still before its tokens move
SORT_TOKENS = 2               # tokens of each colour on the synthetic table to sort
SORT_REACH = 120.0            # mm from the world origin: clear of the plates around it


class SourceError(RuntimeError):
    """A source that cannot be opened; the message lists what SRC may be."""


@dataclass
class Frame:
    index: int
    name: str
    image: np.ndarray
    truth: Optional[object] = None   # synthetic.GroundTruth for synthetic frames


def _source_help(spec: str) -> str:
    return (f"cannot open source {spec!r}: use a camera index (0), a video file, an image, "
            "a folder or a quoted glob like 'views/*.png', or 'synthetic'")


def _image_files(spec: str) -> List[str]:
    if os.path.isdir(spec):
        candidates = [os.path.join(spec, name) for name in os.listdir(spec)]
    elif any(ch in spec for ch in "*?["):
        candidates = glob.glob(spec)
    elif os.path.isfile(spec) and spec.lower().endswith(IMAGE_EXTENSIONS):
        candidates = [spec]
    else:
        return []
    return sorted(p for p in candidates if p.lower().endswith(IMAGE_EXTENSIONS))


def _read_images(paths: Sequence[str]) -> Iterator[Frame]:
    for index, path in enumerate(paths):
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        if image is None:
            raise SourceError(f"{path} is not a readable image")
        yield Frame(index, os.path.basename(path), image)


def _read_capture(capture, name: str, limit: int) -> Iterator[Frame]:
    index = 0
    try:
        while not limit or index < limit:
            ok, image = capture.read()
            if not ok:
                return
            yield Frame(index, f"{name}#{index}", image)
            index += 1
    finally:
        capture.release()


def synthetic_board_views(board: Board, count: int = SYNTHETIC_BOARD_VIEWS, seed: int = 0):
    camera = SyntheticCamera(default_camera(), supersample=2, seed=seed)
    for index, (image, truth) in enumerate(camera.board_views(board, count, seed=seed)):
        yield Frame(index, f"synthetic-view-{index:02d}", image, truth)


def synthetic_table(board: Board, seed: int = 0):
    camera = SyntheticCamera(default_camera(), supersample=2, seed=seed)
    image, truth = camera.render([], board=board)
    yield Frame(0, "synthetic-table", image, truth)


def synthetic_scenes(colors: Sequence[str], limit: int = 0, hold: int = SYNTHETIC_HOLD,
                     seed: int = 0) -> Iterator[Frame]:
    """Tokens of ``colors`` on the table; every ``hold`` frames they move somewhere else."""
    camera = SyntheticCamera(default_camera(), supersample=2, seed=seed)
    rng = np.random.default_rng(seed)
    index = 0
    objects = []
    while not limit or index < limit:
        if index % hold == 0:
            objects = random_objects(camera.model, colors, rng)
        image, truth = camera.render(objects)
        yield Frame(index, f"synthetic-{index:04d}", image, truth)
        index += 1


class SceneFrames:
    """The synthetic camera's frames of an ``ArmScene`` whose tokens stay where they lie until
    the arm carries one away; the command that moved it tells ``scene.carry``."""

    def __init__(self, colors: Sequence[str], limit: int = 0, seed: int = 0):
        camera = SyntheticCamera(default_camera(), supersample=2, seed=seed)
        tokens = random_objects(camera.model, [c for c in colors for _ in range(SORT_TOKENS)],
                                np.random.default_rng(seed), reach=SORT_REACH)
        self.scene = ArmScene(tokens)
        self.feed = SceneFeed(camera, self.scene)
        self.limit = limit

    def __iter__(self) -> Iterator[Frame]:
        index = 0
        while not self.limit or index < self.limit:
            image = self.feed.read()
            yield Frame(index, f"synthetic-{index:04d}", image, self.feed.truth)
            index += 1


def parse_resolution(text: str) -> Tuple[int, int]:
    """``1280x720`` -> (1280, 720)."""
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        width = height = 0
    if width <= 0 or height <= 0:
        raise ValueError(f"resolution {text!r} should be WIDTHxHEIGHT in pixels, e.g. 1280x720")
    return width, height


def open_camera(index: int, resolution: Optional[Tuple[int, int]] = None):
    """An opened cv2.VideoCapture of camera ``index``, at ``resolution`` when one is asked."""
    capture = cv2.VideoCapture(index)
    if not capture.isOpened():
        raise SourceError(f"camera {index} does not open: check that it is plugged in and free "
                          "(`huepick cameras` lists the ones found), or use a video or image files")
    if resolution:
        capture.set(cv2.CAP_PROP_FRAME_WIDTH, resolution[0])
        capture.set(cv2.CAP_PROP_FRAME_HEIGHT, resolution[1])
        got = camera_resolution(capture)
        if got != resolution:
            capture.release()
            raise SourceError(f"camera {index} gives {got[0]}x{got[1]}, not the asked "
                              f"{resolution[0]}x{resolution[1]}: choose one of the resolutions "
                              "`huepick cameras` lists")
    return capture


def camera_resolution(capture) -> Tuple[int, int]:
    return int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))


COMMON_RESOLUTIONS = ((320, 240), (640, 480), (800, 600), (1024, 768), (1280, 720), (1280, 960),
                      (1920, 1080))


@dataclass
class CameraInfo:
    index: int
    default: Tuple[int, int]                 # the mode the camera opens in
    resolutions: List[Tuple[int, int]]       # the common modes it accepts


@contextlib.contextmanager
def _quiet_opencv() -> Iterator[None]:
    """OpenCV warns on stderr for every index without a camera; a search expects most to be empty."""
    logging = getattr(getattr(cv2, "utils", None), "logging", None)
    if logging is None:
        yield
        return
    previous = logging.getLogLevel()
    logging.setLogLevel(logging.LOG_LEVEL_ERROR)
    try:
        yield
    finally:
        logging.setLogLevel(previous)


def list_cameras(count: int) -> List[CameraInfo]:
    """The cameras at indexes 0 .. count - 1 that open, with the common modes each accepts."""
    found = []
    with _quiet_opencv():
        for index in range(count):
            capture = cv2.VideoCapture(index)
            try:
                if not capture.isOpened():
                    continue
                default = camera_resolution(capture)
                accepted = []
                for mode in COMMON_RESOLUTIONS:
                    capture.set(cv2.CAP_PROP_FRAME_WIDTH, mode[0])
                    capture.set(cv2.CAP_PROP_FRAME_HEIGHT, mode[1])
                    if camera_resolution(capture) == mode:
                        accepted.append(mode)
                found.append(CameraInfo(index, default, accepted))
            finally:
                capture.release()
    return found


def is_stream(spec: str) -> bool:
    """True for cameras and videos, whose consecutive frames are near copies of each other."""
    return spec.isdigit() or (spec != SYNTHETIC and os.path.isfile(spec)
                              and not spec.lower().endswith(IMAGE_EXTENSIONS))


def open_source(spec: str, purpose: str = "scene", board: Optional[Board] = None,
                colors: Sequence[str] = ("red",), limit: int = 0, seed: int = 0,
                resolution: Optional[Tuple[int, int]] = None):
    """Frames of ``spec``; ``purpose`` ('views', 'table', 'scene' or 'sort') picks the synthetic
    scene. ``resolution`` (width, height) is asked of a camera; other sources refuse it."""
    board = board or Board()
    if resolution and not spec.isdigit():
        raise SourceError(f"--resolution sets a camera's mode, and {spec!r} is no camera index: "
                          "leave --resolution out, or use --source 0 (see `huepick cameras`)")
    if spec == SYNTHETIC:
        named = [c for c in colors if not c[0].isdigit()] or ["red"]
        if purpose == "views":
            return synthetic_board_views(board, limit or SYNTHETIC_BOARD_VIEWS, seed)
        if purpose == "table":
            return synthetic_table(board, seed)
        if purpose == "sort":
            return SceneFrames(named, limit, seed)
        return synthetic_scenes(named, limit, seed=seed)
    if spec.isdigit():
        return _read_capture(open_camera(int(spec), resolution), f"camera{spec}", limit)
    paths = _image_files(spec)
    if paths:
        return _read_images(paths[:limit] if limit else paths)
    if os.path.isfile(spec):
        capture = cv2.VideoCapture(spec)
        if capture.isOpened():
            return _read_capture(capture, os.path.basename(spec), limit)
    raise SourceError(_source_help(spec))
