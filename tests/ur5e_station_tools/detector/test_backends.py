"""The shipped detector on a freshly rendered frame: both backends (the runtime's onnx, the tools'
torch), with and without the refiner."""
import numpy as np
import pytest

from conftest import find_package
from ur5e_controller.detection.backends import DetectorError
from ur5e_controller.detection.backends import make_detector as make_runtime_detector
from ur5e_station_tools.detector.dataset import TRAIN, DatasetGenerator
from ur5e_station_tools.detector.torch_backend import default_weights, make_detector


@pytest.fixture(scope="module")
def frame(station_urdf, tmp_path_factory):
    gen = DatasetGenerator(station_urdf, find_package, seed=11, workdir=str(tmp_path_factory.mktemp("tex")))
    try:
        img, labels, meta = gen.sample(TRAIN)
    finally:
        gen.close()
    return img, np.array([[c["u"], c["v"]] for c in meta["centres"]], float).reshape(-1, 2)


def _nearest(dets, centres):
    """Per true lip, the distance to the nearest detection (px)."""
    if not len(dets):
        return [np.inf] * len(centres)
    d = np.linalg.norm(dets.centres[:, None] - centres[None], axis=2)
    return [float(d[:, j].min()) for j in range(len(centres))]


def test_both_backends_find_the_lips_and_agree(frame):
    img, centres = frame
    assert len(centres) >= 2, "the scene has too few lips for the test"
    onnx = make_detector("onnx").detect(img)
    torch_ = make_detector("torch").detect(img)
    err = _nearest(onnx, centres)
    assert max(err) < 3.0, f"a lip without a detection within 3 px: {err}"
    assert len(onnx) == len(torch_)
    o, t = np.argsort(onnx.centres[:, 0]), np.argsort(torch_.centres[:, 0])
    assert np.allclose(onnx.centres[o], torch_.centres[t], atol=0.05)
    assert np.allclose(onnx.scores[o], torch_.scores[t], atol=1e-3)


def test_the_refiner_can_be_switched_off_and_changes_the_answer(frame):
    img, centres = frame
    one = make_detector("onnx", refiner="none")
    two = make_detector("onnx")
    assert one.refiner is None and two.refiner is not None
    a, b = one.detect(img), two.detect(img)
    ea, eb = _nearest(a, centres), _nearest(b, centres)
    assert max(ea) < 3.0 and max(eb) < 3.0
    assert not np.allclose(sorted(ea), sorted(eb)), "the second stage did not move any centre"


def test_a_missing_or_wrong_refiner_is_a_clear_error(tmp_path):
    with pytest.raises(DetectorError, match="no refiner weights"):
        make_detector("torch", refiner=str(tmp_path / "nothing.pt"))
    with pytest.raises(DetectorError, match="no ONNX refiner"):
        make_detector("onnx", refiner=str(tmp_path / "nothing.onnx"))
    with pytest.raises(DetectorError, match="cannot load the refiner"):
        make_detector("torch", refiner=default_weights())  # stage-1 weights are not a refiner


def test_the_runtime_refuses_the_torch_backend_and_says_what_to_run(frame):
    """A cell runs the ONNX weights; the torch backend is the tools' (no torch on a cell)."""
    with pytest.raises(DetectorError, match="training tools.*use backend 'onnx'"):
        make_runtime_detector("torch")
    with pytest.raises(DetectorError, match="unknown detection backend 'tensorflow': onnx or ultralytics"):
        make_runtime_detector("tensorflow")
    img, centres = frame
    assert max(_nearest(make_runtime_detector("onnx").detect(img), centres)) < 3.0


def test_the_second_look_is_set_by_the_caller_and_a_bad_count_is_a_clear_error(frame):
    img, centres = frame
    from ur5e_controller.detection.refine import SECOND_LOOK_MAX

    assert make_detector("onnx").refiner.second_look == SECOND_LOOK_MAX
    off = make_detector("onnx", second_look=0)
    assert off.refiner.second_look == 0
    assert max(_nearest(off.detect(img), centres)) < 3.0
    assert make_detector("onnx", refiner="none", second_look=3).refiner is None
    for bad in (-1, 2.5, "8", True):
        with pytest.raises(DetectorError, match="second_look"):
            make_detector("onnx", second_look=bad)
