import colorsys

import numpy as np
import pytest

from huepick.colors import parse_color
from huepick.detect import CENTER_BBOX, Detector, annotate
from huepick.synthetic import SceneObject

PIXEL_TOLERANCE = 1.0   # px between the detected centroid and the projected true centre


def bgr_from_hue(hue_opencv, saturation=0.85, value=0.8):
    r, g, b = colorsys.hsv_to_rgb(hue_opencv / 180.0, saturation, value)
    return int(b * 255), int(g * 255), int(r * 255)


def detect_one(frame, color, **kwargs):
    return Detector([parse_color(color)], **kwargs).detect(frame)[0]


def test_several_colours_in_one_pass(synthetic):
    objects = [SceneObject("red", -40, -60, 15), SceneObject("green", 60, 80, 14, shape="square", angle=20),
               SceneObject("blue", 100, -100, 12), SceneObject("yellow", -90, 40, 13)]
    frame, truth = synthetic.render(objects)
    detections = Detector([parse_color(o.color) for o in objects]).detect(frame)
    assert [d.color for d in detections] == [o.color for o in objects]
    for detection, expected in zip(detections, truth.objects):
        assert detection.found, detection.reason
        assert np.hypot(*np.subtract(detection.pixel, expected["pixel"])) < PIXEL_TOLERANCE
        x, y, w, h = detection.bbox
        assert x <= expected["pixel"][0] <= x + w and y <= expected["pixel"][1] <= y + h
        assert detection.area > 300


@pytest.mark.parametrize("hue", [177, 2])
def test_red_is_found_on_both_sides_of_the_hue_wrap(synthetic, hue):
    frame, truth = synthetic.render([SceneObject("red", 20, -40, 15, bgr=bgr_from_hue(hue))])
    red = detect_one(frame, "red")
    assert red.found
    assert np.hypot(*np.subtract(red.pixel, truth.objects[0]["pixel"])) < PIXEL_TOLERANCE


def test_nothing_of_the_colour_is_not_found_and_says_why(synthetic):
    frame, _ = synthetic.render([SceneObject("blue", 0, 0, 15)], specks=0)
    red = detect_one(frame, "red")
    assert not red.found and red.pixel is None and red.bbox is None
    assert "no pixels" in red.reason


def test_specks_alone_are_not_an_object(synthetic):
    frame, _ = synthetic.render([], specks=400)
    for scale in (1, 2):
        red = detect_one(frame, "red", scale=scale)
        assert not red.found and "only specks" in red.reason


def test_a_blob_below_the_minimum_area_is_not_found(synthetic):
    frame, _ = synthetic.render([SceneObject("red", 0, 0, 3.5)], specks=0)
    red = detect_one(frame, "red", min_area=80, scale=1)
    assert not red.found and "below the minimum area" in red.reason
    assert detect_one(frame, "red", min_area=10, scale=1).found


def test_several_objects_of_one_colour_largest_first(synthetic):
    objects = [SceneObject("blue", -80, -60, 10), SceneObject("blue", 40, 90, 17), SceneObject("blue", 90, -90, 13)]
    frame, truth = synthetic.render(objects)
    found = Detector([parse_color("blue")]).detect(frame, max_objects=5)
    assert len(found) == 3 and all(d.found for d in found)
    assert [d.area for d in found] == sorted((d.area for d in found), reverse=True)
    for detection in found:
        distances = [np.hypot(*np.subtract(detection.pixel, t["pixel"])) for t in truth.objects]
        assert min(distances) < PIXEL_TOLERANCE


def test_coarse_search_measures_like_the_full_resolution_pass(synthetic):
    frame, _ = synthetic.render([SceneObject("orange", 30, 30, 12), SceneObject("purple", -70, -20, 16)])
    colors = [parse_color("orange"), parse_color("purple")]
    fine = Detector(colors, scale=1).detect(frame)
    coarse = Detector(colors, scale=2).detect(frame)
    for a, b in zip(fine, coarse):
        assert a.found and b.found
        assert a.bbox == b.bbox
        assert np.allclose(a.pixel, b.pixel, atol=1e-6)


def test_bbox_centre_is_the_crossing_of_the_diagonals(synthetic):
    frame, _ = synthetic.render([SceneObject("green", 10, 10, 15, shape="square", angle=0)])
    detection = detect_one(frame, "green", center=CENTER_BBOX)
    x, y, w, h = detection.bbox
    assert detection.pixel == (x + (w - 1) / 2, y + (h - 1) / 2)
    assert np.hypot(*np.subtract(detection.pixel, detection.centroid)) < 2.0


def test_detector_rejects_frames_that_are_not_bgr():
    detector = Detector([parse_color("red")])
    with pytest.raises(ValueError, match="BGR"):
        detector.detect(np.zeros((48, 64), np.uint8))
    with pytest.raises(ValueError, match="8-bit"):
        detector.detect(np.zeros((48, 64, 3), np.float32))


def test_annotation_puts_the_mask_beside_the_frame(synthetic):
    frame, _ = synthetic.render([SceneObject("red", 0, 0, 15)])
    detector = Detector([parse_color("red"), parse_color("blue")])
    detections = detector.detect(frame)
    out = annotate(frame, detections, detector.mask(frame, parse_color("red")), [(1.0, 2.0), None])
    assert out.shape == (frame.shape[0], 2 * frame.shape[1], 3)
    assert (out[:, frame.shape[1]:] > 0).any()
    assert not np.array_equal(out[:, :frame.shape[1]], frame)


def test_an_object_cut_by_the_image_edge_is_flagged(synthetic):
    u_edge = synthetic.model.image_size[0] - 1
    # find a world point on the right image edge by walking along the table
    for y in np.linspace(-300, 300, 601):
        u, _ = synthetic.model.project(np.array([[60.0, y, 0.0]]))[0]
        if abs(u - u_edge) < 1.0:
            break
    frame, _ = synthetic.render([SceneObject("blue", 60.0, float(y), 15)])
    for scale in (1, 2):
        blue = detect_one(frame, "blue", scale=scale)
        assert blue.found and blue.at_border and blue.to_dict()["at_border"] is True
    frame, _ = synthetic.render([SceneObject("blue", 0.0, 0.0, 15)])
    assert not detect_one(frame, "blue").at_border
