"""The pinhole camera model shared by calibration, projection and the synthetic camera.

World frame (the table): origin at the calibration board's first inner corner,
z = 0 on the table and z pointing UP out of it, x and y along the board,
right-handed, millimetres. ``rotation`` and ``translation`` map a world point
to the camera frame (x right, y down, z forward): ``p_cam = R @ p_world + t``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional, Tuple

import cv2
import numpy as np


@dataclass
class Board:
    """A chessboard counted in inner corners, e.g. 9x6 (10x7 squares)."""

    columns: int = 9          # inner corners along a row (the board's long side)
    rows: int = 6             # inner corners along a column (the short side)
    square: float = 25.0      # mm

    def __post_init__(self):
        # 6x9 is the same physical board as 9x6; the world frame (x along the short side,
        # y along the long one) is defined only when columns counts the long side
        if self.columns < self.rows:
            self.columns, self.rows = self.rows, self.columns

    @property
    def pattern_size(self) -> Tuple[int, int]:
        return self.columns, self.rows

    def corner_count(self) -> int:
        return self.columns * self.rows

    def world_corners(self) -> np.ndarray:
        """(N, 3) float32 corners in the order ``findChessboardCorners`` reports a canonical view.

        Corner k lies in row r = k // columns and column c = k % columns at
        world (r * square, c * square, 0): x runs along the short side, y along
        the long side, so x cross y points up out of the table.
        """
        r, c = np.divmod(np.arange(self.corner_count()), self.columns)
        return np.stack([r * self.square, c * self.square, np.zeros_like(r, dtype=float)],
                        axis=1).astype(np.float32)

    def describe(self) -> str:
        return f"{self.columns}x{self.rows}"


MIN_BOARD_CORNERS = 3        # inner corners per side; fewer leave no grid to find


def parse_board(text: str) -> Tuple[int, int]:
    """``9x6`` -> (9, 6); ``6x9``, the same board counted the other way round, -> (9, 6) too."""
    try:
        columns, rows = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"board size {text!r} should be COLUMNSxROWS of inner corners, e.g. 9x6") from None
    if columns < MIN_BOARD_CORNERS or rows < MIN_BOARD_CORNERS:
        raise ValueError(f"board {text!r} needs at least {MIN_BOARD_CORNERS}x{MIN_BOARD_CORNERS} "
                         "inner corners")
    return Board(columns, rows).pattern_size


@dataclass
class CameraModel:
    """Intrinsics (always) and the table pose (after ``locate-table``)."""

    matrix: np.ndarray                       # 3x3 camera matrix A
    distortion: np.ndarray                   # k1 k2 p1 p2 [k3 ...]
    image_size: Tuple[int, int]              # width, height in px
    rotation: Optional[np.ndarray] = None    # 3x3, world -> camera
    translation: Optional[np.ndarray] = None  # (3,), mm
    rms: float = float("nan")                # intrinsic calibration RMS, px
    board: Board = field(default_factory=Board)

    def __post_init__(self):
        self.matrix = np.asarray(self.matrix, dtype=np.float64).reshape(3, 3)
        self.distortion = np.asarray(self.distortion, dtype=np.float64).ravel()
        self.image_size = (int(self.image_size[0]), int(self.image_size[1]))
        if self.rotation is not None:
            self.rotation = np.asarray(self.rotation, dtype=np.float64).reshape(3, 3)
            self.translation = np.asarray(self.translation, dtype=np.float64).ravel()

    @property
    def has_pose(self) -> bool:
        return self.rotation is not None

    @property
    def rvec(self) -> np.ndarray:
        return cv2.Rodrigues(self.rotation)[0].ravel()

    def with_pose(self, rotation: np.ndarray, translation: np.ndarray) -> "CameraModel":
        return replace(self, rotation=np.asarray(rotation, float), translation=np.asarray(translation, float))

    def camera_center(self) -> np.ndarray:
        """The camera's position in the world frame (mm)."""
        return -self.rotation.T @ self.translation

    def project(self, world_points: np.ndarray) -> np.ndarray:
        """World (N, 3) mm -> distorted pixels (N, 2)."""
        points = np.asarray(world_points, dtype=np.float64).reshape(-1, 1, 3)
        pixels, _ = cv2.projectPoints(points, self.rvec, self.translation, self.matrix, self.distortion)
        return pixels.reshape(-1, 2)


UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)


def undistort_normalized(pixels: np.ndarray, matrix: np.ndarray, distortion: np.ndarray) -> np.ndarray:
    """Distorted pixels (N, 2) -> ideal normalized coordinates (N, 2), iterated to convergence.

    OpenCV's default runs a fixed 5 iterations, which leaves tenths of a pixel
    of error in the image corners with ordinary lens distortion. OpenCV 4.x
    spells the converging variant ``undistortPointsIter``; 5.x gives
    ``undistortPoints`` a ``criteria`` argument instead.
    """
    points = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
    if hasattr(cv2, "undistortPointsIter"):
        ideal = cv2.undistortPointsIter(points, matrix, distortion, None, None, UNDISTORT_CRITERIA)
    else:
        ideal = cv2.undistortPoints(points, matrix, distortion, criteria=UNDISTORT_CRITERIA)
    return ideal.reshape(-1, 2)


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> Tuple[np.ndarray, np.ndarray]:
    """Rotation and translation of a camera at ``eye`` looking at ``target`` (world mm).

    The image's "up" is as close to the world ``up`` as the viewing direction allows.
    """
    eye = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(right) < 1e-9:
        raise ValueError("viewing direction is parallel to 'up'; pass another up vector")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rotation = np.stack([right, down, forward])
    return rotation, -rotation @ eye
