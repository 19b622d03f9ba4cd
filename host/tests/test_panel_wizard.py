"""The calibration wizard on the demo's synthetic camera: views -> intrinsics -> table -> arm pose."""
import math

import numpy as np
import pytest
from test_panel import SETTINGS, reaching

from huepick import arm
from huepick.calib import load_model
from huepick.camera import Board
from huepick.colors import parse_color
from huepick.panel.vision import Vision
from huepick.panel.wizard import CalibrationWizard, WizardError
from huepick.synthetic import DEFAULT_EYE, ArmScene, SceneFeed, SceneObject, SyntheticCamera, default_camera


class StandInArm:
    """What the wizard asks of the controller: the latest status and settings, and requests."""

    def __init__(self):
        self.settings = dict(SETTINGS)
        self.status = {"state": "idle", "angles": [0.0, 0.0, 60.0, 60.0]}
        self.requests = []

    def request(self, message):
        if message == {"cmd": "status"}:
            return {"ok": True, **self.status}
        self.requests.append(message)
        return {"ok": True}

    def put_tip_on(self, x, y):
        angles = reaching(self.settings, x, y, self.settings["grip_open"])
        self.status = {"state": "idle", "angles": [angles[j] for j in arm.ARM_JOINTS]}


@pytest.fixture
def wizard(tmp_path):
    camera = SyntheticCamera(default_camera(), seed=5)
    scene = ArmScene([SceneObject("red", x=80.0, y=30.0, radius=14.0)])
    feed = SceneFeed(camera, scene, Board(), seed=2)
    controller = StandInArm()
    vision = Vision(feed, None, {"red": parse_color("red")}, lambda: (controller.settings, controller.status)).start()
    yield CalibrationWizard(vision, controller, str(tmp_path / "camera.yaml"), Board(), stage=feed.show)
    vision.close()


def test_the_wizard_calibrates_locates_the_table_and_registers_the_arm(wizard, tmp_path):
    with pytest.raises(WizardError, match="no whole 9x6 board"):
        wizard.capture()  # the demo camera shows the tokens, not a board
    wizard.start_capture()
    for _ in range(10):
        state = wizard.capture()
    assert state["views"] == 10 and state["coverage"] > 0.4
    assert wizard.vision.coverage_points.shape == (10 * Board().corner_count(), 2)

    state = wizard.calibrate()
    assert state["rms"] < 0.3
    found, truth = wizard.intrinsics.matrix, default_camera().matrix
    assert found[0, 0] == pytest.approx(truth[0, 0], rel=0.02)

    state = wizard.locate()
    assert state["table_rms"] < 0.5
    saved = load_model(str(tmp_path / "camera.yaml"), need_pose=True)
    assert np.linalg.norm(saved.camera_center() - np.array(DEFAULT_EYE)) < 10.0
    assert wizard.vision.projector is not None and wizard.vision.marks == wizard.marks()

    controller = wizard.controller
    with pytest.raises(ValueError, match="at least 3"):
        wizard.fit()
    for mark in (0, 1, 2):
        controller.put_tip_on(*wizard.marks()[mark])
        wizard.touch(mark)
    pose = wizard.fit()["pose"]
    assert (pose["arm_x"], pose["arm_y"], pose["arm_yaw"]) == pytest.approx(
        (SETTINGS["arm_x"], SETTINGS["arm_y"], SETTINGS["arm_yaw"]), abs=0.1)
    assert pose["rms_mm"] < 0.05  # exact joint angles: only the rounding to 0.01 mm is left
    applied = wizard.apply()
    assert controller.requests == [{"cmd": "set", **wizard.pose.settings()}, {"cmd": "save"}]
    assert applied["save"] == {"ok": True} and wizard.vision.marks == []


def test_a_touch_replaces_an_earlier_one_of_the_same_mark_and_bad_marks_are_refused(wizard):
    controller = wizard.controller
    controller.put_tip_on(0.0, 0.0)
    wizard.touch(0)
    controller.put_tip_on(5.0, 0.0)
    state = wizard.touch(0)
    assert len(state["touches"]) == 1
    assert math.dist(state["touches"][0]["arm"], (0, 0)) > 50  # in the arm's frame, not the world's
    with pytest.raises(WizardError, match="mark 9"):
        wizard.touch(9)
    controller.status = {**controller.status, "state": "moving"}  # a jog still under way
    with pytest.raises(WizardError, match="the arm is moving"):
        wizard.touch(1)
    assert [t["mark"] for t in wizard.describe()["touches"]] == [0]
    with pytest.raises(WizardError, match="fit the arm's position first"):
        wizard.apply()
