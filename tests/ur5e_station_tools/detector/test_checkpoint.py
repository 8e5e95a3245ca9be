"""Checkpoints load as weights only (issue 25): a .pt file is a pickle, and one a parameter names
must not be able to run code when it is loaded."""
import os
import pickle

import numpy as np
import pytest
import torch

from conftest import find_package
from ur5e_station_tools.detector.train import _plain, load_checkpoint


@pytest.mark.parametrize("name", ["lip_detector.pt", "lip_refiner.pt"])
def test_the_shipped_checkpoints_load_as_weights_only(name):
    state = load_checkpoint(os.path.join(find_package("ur5e_station_tools"), "models", name))
    assert "model" in state and all(isinstance(v, torch.Tensor) for v in state["model"].values())


class _Boom:
    def __reduce__(self):
        return (os.system, ("touch /tmp/_checkpoint_ran_code",))


def test_a_checkpoint_that_would_run_code_is_refused(tmp_path):
    p = tmp_path / "evil.pt"
    with open(p, "wb") as f:
        pickle.dump({"model": {}, "x": _Boom()}, f)
    with pytest.raises(ValueError, match="not loadable as weights only"):
        load_checkpoint(str(p))
    assert not os.path.exists("/tmp/_checkpoint_ran_code")


def test_plain_values_are_what_weights_only_accepts(tmp_path):
    state = {"model": {"w": torch.zeros(2)}, "val": _plain({"ap50": np.float64(0.99), "n": np.int64(3),
                                                            "xy": np.array([1.0, 2.0])})}
    p = tmp_path / "ok.pt"
    torch.save(state, p)
    back = load_checkpoint(str(p))
    assert back["val"] == {"ap50": 0.99, "n": 3, "xy": [1.0, 2.0]}
