"""Time-parametrized joint trajectories: synchronized joint-space motions and Cartesian
straight lines, with their durations known before they run (ROS-free).

Time parametrization is done by Ruckig (jerk-limited, time-optimal, all joints synchronized to
finish together; microseconds per plan). We use a well-kept library here rather than our own
trapezoidal profiles because jerk limits matter for a real arm and Ruckig also handles non-zero
start states, which replanning during a motion needs. A Cartesian segment is a 1-D Ruckig
profile along the line's length; every sample is solved by the closed-form IK, seeded by the
previous one, and the segment is slowed down uniformly if any joint would exceed its velocity
limit.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np
from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory

from .config import CartesianLimits, PlanningLimits
from .errors import MotionError, UnreachableError
from .kinematics import UR5eKinematics


class PlanningError(MotionError):
    """No acceptable trajectory (limits, a singular or flipping path, a collision)."""


@dataclass
class JointTrajectory:
    """Samples of a joint trajectory: t (N,) s from its start, q / qd / qdd (N, 6).

    phases: (name, t_start, t_end) of the named parts it was built from."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    phases: List[Tuple[str, float, float]] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def final(self) -> np.ndarray:
        return self.q[-1]

    def phase_end(self, name: str) -> float:
        for n, _, t1 in self.phases:
            if n == name:
                return t1
        raise KeyError(name)

    def then(self, other: "JointTrajectory") -> "JointTrajectory":
        """This trajectory followed by `other` (which starts where this one ends, at rest)."""
        if len(self.t) == 0:
            return other
        if np.abs(other.q[0] - self.q[-1]).max() > 1e-6:
            raise PlanningError("trajectories to join do not meet")
        T = self.duration
        return JointTrajectory(
            np.concatenate([self.t, other.t[1:] + T]), np.vstack([self.q, other.q[1:]]),
            np.vstack([self.qd, other.qd[1:]]), np.vstack([self.qdd, other.qdd[1:]]),
            self.phases + [(n, a + T, b + T) for n, a, b in other.phases])

    @staticmethod
    def chain(parts: Sequence["JointTrajectory"]) -> "JointTrajectory":
        out = parts[0]
        for p in parts[1:]:
            out = out.then(p)
        return out


def _calculate(inp: InputParameter, dofs: int) -> Trajectory:
    """Ruckig's time-optimal profile. Ruckig 0.19 fails on some inputs that sit exactly on the
    border between two profile shapes (e.g. 0.08 m at 4 m/s^2 and 40 m/s^3, off by one ulp):
    a jerk limit lowered by a few parts per million moves them off it."""
    jerk = list(inp.max_jerk)
    for rel in (0.0, 1e-6, 1e-4, 1e-2):
        inp.max_jerk = [j * (1.0 - rel) for j in jerk]
        traj = Trajectory(dofs)
        try:
            res = Ruckig(dofs).calculate(inp, traj)
        except RuckigError:
            continue
        if res in (Result.Working, Result.Finished):
            return traj
    raise PlanningError("time parametrization failed (Ruckig found no profile)")


def _time_grid(duration: float, dt: float) -> np.ndarray:
    n = max(1, int(np.ceil(duration / dt - 1e-9)))
    return np.linspace(0.0, duration, n + 1)


