import cv2
import numpy as np
import pytest

from huepick.sources import SourceError, is_stream, open_source
from huepick.synthetic import SceneObject
from huepick.tune import circular_mean_hue, suggest_range


def test_folder_and_glob_sources_yield_images_in_name_order(tmp_path):
    for name, value in (("b.png", 20), ("a.png", 10), ("notes.txt", None)):
        path = tmp_path / name
        if value is None:
            path.write_text("not an image")
        else:
            cv2.imwrite(str(path), np.full((8, 8, 3), value, np.uint8))
    for spec in (str(tmp_path), str(tmp_path / "*.png")):
        frames = list(open_source(spec))
        assert [f.name for f in frames] == ["a.png", "b.png"]
        assert [int(f.image[0, 0, 0]) for f in frames] == [10, 20]
    assert not is_stream(str(tmp_path / "a.png"))


def test_an_unreadable_image_is_named(tmp_path):
    (tmp_path / "broken.png").write_bytes(b"\x89PNG but not really")
    with pytest.raises(SourceError, match="broken.png is not a readable image"):
        list(open_source(str(tmp_path / "broken.png")))


def test_an_unknown_source_lists_what_is_accepted(tmp_path):
    with pytest.raises(SourceError, match="camera index .* video .* glob .* 'synthetic'"):
        open_source(str(tmp_path / "nothing-here"))


def test_synthetic_scenes_hold_still_then_move():
    frames = list(open_source("synthetic", colors=["red"], limit=14))
    positions = [tuple(f.truth.objects[0]["world"]) for f in frames]
    assert len(set(positions[:12])) == 1 and positions[12] != positions[0]


def test_tune_measures_a_wrapping_red_around_its_circular_mean(synthetic):
    assert circular_mean_hue(np.array([178, 2], np.uint8)) == pytest.approx(0.0, abs=1e-6)
    frame, truth = synthetic.render([SceneObject("red", 0, 0, 18, bgr=(30, 10, 200))], specks=0)
    u, v = (int(round(c)) for c in truth.objects[0]["pixel"])
    suggestion = suggest_range(frame, (u - 6, v - 6, 13, 13))
    assert suggestion.color.wraps  # 17x-ish to single digits, not 2-178
    assert suggestion.inside > 0.95 and suggestion.outside < 0.01


def test_the_sort_table_stays_still_until_a_token_is_carried_away():
    frames = open_source("synthetic", "sort", colors=["red", "blue"], limit=3)
    iterator = iter(frames)
    first = next(iterator)
    second = next(iterator)
    assert second.truth.objects == first.truth.objects and len(first.truth.objects) == 4
    token = first.truth.objects[0]["world"]
    assert frames.scene.carry((token[0] + 5, token[1] - 5), (-80.0, -50.0))
    assert not frames.scene.carry((500.0, 500.0), (0.0, 0.0))  # nothing lies there
    third = next(iterator)
    moved = [o["world"][:2] for o in third.truth.objects]
    assert [-80.0, -50.0] in moved and token[:2] not in moved
    assert not (third.image == second.image).all()
