"""The detector's second stage: crops, their targets and the refined detections they map back to."""
import numpy as np
import pytest
import torch
from image_helpers import disc_centre as _disc_centre
from image_helpers import scene as _scene

from ur5e_controller.detection import refine
from ur5e_controller.detection.decode import Detections
from ur5e_controller.detection.refine import CROP, Refiner, apply, crop_matrix, crop_sides
from ur5e_station_tools.detector import refine_net
from ur5e_station_tools.detector.refine_net import RefineNet, targets


def test_the_network_gives_seven_numbers_per_crop():
    out = RefineNet(8)(torch.zeros(5, 3, CROP, CROP))
    assert out.shape == (5, refine.OUTPUTS)


@pytest.mark.parametrize("turns,flip", [(0, False), (1, False), (2, True), (3, True)])
def test_targets_point_at_the_lip_in_the_crop_whatever_its_turn(turns, flip):
    img, boxes, centres = _scene()
    lip, box = centres[1], boxes[1]                       # (100.25, 70.75), 8 px across
    c, side = lip + (2.5, -1.5), 20.0                     # a proposal off the lip
    M = crop_matrix(c[0], c[1], side, turns, flip)
    crop = refine.extract(img, [c], [side], [M])[0].astype(float)
    t = targets(M, lip, box)
    m = (CROP - 1) / 2
    found = _disc_centre(crop, m + t[:2] * CROP, r=12)
    assert np.hypot(*(found - (m + t[:2] * CROP))) < 0.3, f"target {m + t[:2] * CROP}, disc at {found}"
    width = (t[4] - t[2]) * side, (t[5] - t[3]) * side    # box edges, back in frame pixels
    assert np.allclose(width, 8.0, atol=1e-6)


def test_a_perfect_refiner_gives_back_the_true_centre_and_box():
    img, boxes, centres = _scene()
    props = Detections(centres + [[1.7, -2.2], [-3.0, 0.4], [0.5, 2.5]], boxes + 1.0, np.array([0.9, 0.2, 0.05]))

    def perfect(x):  # what a refiner trained to perfection answers, from the crops' own geometry
        cs, sides = props.centres, crop_sides(props.boxes)
        return np.stack([np.concatenate([[8.0], targets(crop_matrix(*c, s), lip, b)])
                         for c, s, lip, b in zip(cs, sides, centres, boxes)])

    out = Refiner(perfect, passes=1).refine(img, props, 0.3)
    order = np.argsort(out.centres[:, 0])
    assert len(out) == 3
    assert np.allclose(out.centres[order], centres[np.argsort(centres[:, 0])], atol=1e-9)
    assert np.allclose(out.boxes[order], boxes[np.argsort(centres[:, 0])], atol=1e-9)


def test_the_refiner_drops_what_it_scores_low_and_merges_duplicates():
    img, boxes, centres = _scene()
    # two proposals on the first lip, one on background
    props = Detections(np.array([centres[0] + 1.0, centres[0] - 1.5, [140.0, 20.0]]),
                       np.array([boxes[0], boxes[0], [136.0, 16.0, 145.0, 25.0]]), np.array([0.8, 0.6, 0.5]))

    def run(x):
        cs, sides = props.centres, crop_sides(props.boxes)
        rows = [np.concatenate([[4.0], targets(crop_matrix(*c, s), centres[0], boxes[0])])
                for c, s in zip(cs[:2], sides[:2])]
        rows.append(np.r_[-4.0, np.zeros(6)])
        return np.stack(rows)

    out = Refiner(run, passes=1).refine(img, props, 0.3)
    assert len(out) == 1 and np.allclose(out.centres[0], centres[0])


