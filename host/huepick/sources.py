"""Frame sources for the command line: ``SRC`` is a camera index, a video file, an image
file, a folder or glob of images, or ``synthetic``.

Every source yields ``Frame`` objects (index, name, BGR image, ground truth or None).
``synthetic`` means a different scene depending on the command: free-floating
chessboard views (calibrate), the board lying on the table (locate-table), or
coloured tokens on the table that are moved now and then (detect, run).
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass
from typing import Iterator, List, Optional, Sequence

import cv2
import numpy as np

from .camera import Board
from .synthetic import SyntheticCamera, default_camera, random_objects

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm")
SYNTHETIC = "synthetic"
SYNTHETIC_BOARD_VIEWS = 16    # enough for a stable calibration, rendered in ~2 s
SYNTHETIC_HOLD = 12           # frames a synthetic scene stays still before its tokens move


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


def is_stream(spec: str) -> bool:
    """True for cameras and videos, whose consecutive frames are near copies of each other."""
    return spec.isdigit() or (spec != SYNTHETIC and os.path.isfile(spec)
                              and not spec.lower().endswith(IMAGE_EXTENSIONS))


def open_source(spec: str, purpose: str = "scene", board: Optional[Board] = None,
                colors: Sequence[str] = ("red",), limit: int = 0, seed: int = 0) -> Iterator[Frame]:
    """Frames of ``spec``; ``purpose`` ('views', 'table' or 'scene') picks the synthetic scene."""
    board = board or Board()
    if spec == SYNTHETIC:
        if purpose == "views":
            return synthetic_board_views(board, limit or SYNTHETIC_BOARD_VIEWS, seed)
        if purpose == "table":
            return synthetic_table(board, seed)
        return synthetic_scenes([c for c in colors if not c[0].isdigit()] or ["red"], limit, seed=seed)
    if spec.isdigit():
        capture = cv2.VideoCapture(int(spec))
        if not capture.isOpened():
            raise SourceError(f"camera {spec} does not open: check that it is plugged in and free "
                              "(try another index), or use a video or image files")
        return _read_capture(capture, f"camera{spec}", limit)
    paths = _image_files(spec)
    if paths:
        return _read_images(paths[:limit] if limit else paths)
    if os.path.isfile(spec):
        capture = cv2.VideoCapture(spec)
        if capture.isOpened():
            return _read_capture(capture, os.path.basename(spec), limit)
    raise SourceError(_source_help(spec))
