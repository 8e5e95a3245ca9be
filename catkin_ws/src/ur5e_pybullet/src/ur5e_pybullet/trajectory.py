"""Joint trajectories as the simulated arm controller executes them (ROS-free).

A FollowJointTrajectory goal is checked (:func:`validate_points`) and turned into a piecewise
polynomial (:class:`PiecewiseTrajectory`) the way ros_control's joint_trajectory_controller
interpolates: quintic splines where points carry positions, velocities and accelerations,
cubic where they carry positions and velocities, linear where they carry positions only. The
first segment starts from the arm's state when the goal starts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence

import numpy as np

from .errors import TrajectoryError


@dataclass
class Waypoint:
    """One trajectory point. ``t`` s after the trajectory's start; arrays of shape (n,)."""

    t: float
    q: np.ndarray
    qd: Optional[np.ndarray] = None
    qdd: Optional[np.ndarray] = None


def _poly_coeffs(T, q0, v0, a0, q1, v1, a1, order):
    """Coefficients (6, n) of q(tau) = sum_k c_k tau^k on [0, T]."""
    n = q0.shape[0]
    c = np.zeros((6, n))
    if order == 1 or T <= 0.0:
        c[0] = q0 if T > 0 else q1
        if T > 0:
            c[1] = (q1 - q0) / T
        return c
    if order == 3:
        c[0], c[1] = q0, v0
        c[2] = (3.0 * (q1 - q0) - (2.0 * v0 + v1) * T) / T**2
        c[3] = (2.0 * (q0 - q1) + (v0 + v1) * T) / T**3
        return c
    T2, T3, T4, T5 = T * T, T**3, T**4, T**5
    c[0], c[1], c[2] = q0, v0, 0.5 * a0
    h = q1 - q0
    c[3] = (20 * h - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T2) / (2 * T3)
    c[4] = (-30 * h + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T2) / (2 * T4)
    c[5] = (12 * h - 6 * (v1 + v0) * T + (a1 - a0) * T2) / (2 * T5)
    return c


class PiecewiseTrajectory:
    """Piecewise polynomial joint trajectory.

    Args:
        knots: segment boundary times relative to the start, shape (m + 1,), increasing.
        coeffs: per segment coefficients, list of m arrays of shape (6, n).
    """

    def __init__(self, knots: np.ndarray, coeffs: List[np.ndarray]):
        self.knots = np.asarray(knots, float)
        self.coeffs = coeffs
        self.n = coeffs[0].shape[1]

    @property
    def duration(self) -> float:
        return float(self.knots[-1])

    @property
    def final_position(self) -> np.ndarray:
        return self.sample(self.duration)[0]

    def sample(self, t: float):
        """(q, qd, qdd) at time t after the start, each shape (n,); held after the end."""
        if t >= self.knots[-1]:
            i = len(self.coeffs) - 1
            tau = self.knots[-1] - self.knots[-2]
            q, _, _ = _eval(self.coeffs[i], tau)
            return q, np.zeros(self.n), np.zeros(self.n)
        t = max(t, 0.0)
        i = int(np.searchsorted(self.knots, t, side="right") - 1)
        i = min(max(i, 0), len(self.coeffs) - 1)
        return _eval(self.coeffs[i], t - self.knots[i])

    @classmethod
    def from_waypoints(
        cls, points: Sequence[Waypoint], q_start: np.ndarray, qd_start: np.ndarray
    ) -> "PiecewiseTrajectory":
        """Spline through ``points`` starting from the current state (q_start, qd_start)."""
        has_v = all(p.qd is not None for p in points)
        has_a = has_v and all(p.qdd is not None for p in points)
        order = 5 if has_a else (3 if has_v else 1)
        n = len(q_start)
        zero = np.zeros(n)
        pts = list(points)
        if pts[0].t > 0.0:
            start = Waypoint(0.0, np.asarray(q_start, float), np.asarray(qd_start, float), zero)
            pts.insert(0, start)
        knots = [p.t for p in pts]
        coeffs = []
        for p0, p1 in zip(pts[:-1], pts[1:]):
            T = p1.t - p0.t
            coeffs.append(
                _poly_coeffs(
                    T,
                    p0.q,
                    p0.qd if p0.qd is not None else zero,
                    p0.qdd if p0.qdd is not None else zero,
                    p1.q,
                    p1.qd if p1.qd is not None else zero,
                    p1.qdd if p1.qdd is not None else zero,
                    order,
                )
            )
        if not coeffs:  # a single point at t = 0: jump there (as the JTC does)
            knots = [0.0, 1e-9]
            coeffs.append(_poly_coeffs(0.0, pts[0].q, zero, zero, pts[0].q, zero, zero, 1))
        return cls(np.array(knots), coeffs)

    @classmethod
    def stopping(cls, q: np.ndarray, qd: np.ndarray, max_decel: float) -> "PiecewiseTrajectory":
        """Bring every joint to rest together at constant deceleration (<= max_decel rad/s^2)."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        T = float(np.max(np.abs(qd))) / max_decel if max_decel > 0 else 0.0
        T = max(T, 1e-3)
        c = np.zeros((6, len(q)))
        c[0], c[1], c[2] = q, qd, -qd / (2.0 * T)
        return cls(np.array([0.0, T]), [c])

    @classmethod
    def jtc_stop(cls, q: np.ndarray, qd: np.ndarray, duration: float) -> "PiecewiseTrajectory":
        """The joint_trajectory_controller's stop (setHoldPosition): the quintic from (q, qd, 0)
        to (q, -qd, 0) over 2 x duration, of which the first half is kept; it comes to rest after
        `duration` s, 5/8 x qd x duration further on (and ends with an acceleration of -1.5 qd /
        duration, as upstream's does). duration <= 0 holds q at once."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        T = float(duration)
        if not T > 0:
            return cls.hold(q)
        c = np.zeros((6, len(q)))
        c[0], c[1], c[3], c[4] = q, qd, -qd / (2.0 * T * T), qd / (8.0 * T ** 3)
        return cls(np.array([0.0, T]), [c])

    @classmethod
    def hold(cls, q: np.ndarray) -> "PiecewiseTrajectory":
        c = np.zeros((6, len(q)))
        c[0] = q
        return cls(np.array([0.0, 1e-9]), [c])


def _eval(c: np.ndarray, tau: float):
    """Position, velocity, acceleration of a quintic (Horner's scheme: this runs every step)."""
    q = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))
    qd = c[1] + tau * (2.0 * c[2] + tau * (3.0 * c[3] + tau * (4.0 * c[4] + tau * 5.0 * c[5])))
    qdd = 2.0 * c[2] + tau * (6.0 * c[3] + tau * (12.0 * c[4] + tau * 20.0 * c[5]))
    return q, qd, qdd