def _measuring_refiner(x):
    """A refiner that measures: the centroid and size of the disc in each crop (none: no lip)."""
    out = np.zeros((len(x), refine.OUTPUTS))
    m = (CROP - 1) / 2
    for i, crop in enumerate(x.transpose(0, 2, 3, 1)):
        border = np.concatenate([crop[0], crop[-1], crop[:, 0], crop[:, -1]])
        diff = np.abs(crop - np.median(border, 0)).sum(2)
        if diff.max() < 0.2:
            out[i, 0] = -4.0
            continue
        mask = diff > 0.5 * diff.max()
        yy, xx = np.nonzero(mask)
        t = (np.array([xx.mean(), yy.mean()]) - m) / CROP
        r = np.sqrt(mask.sum() / np.pi) / CROP
        out[i] = [4.0, *t, *(t - r), *(t + r)]
    return out


def test_a_second_pass_centred_on_what_the_first_found_measures_better():
    img, boxes, centres = _scene()
    lip = centres[1]
    # 9 px off an 8 px lip: the first crop (20 px) cuts the disc, and its centroid is pulled in
    props = Detections(np.array([lip + (9.0, 0.0), [140.0, 20.0]]),
                       np.array([boxes[1] + (9.0, 0.0, 9.0, 0.0), [136.0, 16.0, 145.0, 25.0]]), np.array([0.6, 0.5]))
    one = Refiner(_measuring_refiner, passes=1).refine(img, props, 0.3)
    two = Refiner(_measuring_refiner, passes=2).refine(img, props, 0.3)
    assert len(one) == len(two) == 1, "the background proposal was not dropped"
    e1, e2 = np.hypot(*(one.centres[0] - lip)), np.hypot(*(two.centres[0] - lip))
    assert e1 > 0.5 and e2 < 0.25, f"first pass {e1:.2f} px off, second {e2:.2f} px"
    assert two.scores[0] == pytest.approx(1 / (1 + np.exp(-4.0)))  # the mean of two passes at 0.982


def test_apply_clips_boxes_to_the_image():
    c, b, s = apply(np.r_[0.0, 0.0, 0.0, -0.5, -0.5, 0.5, 0.5][None], np.array([[2.0, 3.0]]), np.array([20.0]),
                    image_size=(160, 120))
    assert b[0, 0] == 0.0 and b[0, 1] == 0.0 and s[0] == pytest.approx(0.5)


def test_training_crops_label_lips_and_keep_away_from_them():
    img, boxes, centres = _scene()                        # three lips 8 px across
    rng = np.random.default_rng(0)
    props = (np.array([centres[2] + 0.5, [20.0, 100.0], centres[0] + (7.0, 0.0)]),
             np.array([boxes[2], [16.0, 96.0, 25.0, 105.0], boxes[0] + (7.0, 0.0, 7.0, 0.0)]))
    crops, labels, regs = refine_net.sample_crops(rng, img, boxes, centres, np.zeros((0, 4)), props)
    assert crops.shape[1:] == (CROP, CROP, 3) and len(crops) == len(labels) == len(regs)
    # two jittered crops per lip and the proposal on the third; the one 0.875 of a lip off is not used
    assert labels.sum() == 2 * 3 + 1, labels
    assert (labels == 0).sum() >= 2, "no background crops"
    m = (CROP - 1) / 2
    for crop, lab, reg in zip(crops, labels, regs):
        if lab:  # the target is on the disc, within POSITIVE lip sizes of the crop's centre
            assert np.hypot(*reg[:2]) <= refine_net.POSITIVE / (refine.CONTEXT * np.exp(-0.35)) + 1e-9
            found = _disc_centre(crop.astype(float), m + reg[:2] * CROP, r=10)
            assert np.hypot(*(found - (m + reg[:2] * CROP))) < 0.6
        else:  # background: no lip at the centre, no target
            assert np.abs(crop[15:17, 15:17].astype(float) - 90).max() < 30
            assert not reg.any()


def test_photometric_augmentation_keeps_the_shape_and_range():
    x = refine_net.photometric(np.random.default_rng(1), np.random.default_rng(2).integers(0, 255, (9, CROP, CROP, 3),
                                                                                         dtype=np.uint8))
    assert x.shape == (9, CROP, CROP, 3) and x.dtype == np.float32 and 0 <= x.min() and x.max() <= 1


