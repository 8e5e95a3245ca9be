"""Message <-> numpy conversions of the controller side (all in one place)."""
from __future__ import annotations

import numpy as np
import rospy
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg
from trajectory_msgs.msg import JointTrajectoryPoint


def trajectory_msg(traj, joint_names, start: float = 0.0, from_current: bool = False) -> JointTrajectoryMsg:
    """ur5e_motion.trajectory.JointTrajectory -> trajectory_msgs/JointTrajectory (start: the sim
    time `start` (header stamp; a follow pick is timed to the bottle), 0: on receipt).

    from_current: leave out the plan's point at time 0 (the joints it was planned from), so the
    arm controller starts from wherever the arm is when the goal arrives and interpolates to the
    next point, as a joint_trajectory_controller does with a first point in the future. For a
    motion away from a disturbed arm (pressed against a bottle, still settling), whose measured
    joints are out of date by the time the goal arrives: a point 0 at time 0 that is not where
    the arm is, is refused."""
    msg = JointTrajectoryMsg()
    if start > 0:
        msg.header.stamp = rospy.Time.from_sec(float(start))
    msg.joint_names = list(joint_names)
    skip = 1 if from_current and len(traj.t) > 1 and float(traj.t[0]) <= 0.0 else 0
    for t, q, qd, qdd in list(zip(traj.t, traj.q, traj.qd, traj.qdd))[skip:]:
        msg.points.append(JointTrajectoryPoint(positions=q.tolist(), velocities=qd.tolist(),
                                               accelerations=qdd.tolist(), time_from_start=rospy.Duration.from_sec(float(t))))
    return msg


def transform_matrix(tf) -> np.ndarray:
    """geometry_msgs/TransformStamped (or Transform) -> (4, 4)."""
    tr = getattr(tf, "transform", tf)
    q, p = tr.rotation, tr.translation
    x, y, z, w = q.x, q.y, q.z, q.w
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = [p.x, p.y, p.z]
    return T


def joint_positions(msg, names) -> np.ndarray:
    """Positions of `names` from a sensor_msgs/JointState (KeyError if one is missing)."""
    idx = {n: i for i, n in enumerate(msg.name)}
    return np.array([msg.position[idx[n]] for n in names])


def holds_something(msg, finger_joints, min_gap: float, max_gap: float, still: float = 0.005) -> bool:
    """Do the fingers (joint_states) rest between min_gap and max_gap, i.e. on an object? Resting:
    both finger joints slower than `still` (m/s or rad/s); an opening or closing gripper passes
    through that range without holding anything."""
    gap = finger_gap(msg, finger_joints)
    if gap is None or not min_gap < gap < max_gap:
        return False
    try:
        idx = [list(msg.name).index(n) for n in finger_joints if n in msg.name]
        v = [abs(msg.velocity[i]) for i in idx] if len(msg.velocity) == len(msg.name) else []
    except (ValueError, AttributeError, TypeError):
        v = []
    return all(x < still for x in v)


def finger_gap(msg, finger_joints) -> "float | None":
    """The gripper's gap (m) from a sensor_msgs/JointState: the sum of the two finger joints (or
    twice a single mimicked one); None when they are not in the message."""
    try:
        q = joint_positions(msg, finger_joints)
    except (KeyError, AttributeError, TypeError):
        return None
    return float(np.sum(q)) if len(q) == 2 else 2.0 * float(q[0])
