"""A belt that does not fit the station is refused (issue 24): over the robot's platform, or over
the drop-off bin's centre where the bottles are released."""
import numpy as np

from conveyor_belt_description.path import BeltPath
from ur5e_pybullet.layout_check import belt_conflicts

BASE, BIN = (0.0, 0.0), (0.55, 0.0)      # layout.yaml's base_station and dropoff_bin


def belt(shape, length, radius=0.6, y=0.5):
    return BeltPath(shape, length, 0.30, radius, np.array([0.0, y, 0.75]), 0.0)


def test_the_shipped_belts_fit():
    assert belt_conflicts(belt("straight", 2.0), BASE, BIN) == []
    assert belt_conflicts(belt("arc", 1.6), BASE, BIN) == []


def test_an_arc_over_the_bin_or_a_belt_over_the_platform_is_refused_with_what_is_in_the_way():
    why = belt_conflicts(belt("arc", 2.0), BASE, BIN)
    assert len(why) == 1 and "drop-off bin" in why[0], why
    why = belt_conflicts(belt("straight", 2.0, y=0.2), BASE, BIN)
    assert any("platform" in w for w in why), why