def _centre_only_refiner(calls):
    """The measuring refiner, but a lip only when it is near the crop's centre (as the trained
    one answers a crop on a bottle's neck with no lip); counts the crops it is given."""
    def run(x):
        calls.append(len(x))
        out = _measuring_refiner(x)
        off = np.hypot(out[:, 1], out[:, 2])
        out[off > 0.25, 0] = -4.0
        return out
    return run


def test_the_second_look_finds_a_lip_whose_cell_was_no_peak():
    img, boxes, centres = _scene()
    lip = centres[1]
    # stage 1's peak sat 10 px beside the lip (on the neck); the lip's own cell was no peak
    peak = Detections(np.array([lip + (10.0, 0.0)]), np.array([boxes[1] + (10.0, 0.0, 10.0, 0.0)]), np.array([0.6]))
    cells = Detections(np.array([lip + (1.0, -0.5), [20.0, 100.0]]),
                       np.array([boxes[1] + (1.0, -0.5, 1.0, -0.5), [16.0, 96.0, 25.0, 105.0]]), np.array([0.3, 0.2]))
    without = Refiner(_centre_only_refiner([]), passes=2, second_look=0).refine(img, peak, 0.3, cells)
    assert len(without) == 0, "the neck crop alone should find nothing"
    found = Refiner(_centre_only_refiner([]), passes=2).refine(img, peak, 0.3, cells)
    assert len(found) == 1, f"the second look found {len(found)} lips, not the one beside the peak"
    assert np.hypot(*(found.centres[0] - lip)) < 0.25, found.centres
    assert found.scores[0] == pytest.approx(1 / (1 + np.exp(-4.0))), "scored over its own passes only"


class _Recording(Refiner):
    """A Refiner that records the crop centres of each of its passes."""

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.centres = []

    def _pass(self, rgb, centres, boxes):
        self.centres.append(np.asarray(centres).copy())
        return super()._pass(rgb, centres, boxes)


def test_the_second_look_skips_cells_a_confident_detection_explains_and_keeps_to_its_budget():
    img, boxes, centres = _scene()
    lip = centres[1]
    peak = Detections(np.array([lip]), np.array([boxes[1]]), np.array([0.9]))
    # cells beside the found lip and on its neck (1.25 lip sizes off): explained by it; then three
    # on background; best first
    near = [lip + (2.0, 0.0), lip + (-3.0, 2.0), lip + (10.0, 0.0)]
    far = [[20.0, 100.0], [140.0, 20.0], [20.0, 20.0]]
    c = np.array(near + far)
    cells = Detections(c, np.concatenate([c - 4.5, c + 4.5], 1), np.array([0.5, 0.4, 0.35, 0.3, 0.2, 0.1]))
    r = _Recording(_centre_only_refiner([]), passes=1, second_look=2)
    out = r.refine(img, peak, 0.3, cells)
    assert len(r.centres) == 2, "the peak's pass, then one second look"
    np.testing.assert_array_equal(r.centres[1], c[3:5], err_msg="not the best two unexplained cells")
    assert len(out) == 1 and np.hypot(*(out.centres[0] - lip)) < 0.25
    # with no confident first-pass detection, the cells beside the lip are read, best first
    weak = Detections(np.array([[140.0, 100.0]]), np.array([[136.0, 96.0, 145.0, 105.0]]), np.array([0.9]))
    r = _Recording(_centre_only_refiner([]), passes=1, second_look=2)
    out = r.refine(img, weak, 0.3, cells)
    np.testing.assert_array_equal(r.centres[1], c[:2])
    assert len(out) == 1 and np.hypot(*(out.centres[0] - lip)) < 0.5, out.centres


def test_extract_without_matrices_crops_as_crop_matrix_does():
    img, _, _ = _scene()
    centres, sides = np.array([[40.3, 30.6], [5.0, 110.0]]), np.array([20.0, 37.5])
    mats = [crop_matrix(*c, s) for c, s in zip(centres, sides)]
    np.testing.assert_array_equal(refine.extract(img, centres, sides), refine.extract(img, centres, sides, mats))
