"""A belt that does not fit the station is refused (issue 24): over the robot's platform, or over
the drop-off bin's centre where the bottles are released; one over the calibration boards is
named (the camera cannot see them)."""
import numpy as np

from conveyor_belt_description.path import BeltPath
from ur5e_pybullet.layout_check import belt_conflicts, belt_hides

BASE, BIN = (0.0, 0.0), (0.55, 0.0)      # layout.yaml's base_station and dropoff_bin
BOARDS = {"checkerboard": (-0.52, -0.28, -0.325, -0.01), "charuco_board": (-0.525, 0.018, -0.325, 0.29)}  # their AABBs


def belt(shape, length, radius=0.6, y=0.5):
    return BeltPath(shape, length, 0.30, radius, np.array([0.0, y, 0.75]), 0.0)


def test_the_shipped_belts_fit():
    assert belt_conflicts(belt("straight", 2.0), BASE, BIN) == []
    assert belt_conflicts(belt("arc", 1.6), BASE, BIN) == []
    for length in (1.6, 2.0, 3.0):  # turning left, away from the robot: clear of everything
        assert belt_conflicts(belt("arc", length, radius=-0.6), BASE, BIN) == []
        assert belt_hides(belt("arc", length, radius=-0.6), BOARDS) == []
    assert belt_hides(belt("straight", 2.0), BOARDS) == []


def test_an_arc_over_the_bin_or_a_belt_over_the_platform_is_refused_with_what_is_in_the_way():
    why = belt_conflicts(belt("arc", 2.0), BASE, BIN)
    assert len(why) == 1 and "drop-off bin" in why[0], why
    why = belt_conflicts(belt("straight", 2.0, y=0.2), BASE, BIN)
    assert any("platform" in w for w in why), why


def test_a_right_hand_arc_over_the_boards_is_named_with_the_board():
    why = belt_hides(belt("arc", 1.6), BOARDS)
    assert len(why) == 1 and "charuco_board" in why[0] and "calibration" in why[0], why
    assert len(belt_hides(belt("arc", 2.0), BOARDS)) == 2
