import pytest

from huepick.colors import NAMED_COLORS, ColorError, ColorRange, parse_color, parse_colors


def test_named_colour_is_found_case_insensitively():
    assert parse_color("Blue") is NAMED_COLORS["blue"]


def test_red_wraps_through_zero_into_two_intervals():
    red = parse_color("red")
    assert red.wraps
    (lo1, hi1), (lo2, hi2) = red.intervals()
    assert (lo1[0], hi1[0]) == (red.hue_lo, 179)
    assert (lo2[0], hi2[0]) == (0, red.hue_hi)


def test_explicit_range_with_saturation_and_value():
    color = parse_color("100-130,120-255,70-250")
    assert (color.hue_lo, color.hue_hi, color.sat_lo, color.sat_hi, color.val_lo, color.val_hi) == \
        (100, 130, 120, 255, 70, 250)
    assert not color.wraps
    assert color.intervals() == [((100, 120, 70), (130, 255, 250))]
    assert parse_color(color.spec()) == color


def test_hue_only_range_keeps_default_saturation_and_value():
    color = parse_color("175-5")
    assert color.wraps and color.sat_lo == NAMED_COLORS["red"].sat_lo


@pytest.mark.parametrize("spec, words", [
    ("violet", "unknown colour"),
    ("10-20,30", "H1-H2"),
    ("10-200", "outside 0..179"),
    ("a-b,1-2,3-4", "unknown colour"),
    ("10-20,200-100,0-255", "low-high"),
])
def test_bad_colours_say_what_is_wrong(spec, words):
    with pytest.raises(ColorError, match=words):
        parse_color(spec)


def test_several_colours_joined_with_plus():
    assert [c.name for c in parse_colors("red+100-130,120-255,70-255+green")] == \
        ["red", "100-130,120-255,70-255", "green"]


def test_swatch_lies_inside_its_own_range():
    import cv2
    import numpy as np
    for color in NAMED_COLORS.values():
        pixel = np.uint8([[color.swatch_bgr()]])
        h, s, v = cv2.cvtColor(pixel, cv2.COLOR_BGR2HSV)[0, 0]
        inside_hue = (color.hue_lo <= h <= 179 or h <= color.hue_hi) if color.wraps \
            else color.hue_lo <= h <= color.hue_hi
        assert inside_hue and color.sat_lo <= s and color.val_lo <= v, color.name


def test_color_range_validates_limits():
    with pytest.raises(ColorError):
        ColorRange("x", 0, 10, sat_lo=300)
