import re

import cv2
import numpy as np
import pytest

from huepick.calib import (BoardView, CalibrationError, CalibrationFileError, calibrate_intrinsics,
                           canonical_corners, check_frame_size, collect_views, find_board, load_model, locate_table,
                           save_model, view_coverage)
from huepick.camera import Board, look_at, parse_board
from huepick.synthetic import DEFAULT_TARGET


def test_calibration_recovers_the_rendered_cameras_intrinsics(intrinsics, true_camera):
    estimated, truth = intrinsics.model.matrix, true_camera.matrix
    assert intrinsics.rms < 0.3
    assert abs(estimated[0, 0] / truth[0, 0] - 1) < 0.005
    assert abs(estimated[1, 1] / truth[1, 1] - 1) < 0.005
    assert abs(estimated[0, 2] - truth[0, 2]) < 3.0
    assert abs(estimated[1, 2] - truth[1, 2]) < 3.0
    assert len(intrinsics.view_rms) == 16 and max(e for _, e in intrinsics.view_rms) < 0.5


def test_calibrated_model_fits_views_it_has_not_seen(intrinsics, synthetic, board):
    # distortion terms trade off against each other, so judge the model by held-out views
    for frame, _ in synthetic.board_views(board, 4, seed=99):
        corners = find_board(frame, board)
        ok, rvec, tvec = cv2.solvePnP(board.world_corners(), corners, intrinsics.model.matrix,
                                      intrinsics.model.distortion)
        projected, _ = cv2.projectPoints(board.world_corners(), rvec, tvec, intrinsics.model.matrix,
                                         intrinsics.model.distortion)
        rms = np.sqrt(((projected.reshape(-1, 2) - corners) ** 2).sum(axis=1).mean())
        assert ok and rms < 0.3


def test_corners_come_back_as_n_by_2_whatever_the_opencv_version(board_views, board):
    corners = find_board(board_views[0][0], board)
    assert corners.shape == (board.corner_count(), 2)
    truth = board_views[0][1].board_corners
    # a free-floating view may be reported in any of the grid's orders, so match nearest corners
    nearest = np.linalg.norm(truth[:, None, :] - corners[None, :, :], axis=2).min(axis=1)
    assert nearest.max() < 0.5


def test_coverage_counts_the_image_cells_the_boards_reached(intrinsics, board):
    assert 0.7 < intrinsics.coverage <= 1.0
    in_one_cell = BoardView("tiny", np.array([[x, y] for y in (0, 5, 10, 15, 20, 25)
                                              for x in range(0, 45, 5)], np.float32))
    assert view_coverage([in_one_cell], (640, 480)) == pytest.approx(1 / 48)


def test_too_few_views_are_refused(board_views, board):
    views, size = collect_views(((f"v{i}", f) for i, (f, _) in enumerate(board_views[:3])), board)
    with pytest.raises(CalibrationError, match="only 3 view"):
        calibrate_intrinsics(views, board, size)


def test_a_high_rms_is_refused(board_views, board, rng):
    views = [BoardView(f"v{i}", (t.board_corners + rng.normal(0, 3.0, t.board_corners.shape)).astype(np.float32))
             for i, (_, t) in enumerate(board_views[:8])]
    with pytest.raises(CalibrationError, match="RMS reprojection error .* above the limit"):
        calibrate_intrinsics(views, board, (640, 480))


def test_a_board_that_is_not_there_is_reported(synthetic, board):
    frame, _ = synthetic.render([])
    assert find_board(frame, board) is None
    with pytest.raises(CalibrationError, match="no 9x6 board"):
        locate_table(frame, synthetic.model, board)


@pytest.mark.parametrize("yaw", [0, 180])
@pytest.mark.parametrize("eye", [(-265, 40, 470), (330, 60, 460), (40, -300, 480)])
def test_world_frame_is_the_same_however_the_board_lies(synthetic, intrinsics, board, yaw, eye):
    rotation, translation = look_at(eye, DEFAULT_TARGET)
    camera = synthetic.model.with_pose(rotation, translation)
    frame, truth = synthetic.render([], board=board, board_yaw=yaw, camera=camera)
    table = locate_table(frame, intrinsics.model, board)
    # the world frame must be the physical board's: origin at its black corner square
    assert np.abs(table.corners - truth.board_corners).max() < 1.5  # a wrong order is >= 25 px off
    assert np.abs(table.model.rotation - truth.board_rotation).max() < 0.01
    assert np.linalg.norm(table.model.translation - truth.board_translation) < 4.0
    assert table.model.camera_center()[2] > 0  # z points up, towards the camera


def test_canonical_order_accepts_opencv4_shaped_corners(synthetic, board):
    frame, truth = synthetic.render([], board=board)
    reversed_corners = truth.board_corners[::-1].reshape(-1, 1, 2).astype(np.float32)
    assert np.allclose(canonical_corners(frame, reversed_corners, board), truth.board_corners, atol=1e-4)


def test_yaml_round_trip_is_readable_by_plain_opencv(calibrated, tmp_path):
    path = str(tmp_path / "camera.yaml")
    save_model(path, calibrated)
    loaded = load_model(path, need_pose=True)
    assert np.allclose(loaded.matrix, calibrated.matrix)
    assert np.allclose(loaded.distortion, calibrated.distortion)
    assert np.allclose(loaded.rotation, calibrated.rotation)
    assert np.allclose(loaded.translation, calibrated.translation)
    assert loaded.image_size == calibrated.image_size and loaded.board == calibrated.board
    storage = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    assert np.allclose(storage.getNode("camera_matrix").mat(), calibrated.matrix)
    assert storage.getNode("image_width").real() == 640
    storage.release()