def start_reference(stamp: float, q_now: np.ndarray, setpoint_at) -> np.ndarray:
    """Where a new goal's first segment starts (what :func:`validate_points` checks it against).

    A stamped goal takes over at its stamp from what the arm is commanded then
    (``setpoint_at(stamp)``), also when the stamp has just passed on arrival: the
    joint_trajectory_controller's trajectory replacement drops the points already passed and
    goes on from the old trajectory's setpoint, it does not refuse them. An unstamped goal starts
    from where the arm is (``q_now``).
    """
    return np.asarray(setpoint_at(stamp)[0] if stamp > 0 else q_now, float)


def validate_points(
    points: Sequence[Waypoint],
    lower: np.ndarray,
    upper: np.ndarray,
    vmax: np.ndarray,
    q_start: np.ndarray,
    names: Sequence[str],
    vel_tolerance: float = 0.02,
) -> None:
    """Check a trajectory against the joint limits; raise :class:`TrajectoryError` if bad.

    Checks: at least one point; finite numbers; array sizes; strictly increasing times from
    t >= 0; every position within [lower, upper]; every given velocity within vmax; and the mean
    speed of every segment (including from ``q_start``, where the arm is when the trajectory
    starts, to the first point) within vmax * (1 + vel_tolerance).
    """
    if not points:
        raise TrajectoryError("trajectory has no points")
    n = len(lower)
    prev_t, prev_q = 0.0, np.asarray(q_start, float)
    for k, p in enumerate(points):
        where = f"point {k}"
        if p.q is None:
            raise TrajectoryError(f"{where}: has no positions")
        for label, arr in (("positions", p.q), ("velocities", p.qd), ("accelerations", p.qdd)):
            if arr is None:
                continue
            if arr.shape != (n,):
                raise TrajectoryError(f"{where}: {label} has {arr.size} values, expected {n}")
            if not np.all(np.isfinite(arr)):
                raise TrajectoryError(f"{where}: {label} contain NaN or inf")
        if not math.isfinite(p.t) or p.t < 0.0:
            raise TrajectoryError(f"{where}: time_from_start {p.t} is negative or not finite")
        if k > 0 and p.t <= prev_t:
            raise TrajectoryError(
                f"{where}: time_from_start {p.t:.6f} s does not increase (previous {prev_t:.6f} s)"
            )
        bad = np.nonzero((p.q < lower - 1e-6) | (p.q > upper + 1e-6))[0]
        if bad.size:
            j = bad[0]
            raise TrajectoryError(
                f"{where}: {names[j]} position {p.q[j]:.4f} rad outside its limits "
                f"[{lower[j]:.4f}, {upper[j]:.4f}]"
            )
        if p.qd is not None:
            bad = np.nonzero(np.abs(p.qd) > vmax * (1 + vel_tolerance))[0]
            if bad.size:
                j = bad[0]
                raise TrajectoryError(
                    f"{where}: {names[j]} velocity {p.qd[j]:.4f} rad/s exceeds its limit "
                    f"{vmax[j]:.4f} rad/s"
                )
        dt = p.t - prev_t
        if dt > 0:
            mean_v = np.abs(p.q - prev_q) / dt
            bad = np.nonzero(mean_v > vmax * (1 + vel_tolerance))[0]
            if bad.size:
                j = bad[0]
                raise TrajectoryError(
                    f"{where}: {names[j]} would need {mean_v[j]:.4f} rad/s on average to get there "
                    f"in {dt:.4f} s (limit {vmax[j]:.4f} rad/s)"
                )
        elif k == 0 and np.max(np.abs(p.q - prev_q)) > 1e-3:
            raise TrajectoryError(
                "point 0 has time_from_start 0 but is not the current position "
                f"(max difference {np.max(np.abs(p.q - prev_q)):.4f} rad)"
            )
        prev_t, prev_q = p.t, p.q
