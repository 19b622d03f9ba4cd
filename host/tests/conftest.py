"""Shared fixtures: one synthetic camera and one calibration from rendered views per session."""

import os
import sys

import cv2
import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)  # for fake_firmware
sys.path.insert(0, os.path.dirname(HERE))  # huepick itself, when it is not installed

from huepick.calib import calibrate_intrinsics, collect_views, locate_table  # noqa: E402
from huepick.camera import Board  # noqa: E402
from huepick.synthetic import SyntheticCamera, default_camera  # noqa: E402

CALIBRATION_VIEWS = 16


@pytest.fixture(scope="session", autouse=True)
def single_thread():
    cv2.setNumThreads(1)


@pytest.fixture(scope="session")
def board():
    return Board()


@pytest.fixture(scope="session")
def true_camera():
    return default_camera()


@pytest.fixture(scope="session")
def synthetic(true_camera):
    return SyntheticCamera(true_camera, supersample=2, seed=7)


@pytest.fixture(scope="session")
def board_views(synthetic, board):
    return list(synthetic.board_views(board, CALIBRATION_VIEWS, seed=11))


@pytest.fixture(scope="session")
def intrinsics(board_views, board):
    views, size = collect_views(((f"view{i}", frame) for i, (frame, _) in enumerate(board_views)), board)
    return calibrate_intrinsics(views, board, size)


@pytest.fixture(scope="session")
def calibrated(synthetic, intrinsics, board):
    """The full calibration: intrinsics from rendered views + table pose from a rendered table."""
    frame, _ = synthetic.render([], board=board)
    return locate_table(frame, intrinsics.model, board).model


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
