"""Training augmentation keeps labels on the lips they label."""
import numpy as np
import pytest
from image_helpers import disc_centre as _disc_centre
from image_helpers import scene as _scene

from ur5e_station_tools.detector.train import _augment


@pytest.mark.parametrize("seed", range(12))
def test_centres_and_boxes_follow_the_pixels(seed):
    img, boxes, centres = _scene()
    out, b, c, ign = _augment(np.random.default_rng(seed), img, boxes, centres, np.zeros((0, 4)))
    assert out.shape == img.shape and 0.0 <= out.min() and out.max() <= 1.0
    assert len(b) == len(c) and len(c) + len(ign) >= 1
    for bi, ci in zip(b, c):
        if min(ci[0], ci[1]) < 8 or ci[0] > img.shape[1] - 9 or ci[1] > img.shape[0] - 9:
            continue  # cut by the border: its centroid is not its centre
        found = _disc_centre(out, ci)
        assert np.hypot(*(found - ci)) < 0.35, f"label at {ci}, disc at {found}"
        box_centre = (bi[:2] + bi[2:]) / 2 - 0.5
        assert np.hypot(*(box_centre - ci)) < 0.35, f"box {bi} not centred on {ci}"
        assert 6.0 < bi[2] - bi[0] < 11.0, f"box width {bi[2] - bi[0]}"


def test_a_lip_pushed_out_of_the_image_becomes_ignored_not_lost():
    rng = np.random.default_rng(0)
    moved = 0
    for _ in range(200):
        img, boxes, centres = _scene(centres=((2.0, 2.0),))
        _, b, c, ign = _augment(rng, img, boxes, centres, np.zeros((0, 4)))
        assert len(c) + len(ign) == 1
        moved += len(ign)
    assert moved > 0, "a lip at the corner never left the image in 200 augmentations"
