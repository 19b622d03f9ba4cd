import numpy as np
import pytest

from huepick.camera import CameraModel, look_at
from huepick.colors import parse_color
from huepick.detect import Detector
from huepick.project import ProjectionError, TableProjector
from huepick.synthetic import random_objects, visible_pixel

REACH = 180.0


def workspace_points(model, height=0.0, step=15.0):
    """World points inside the arm's reach that the camera sees."""
    xs = np.arange(-REACH, REACH + 1, step)
    return np.array([(x, y) for x in xs for y in xs
                     if np.hypot(x, y) <= REACH and visible_pixel(model, x, y, height, margin=5)])


@pytest.mark.parametrize("height", [0.0, 30.0])
def test_exact_model_inverts_projection_over_the_workspace(true_camera, height):
    projector = TableProjector(true_camera)
    points = workspace_points(true_camera, height)
    assert len(points) > 200
    pixels = true_camera.project(np.column_stack([points, np.full(len(points), height)]))
    world, valid = projector.pixels_to_world(pixels, height)
    assert valid.all()
    assert np.abs(world - points).max() < 1e-6


def test_single_pixel_and_batch_agree(true_camera):
    projector = TableProjector(true_camera)
    u, v = projector.world_to_pixel(50.0, -70.0)
    assert np.allclose(projector.pixel_to_world(u, v), (50.0, -70.0), atol=1e-6)


def test_plane_homography_is_the_papers_a_r1_r2_t(true_camera):
    projector = TableProjector(true_camera)
    world = np.array([40.0, -25.0])
    ideal = projector.plane_homography() @ np.array([*world, 1.0])
    camera_point = true_camera.rotation @ np.array([*world, 0.0]) + true_camera.translation
    expected = true_camera.matrix @ camera_point
    assert np.allclose(ideal / ideal[2], expected / expected[2])
    assert np.isclose(ideal[2], camera_point[2])  # the scale s of eq. 16 is the depth


def test_calibrated_pipeline_meets_the_accuracy_goal(synthetic, calibrated, rng):
    projector = TableProjector(calibrated)
    names = ["red", "green", "blue", "yellow"]
    detector = Detector([parse_color(n) for n in names])
    errors = []
    for _ in range(12):
        objects = random_objects(synthetic.model, names, rng, reach=REACH)
        frame, truth = synthetic.render(objects)
        for detection, expected in zip(detector.detect(frame), truth.objects):
            assert detection.found
            world = projector.locate(detection)
            errors.append(np.hypot(world[0] - expected["world"][0], world[1] - expected["world"][1]))
    assert np.median(errors) <= 0.5
    assert np.max(errors) <= 2.0


def test_projected_outline_centroid_has_no_perspective_bias(synthetic, true_camera, rng):
    projector = TableProjector(true_camera)
    detector = Detector([parse_color("blue")])
    outline_errors, pixel_errors = [], []
    for _ in range(10):
        [token] = random_objects(true_camera, ["blue"], rng, reach=REACH)
        frame, truth = synthetic.render([token])
        [detection] = detector.detect(frame)
        for errors, world in ((outline_errors, projector.locate(detection)),
                              (pixel_errors, projector.pixel_to_world(*detection.pixel))):
            errors.append(np.hypot(world[0] - token.x, world[1] - token.y))
    assert max(outline_errors) < 0.25
    assert np.median(outline_errors) < np.median(pixel_errors)


def test_pixels_outside_the_image_are_refused(true_camera):
    projector = TableProjector(true_camera)
    for u, v in ((-3.0, 100.0), (100.0, 480.5), (700.0, 10.0)):
        with pytest.raises(ProjectionError, match="outside the calibrated 640x480 image"):
            projector.pixel_to_world(u, v)
    world, valid = projector.pixels_to_world(np.array([[-3.0, 100.0], [320.0, 240.0]]))
    assert list(valid) == [False, True] and np.isnan(world[0]).all()


def test_rays_above_the_horizon_are_refused(true_camera):
    rotation, translation = look_at((-600.0, 0.0, 60.0), (0.0, 0.0, 40.0))  # looking almost level
    projector = TableProjector(true_camera.with_pose(rotation, translation))
    with pytest.raises(ProjectionError, match="horizon"):
        projector.pixel_to_world(320.0, 5.0)
    projector.pixel_to_world(320.0, 470.0)  # the table in front of it is fine


def test_object_height_moves_the_answer_the_right_way(true_camera):
    projector = TableProjector(true_camera)
    u, v = projector.world_to_pixel(0.0, 0.0, 30.0)
    on_table = np.array(projector.pixel_to_world(u, v, 0.0))
    assert np.allclose(projector.pixel_to_world(u, v, 30.0), (0.0, 0.0), atol=1e-6)
    # the ray through a raised point lands farther from the camera on the table
    camera_xy = true_camera.camera_center()[:2]
    assert np.linalg.norm(on_table - camera_xy) > np.linalg.norm(camera_xy)


def test_a_model_without_table_pose_is_refused(true_camera):
    bare = CameraModel(true_camera.matrix, true_camera.distortion, true_camera.image_size)
    with pytest.raises(ProjectionError, match="locate-table"):
        TableProjector(bare)


def test_solid_objects_are_located_at_half_their_height(synthetic, true_camera, rng):
    projector = TableProjector(true_camera)
    detector = Detector([parse_color("blue")])
    for _ in range(5):
        [token] = random_objects(true_camera, ["blue"], rng, reach=REACH)
        token.height, token.shape = 25.0, "disc"
        frame, _ = synthetic.render([token])
        [detection] = detector.detect(frame)
        x, y = projector.locate(detection, height=25.0)
        assert np.hypot(x - token.x, y - token.y) < 1.0


def test_objects_coloured_on_top_only_are_located_on_their_top_plane(synthetic, true_camera, rng):
    projector = TableProjector(true_camera)
    detector = Detector([parse_color("green")])
    for _ in range(5):
        [token] = random_objects(true_camera, ["green"], rng, reach=REACH)
        token.height, token.side_bgr = 40.0, (90, 90, 90)  # grey sides, green top
        frame, _ = synthetic.render([token])
        [detection] = detector.detect(frame)
        x, y = projector.locate(detection, height=40.0, top_only=True)
        assert np.hypot(x - token.x, y - token.y) < 0.3
