"""The panel's calibration wizard, on the live camera and the connected arm.

1. capture chessboard views (each must show the whole board, moved since the last one),
   with the share of the image they cover so far;
2. calibrate the camera's intrinsics from them (``calib.calibrate_intrinsics``);
3. locate the table from the board lying on it (``calib.locate_table``), saved to the
   calibration file and used by the camera view at once;
4. register the arm: the tip jogged with the panel's pad (``jog``) onto three or more marked
   board corners gives ``arm_x``, ``arm_y``, ``arm_yaw`` by least squares
   (``registration.fit_arm_pose``), with the residual in mm; ``apply`` sets and saves them.
"""

from __future__ import annotations

from typing import Callable, List, Optional, Tuple

import numpy as np

from ..calib import BoardView, calibrate_intrinsics, find_board, locate_table, save_model, view_coverage
from ..camera import Board, CameraModel
from .controller import ArmController, joint_angles
from .registration import ArmPose, arm_frame_tip, fit_arm_pose
from .vision import Vision

FRAME_WAIT_S = 2.0      # for a frame of what the camera was just shown
MIN_MOTION_PX = 20.0    # a view whose corners moved less than this since the last one adds nothing


class WizardError(ValueError):
    """A wizard step that cannot be done now; the message says what to do first."""


class CalibrationWizard:
    """The wizard's state; one per panel, shared by every tab."""

    def __init__(self, vision: Vision, controller: ArmController, calib_path: str, board: Board,
                 stage: Optional[Callable[[str], None]] = None):
        self.vision = vision
        self.controller = controller
        self.calib_path = calib_path
        self.board = board
        # the demo's synthetic camera shows what a user would hold up: "views", "table", "scene"
        self.stage = stage or (lambda what: None)
        self.views: List[BoardView] = []
        self.image_size: Optional[Tuple[int, int]] = None
        self.intrinsics: Optional[CameraModel] = None
        self.rms: Optional[float] = None
        self.table_rms: Optional[float] = None
        self.touches: List[dict] = []
        self.pose: Optional[ArmPose] = None
        self._staged_after = 0                 # the camera's frame index when it was last re-staged

    # -- what the page shows ----------------------------------------------
    def marks(self) -> List[List[float]]:
        """World [x, y] of the board corners to touch: its four outermost inner corners."""
        short = (self.board.rows - 1) * self.board.square
        long = (self.board.columns - 1) * self.board.square
        return [[0.0, 0.0], [short, 0.0], [short, long], [0.0, long]]

    def describe(self) -> dict:
        return {"views": len(self.views),
                "coverage": view_coverage(self.views, self.image_size) if self.views else 0.0,
                "rms": self.rms, "table_rms": self.table_rms,
                "marks": self.marks(), "touches": self.touches,
                "pose": None if self.pose is None else {**self.pose.settings(), "rms_mm": round(self.pose.rms_mm, 2),
                                                        "residuals_mm": [round(r, 2) for r in self.pose.residuals_mm]},
                "calib": self.calib_path}

    # -- steps --------------------------------------------------------------
    def _show(self, what: str) -> None:
        self.stage(what)
        view = self.vision.view
        self._staged_after = view.index if view else 0

    def _frame(self) -> np.ndarray:
        """A frame taken after the last change of what the camera is shown."""
        view = self.vision.wait_newer(self._staged_after + 1, FRAME_WAIT_S)
        if view is None:
            raise WizardError("no camera frame came")
        return view.frame

    def start_capture(self) -> dict:
        self._show("views")
        return self.describe()

    def capture(self) -> dict:
        frame = self._frame()
        size = (frame.shape[1], frame.shape[0])
        if self.image_size not in (None, size):
            raise WizardError("the camera's resolution changed since the first view: start again")
        corners = find_board(frame, self.board)
        if corners is None:
            raise WizardError(f"no whole {self.board.describe()} board in view: hold all of it in the "
                              "picture, well lit, and capture again")
        if self.views and np.linalg.norm(corners - self.views[-1].corners, axis=1).mean() < MIN_MOTION_PX:
            raise WizardError("the board has hardly moved since the last view: tilt it or move it "
                              "toward the image's edges and corners")
        self.image_size = size
        self.views.append(BoardView(f"view{len(self.views) + 1:02d}", corners))
        self.vision.coverage_points = np.concatenate([v.corners.reshape(-1, 2) for v in self.views])
        self._show("views")
        return self.describe()

    def calibrate(self) -> dict:
        if self.image_size is None:
            raise WizardError("capture board views first")
        result = calibrate_intrinsics(self.views, self.board, self.image_size)
        self.intrinsics, self.rms = result.model, result.rms
        self._show("table")
        return self.describe()

    def locate(self) -> dict:
        model = self.intrinsics or self.vision.model
        if model is None:
            raise WizardError("calibrate the camera first")
        result = locate_table(self._frame(), model, self.board)
        save_model(self.calib_path, result.model)
        self.vision.set_model(result.model)
        self.table_rms = result.rms
        self.vision.coverage_points = None
        self.vision.marks = self.marks()
        return self.describe()

    def start_register(self) -> dict:
        self._show("table")
        self.vision.marks = self.marks()
        return self.describe()

    def touch(self, mark: int) -> dict:
        marks = self.marks()
        if not 0 <= mark < len(marks):
            raise WizardError(f"mark {mark} does not exist; the marks are 0..{len(marks) - 1}")
        # the pad's jogs put the tip there: the pose is read now, and only once the arm is at rest
        status, settings = self.controller.request({"cmd": "status"}), self.controller.settings
        if status.get("ok") is not True or not status.get("angles") or not settings:
            raise WizardError("the arm's position is not known yet")
        if status.get("state") != "idle":
            raise WizardError(f"the arm is {status.get('state')}: touch the mark once the jog has ended")
        self.touches = [t for t in self.touches if t["mark"] != mark]
        self.touches.append({"mark": mark, "world": marks[mark],
                             "arm": [round(c, 2) for c in arm_frame_tip(settings, joint_angles(status))]})
        self.pose = None
        return self.describe()

    def fit(self) -> dict:
        self.pose = fit_arm_pose([t["arm"] for t in self.touches], [t["world"] for t in self.touches])
        return self.describe()

    def apply(self) -> dict:
        """Sets the fitted arm_x, arm_y, arm_yaw and saves them; the replies of both."""
        if self.pose is None:
            raise WizardError("fit the arm's position first")
        applied = self.controller.request({"cmd": "set", **self.pose.settings()})
        saved = self.controller.request({"cmd": "save"}) if applied.get("ok") is True else None
        self.vision.marks = []
        self._show("scene")
        return {**self.describe(), "set": applied, "save": saved}

    def reset(self) -> dict:
        self.__init__(self.vision, self.controller, self.calib_path, self.board, self.stage)
        self.vision.marks, self.vision.coverage_points = [], None
        self._show("scene")
        return self.describe()
