"""The network's output shapes, target encoding, decoding, NMS, metrics."""
import numpy as np
import pytest
import torch

from ur5e_controller.detection.decode import STRIDE, Detections, box_iou, decode, nms, preprocess, secondary
from ur5e_station_tools.detector.metrics import average_precision, evaluate
from ur5e_station_tools.detector.model import LipNet, encode_targets, loss_fn


def test_output_shape_is_one_cell_per_8_input_pixels():
    net = LipNet(24).eval()
    x = torch.from_numpy(preprocess(np.zeros((480, 640, 3), np.uint8)))
    assert x.shape == (1, 3, 240, 320)
    assert net(x).shape == (1, 5, 30, 40)
    x = torch.from_numpy(preprocess(np.zeros((300, 410, 3), np.uint8)))  # padded up to multiples of 8
    assert x.shape[2] % STRIDE == 0 and x.shape[3] % STRIDE == 0


def test_encoding_then_decoding_recovers_centres_and_boxes():
    # two lips, input coordinates (320 x 240 input of a 640 x 480 frame)
    centres_in = np.array([[100.3, 60.7], [250.9, 180.2]])
    boxes_in = np.array([[c[0] + 0.5 - 9, c[1] + 0.5 - 8, c[0] + 0.5 + 9, c[1] + 0.5 + 8] for c in centres_in])
    heat, reg, mask = encode_targets(boxes_in, centres_in, (40, 30))
    assert mask.sum() == 2 and heat.max() == 1.0
    out = np.full((5, 30, 40), -20.0, np.float32)
    iy, ix = np.nonzero(mask)
    out[0, iy, ix] = 5.0
    off = reg[0:2, iy, ix]
    out[1:3, iy, ix] = np.log(off / (1 - off))  # inverse sigmoid
    out[3:5, iy, ix] = reg[2:4, iy, ix]
    d = decode(out, score_threshold=0.5)
    order = np.argsort(d.centres[:, 0])
    full = 2 * centres_in + 0.5  # input pixel -> full-frame pixel
    np.testing.assert_allclose(d.centres[order], full, atol=1e-4)
    np.testing.assert_allclose(d.boxes[order], 2 * boxes_in, atol=1e-3)


def test_nms_keeps_the_best_of_overlapping_boxes():
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [50, 50, 60, 60]], float)
    assert nms(boxes, np.array([0.9, 0.95, 0.5])) == [1, 2]
    assert box_iou(boxes[:1], boxes[:1])[0, 0] == pytest.approx(1.0)
    assert box_iou(boxes[:1], boxes[2:])[0, 0] == 0.0


def test_the_loss_is_lower_for_a_perfect_prediction():
    centres_in = np.array([[100.0, 60.0]])
    boxes_in = np.array([[91, 52, 110, 69]], float)
    heat, reg, mask = encode_targets(boxes_in, centres_in, (40, 30))
    t = lambda a: torch.from_numpy(a[None])  # noqa: E731
    good = torch.full((1, 5, 30, 40), -8.0)
    iy, ix = np.nonzero(mask)
    good[0, 0, iy, ix] = 8.0
    off = reg[0:2, iy, ix]
    good[0, 1:3, iy, ix] = torch.from_numpy(np.log(off / (1 - off))).float()
    good[0, 3:5, iy, ix] = torch.from_numpy(reg[2:4, iy, ix]).float()
    bad = torch.zeros((1, 5, 30, 40))
    lg, _ = loss_fn(good, t(heat), t(reg), t(mask))
    lb, _ = loss_fn(bad, t(heat), t(reg), t(mask))
    assert float(lg) < 0.1 * float(lb)


def test_metrics():
    gt_b = [np.array([[0, 0, 10, 10], [20, 20, 30, 30]], float)]
    gt_c = [np.array([[4.5, 4.5], [24.5, 24.5]])]
    perfect = Detections(np.array([[4.5, 4.5], [25.0, 24.5]]), gt_b[0], np.array([0.9, 0.8]))
    m = evaluate([perfect], gt_b, gt_c)
    assert m["ap50"] == pytest.approx(1.0) and m["precision"] == 1.0 and m["recall"] == 1.0
    assert m["center_error_px_p50"] == pytest.approx(0.25)
    half = Detections(np.array([[4.5, 4.5], [80, 80]]), np.array([[0, 0, 10, 10], [75, 75, 85, 85]], float), np.array([0.9, 0.8]))
    m = evaluate([half], gt_b, gt_c)
    assert m["recall"] == 0.5 and m["precision"] == 0.5 and m["ap50"] == pytest.approx(0.5)
    assert average_precision([], 3) == 0.0


def test_secondary_cells_are_the_cells_above_threshold_that_decode_passes_over():
    out = np.full((5, 30, 40), -20.0, np.float32)
    out[1:3] = 0.0       # offsets at the cell centre
    out[3:5] = 2.0       # boxes e^2 input px
    out[0, 10, 10] = 3.0    # a peak
    out[0, 10, 11] = 1.0    # beside it: no peak (score 0.73)
    out[0, 11, 10] = 0.5    # beside it: no peak (score 0.62)
    out[0, 10, 9] = -4.0    # beside it, below the threshold (0.018)
    out[0, 20, 5] = -1.0    # a peak of its own (0.27)
    peaks = decode(out, score_threshold=0.05)
    cells = secondary(out, 0.05, image_size=(640, 480))
    assert len(peaks) == 2 and len(cells) == 2
    np.testing.assert_allclose(cells.scores, 1 / (1 + np.exp(-np.array([1.0, 0.5]))), rtol=1e-6)  # best first
    # each cell is mapped to the frame as decode maps a peak
    alone = np.full_like(out, -20.0)
    alone[1:] = out[1:]
    alone[0, 10, 11] = 1.0
    d = decode(alone, score_threshold=0.05)
    np.testing.assert_allclose(cells.centres[0], d.centres[0])
    np.testing.assert_allclose(cells.boxes[0], d.boxes[0])
    assert np.allclose(cells.centres[0], [16 * 11.5 - 0.5, 16 * 10.5 - 0.5])  # the cell's centre, full frame
    assert len(secondary(out, 0.7)) == 1 and len(secondary(out, 0.05, max_cells=1)) == 1