def test_missing_file_says_how_to_make_one(tmp_path):
    with pytest.raises(CalibrationFileError, match="does not exist.*huepick calibrate"):
        load_model(str(tmp_path / "none.yaml"))


def test_intrinsics_only_file_asks_for_locate_table(intrinsics, tmp_path):
    path = str(tmp_path / "intrinsics.yaml")
    save_model(path, intrinsics.model)
    assert not load_model(path).has_pose
    with pytest.raises(CalibrationFileError, match="huepick locate-table"):
        load_model(path, need_pose=True)


def _rewrite(path, old, new):
    with open(path) as handle:
        text = handle.read()
    assert old in text
    with open(path, "w") as handle:
        handle.write(text.replace(old, new))


@pytest.mark.parametrize("breakage, words", [
    (lambda p: open(p, "w").write("this is : not [ yaml"), "not a valid|cannot be read|no camera_matrix"),
    (lambda p: open(p, "w").write("%YAML:1.0\n---\nimage_width: 640\n"), "no camera_matrix"),
    (lambda p: _rewrite(p, "rows: 1\n   cols: 5", "rows: 1\n   cols: 3"), "distortion|cannot be read|not a valid"),
    (lambda p: _rewrite(p, "image_width: 640", "image_width: 0"), "image_width"),
    (lambda p: _rewrite(p, "huepick_format: 1", "huepick_format: 1\nrotation_matrix: !!opencv-matrix\n"
                        "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 2., 0., 0., 0., 2., 0., 0., 0., 2. ]\n"
                        "translation_vector: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n"
                        "   data: [ 0., 0., 500. ]"), "not a rotation"),
])
def test_broken_files_are_refused_with_a_next_step(intrinsics, tmp_path, breakage, words):
    path = str(tmp_path / "broken.yaml")
    save_model(path, intrinsics.model)
    breakage(path)
    with pytest.raises(CalibrationFileError, match=words) as error:
        load_model(path)
    assert "huepick" in str(error.value)


def test_images_of_different_sizes_are_refused(board_views, board):
    frame = board_views[0][0]
    with pytest.raises(CalibrationError, match="one camera mode"):
        collect_views([("a", frame), ("b", cv2.resize(frame, (320, 240)))], board)


def test_table_image_must_match_the_calibrated_size(synthetic, intrinsics, board):
    frame, _ = synthetic.render([], board=board)
    with pytest.raises(CalibrationError, match="same camera resolution"):
        locate_table(cv2.resize(frame, (800, 600)), intrinsics.model, board)


def test_a_square_board_cannot_define_the_world_axes(synthetic, intrinsics):
    frame, _ = synthetic.render([])
    with pytest.raises(CalibrationError, match="square 7x7 board"):
        locate_table(frame, intrinsics.model, Board(7, 7, 25.0))


def _set_field(path, key, value):
    with open(path) as handle:
        text = handle.read()
    text, count = re.subn(rf"^{key}: .*$", f"{key}: {value}", text, flags=re.MULTILINE)
    assert count == 1, key
    with open(path, "w") as handle:
        handle.write(text)


@pytest.mark.parametrize("key, value", [
    ("board_columns", "0"), ("board_columns", "nine"), ("board_columns", "9.5"), ("board_columns", "2"),
    ("board_rows", "-6"), ("board_rows", "1e400"),
    ("square_size", ".nan"), ("square_size", "-25."), ("square_size", "0."), ("square_size", "abc"),
    ("image_width", "abc"), ("image_width", "-640"), ("image_height", "480.5"),
    ("rms", "abc"), ("rms", "-1."), ("rms", ".inf"),
])
def test_a_wrong_value_in_a_field_is_refused_naming_it(intrinsics, tmp_path, key, value):
    path = str(tmp_path / "camera.yaml")
    save_model(path, intrinsics.model)
    _set_field(path, key, value)
    with pytest.raises(CalibrationFileError, match=rf"{key} is .*should be a .*number") as error:
        load_model(path)
    assert "correct it in the file" in str(error.value) or "write in the board" in str(error.value)
    assert "huepick calibrate" in str(error.value)


def test_an_rms_never_measured_still_loads(intrinsics, tmp_path):
    path = str(tmp_path / "camera.yaml")
    save_model(path, intrinsics.model)
    _set_field(path, "rms", ".nan")
    assert np.isnan(load_model(path).rms)


def test_a_frame_of_another_size_names_both_sizes_and_what_to_do(intrinsics):
    with pytest.raises(CalibrationError) as error:
        check_frame_size(np.zeros((240, 320, 3), np.uint8), intrinsics.model, "small.png")
    message = str(error.value)
    assert "small.png is 320x240" in message and "calibrated at 640x480" in message
    assert "capture at 640x480" in message and "calibrate again at 320x240" in message
    check_frame_size(np.zeros((480, 640, 3), np.uint8), intrinsics.model)


def test_a_board_is_counted_long_side_first_whichever_way_it_is_written():
    assert parse_board("6x9") == parse_board("9x6") == (9, 6)
    assert Board(6, 9, 20.0) == Board(9, 6, 20.0)