def joint_motion(q0: Sequence[float], q1: Sequence[float], limits: PlanningLimits, name: str = "move",
                 velocity_scaling: float = 1.0, acceleration_scaling: float = 1.0, dt: float = 0.02,
                 qd0: Optional[Sequence[float]] = None, qdd0: Optional[Sequence[float]] = None) -> JointTrajectory:
    """Time-optimal, jerk-limited, synchronized motion from q0 (at rest unless qd0/qdd0) to q1 at rest."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    if q0.shape != (6,) or q1.shape != (6,) or not (np.isfinite(q0).all() and np.isfinite(q1).all()):
        raise PlanningError("joint motion needs two finite 6-vectors")
    if not limits.contains(q1, tol=1e-6):
        raise PlanningError(f"target joints {np.round(q1, 3).tolist()} outside the planning limits")
    if not (0 < velocity_scaling <= 1 and 0 < acceleration_scaling <= 1):
        raise PlanningError("velocity and acceleration scaling must be in (0, 1]")
    inp = InputParameter(6)
    inp.current_position = q0.tolist()
    inp.current_velocity = [0.0] * 6 if qd0 is None else list(map(float, qd0))
    inp.current_acceleration = [0.0] * 6 if qdd0 is None else list(map(float, qdd0))
    inp.target_position = q1.tolist()
    inp.target_velocity = [0.0] * 6
    inp.target_acceleration = [0.0] * 6
    inp.max_velocity = (limits.velocity * velocity_scaling).tolist()
    inp.max_acceleration = (limits.acceleration * acceleration_scaling).tolist()
    inp.max_jerk = (limits.jerk * acceleration_scaling).tolist()
    return _sample(_calculate(inp, 6), dt, name)


def _sample(traj: Trajectory, dt: float, name: str) -> JointTrajectory:
    T = traj.duration
    ts = _time_grid(T, dt) if T > 0 else np.zeros(1)     # already there: one point (times must increase)
    q, qd, qdd = (np.empty((len(ts), traj.degrees_of_freedom)) for _ in range(3))
    for i, t in enumerate(ts):
        q[i], qd[i], qdd[i] = traj.at_time(float(t))
    return JointTrajectory(ts, q, qd, qdd, [(name, 0.0, float(T))])


def cartesian_line(kin: UR5eKinematics, q0: Sequence[float], T0: np.ndarray, p1: Sequence[float],
                   limits: PlanningLimits, cart: CartesianLimits, name: str = "line",
                   velocity_scaling: float = 1.0, acceleration_scaling: float = 1.0, dt: float = 0.02,
                   max_step: float = 0.15) -> JointTrajectory:
    """Straight line of the TCP from pose T0 (4, 4) (reached by q0) to position p1, orientation held.

    Raises PlanningError if a sample has no IK solution within the limits, or if consecutive
    samples jump by more than `max_step` rad (the arm would flip through a singularity)."""
    if not (0 < velocity_scaling <= 1 and 0 < acceleration_scaling <= 1):
        raise PlanningError("velocity and acceleration scaling must be in (0, 1]")
    q0 = np.asarray(q0, float)
    p0, p1 = T0[:3, 3].copy(), np.asarray(p1, float)
    L = float(np.linalg.norm(p1 - p0))
    if L < 1e-9:
        return JointTrajectory(np.zeros(1), q0[None], np.zeros((1, 6)), np.zeros((1, 6)), [(name, 0.0, 0.0)])
    scale = 1.0
    for _ in range(4):
        inp = InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [L], [0.0], [0.0]
        inp.max_velocity = [cart.max_velocity * velocity_scaling * scale]
        inp.max_acceleration = [cart.max_acceleration * acceleration_scaling * scale]
        inp.max_jerk = [cart.max_jerk * acceleration_scaling * scale]
        prof = _calculate(inp, 1)
        ts = _time_grid(prof.duration, dt)
        s = np.array([prof.at_time(float(t))[0][0] for t in ts])
        T = T0.copy()
        qs = np.empty((len(ts), 6))
        q = q0
        for i, si in enumerate(s):
            T[:3, 3] = p0 + (p1 - p0) * (si / L)
            try:
                q_new = kin.ik_best(T, q, limits)
            except UnreachableError as e:
                raise PlanningError(f"{name}: the straight line leaves the reachable space ({e})") from e
            if np.abs(q_new - q).max() > max_step:
                raise PlanningError(f"{name}: the arm would flip on the straight line (singularity)")
            qs[i] = q = q_new
        qd = np.gradient(qs, ts, axis=0)
        qd[0] = qd[-1] = 0.0
        ratio = float(np.max(np.abs(qd) / (limits.velocity * velocity_scaling)))
        if ratio <= 1.0:
            qdd = np.gradient(qd, ts, axis=0)
            return JointTrajectory(ts, qs, qd, qdd, [(name, 0.0, float(ts[-1]))])
        scale /= ratio * 1.05
    raise PlanningError(f"{name}: cannot keep joint speeds within limits on the straight line")
