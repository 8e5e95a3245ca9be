"""Trajectory interpolation and validation of the simulated arm controller."""
import numpy as np
import pytest

from ur5e_pybullet.errors import TrajectoryError
from ur5e_pybullet.trajectory import PiecewiseTrajectory, Waypoint, start_reference, validate_points

N = 6
LO, HI, VMAX = -np.full(N, 6.28), np.full(N, 6.28), np.full(N, 3.14)
NAMES = [f"j{i}" for i in range(N)]


def wp(t, q, qd=None, qdd=None):
    return Waypoint(t, np.full(N, q, float), None if qd is None else np.full(N, qd, float),
                    None if qdd is None else np.full(N, qdd, float))


def test_cubic_passes_through_points_with_their_velocities():
    pts = [wp(1.0, 0.5, 0.2), wp(2.0, 1.0, 0.0)]
    tr = PiecewiseTrajectory.from_waypoints(pts, np.zeros(N), np.zeros(N))
    for p in pts:
        q, qd, _ = tr.sample(p.t)
        np.testing.assert_allclose(q, p.q, atol=1e-12)
        np.testing.assert_allclose(qd, p.qd, atol=1e-9)
    q0, qd0, _ = tr.sample(0.0)
    np.testing.assert_allclose(q0, 0.0, atol=1e-12)
    np.testing.assert_allclose(qd0, 0.0, atol=1e-12)


def test_quintic_matches_accelerations_and_holds_after_the_end():
    pts = [wp(0.5, 0.2, 0.5, 1.0), wp(1.5, 0.6, 0.0, 0.0)]
    tr = PiecewiseTrajectory.from_waypoints(pts, np.zeros(N), np.zeros(N))
    q, qd, qdd = tr.sample(0.5)
    np.testing.assert_allclose(qdd, 1.0, atol=1e-9)
    q, qd, qdd = tr.sample(5.0)
    np.testing.assert_allclose(q, 0.6, atol=1e-12)
    assert np.all(qd == 0) and np.all(qdd == 0)
    assert tr.duration == pytest.approx(1.5)


def test_linear_when_only_positions():
    tr = PiecewiseTrajectory.from_waypoints([wp(2.0, 1.0)], np.zeros(N), np.zeros(N))
    q, qd, _ = tr.sample(1.0)
    np.testing.assert_allclose(q, 0.5)
    np.testing.assert_allclose(qd, 0.5)


def test_stopping_decelerates_to_rest_within_the_limit():
    qd0 = np.array([1.0, -0.5, 0.2, 0.0, 0.3, -1.5])
    tr = PiecewiseTrajectory.stopping(np.zeros(N), qd0, max_decel=3.0)
    assert tr.duration == pytest.approx(1.5 / 3.0)
    ts = np.linspace(0, tr.duration, 50)
    acc = np.array([tr.sample(t)[2] for t in ts[:-1]])
    assert np.abs(acc).max() <= 3.0 + 1e-9
    _, qd_end, _ = tr.sample(tr.duration + 1e-6)
    np.testing.assert_allclose(qd_end, 0.0)
    q_end = tr.final_position
    np.testing.assert_allclose(q_end, qd0 * tr.duration / 2, atol=1e-9)


@pytest.mark.parametrize("points, fragment", [
    ([], "no points"),
    ([wp(1.0, np.nan)], "NaN"),
    ([wp(1.0, 0.1), wp(1.0, 0.2)], "does not increase"),
    ([wp(1.0, 0.1), wp(0.5, 0.2)], "does not increase"),
    ([wp(-1.0, 0.1)], "negative"),
    ([wp(1.0, 7.0)], "outside its limits"),
    ([wp(1.0, 0.1, 4.0)], "exceeds its limit"),
    ([wp(0.1, 1.0)], "on average"),
    ([wp(0.0, 1.0)], "not the current position"),
])
def test_invalid_trajectories_are_refused_with_a_reason(points, fragment):
    with pytest.raises(TrajectoryError, match=fragment) as e:
        validate_points(points, LO, HI, VMAX, np.zeros(N), NAMES)
    assert e.value.code == TrajectoryError.INVALID_GOAL


def test_wrong_sizes_and_missing_positions_are_refused():
    p = Waypoint(1.0, np.zeros(N - 1))
    with pytest.raises(TrajectoryError, match="expected 6"):
        validate_points([p], LO, HI, VMAX, np.zeros(N), NAMES)
    with pytest.raises(TrajectoryError, match="no positions"):
        validate_points([Waypoint(1.0, None)], LO, HI, VMAX, np.zeros(N), NAMES)


def test_a_valid_trajectory_passes():
    validate_points([wp(1.0, 0.5, 0.1), wp(2.0, 1.0, 0.0)], LO, HI, VMAX, np.zeros(N), NAMES)


def test_a_stamp_just_passed_takes_over_from_the_old_setpoint():
    """A follow correction stamped at t_switch may arrive a few ms after it: its point at time 0
    is the old trajectory's setpoint at the stamp, not where the arm has moved on to since, and
    the joint_trajectory_controller takes it over (CI, 2026-12-18: REJECTED "point 0 has
    time_from_start 0 but is not the current position")."""
    old = PiecewiseTrajectory.from_waypoints([wp(2.0, 1.0, 0.0)], np.zeros(N), np.zeros(N))
    t_switch, now = 1.0, 1.02                       # the goal arrives 20 ms after its stamp
    q_switch = old.sample(t_switch)[0]
    q_now = old.sample(now)[0]
    assert np.max(np.abs(q_now - q_switch)) > 1e-3   # the arm moved on: the old rule refused it
    ref = start_reference(t_switch, q_now, old.sample)
    validate_points([Waypoint(0.0, q_switch), wp(2.0, 1.0)], LO, HI, VMAX, ref, NAMES)
    # an unstamped goal still starts where the arm is
    with pytest.raises(TrajectoryError, match="not the current position"):
        validate_points([Waypoint(0.0, q_switch)], LO, HI, VMAX, start_reference(0.0, q_now, old.sample), NAMES)
