"""Helpers shared by the simulation tests."""
import os

import numpy as np

from conftest import SRC
from ur5e_motion.kinematics import T_BASE_LINK_BASE, UR5eKinematics
from ur5e_pybullet.trajectory import PiecewiseTrajectory, Waypoint

KIN = os.path.join(SRC, "ur5e_description", "config", "ur5e", "default_kinematics.yaml")


class Arm:
    """Moves the TCP with closed-form IK and cubic joint motions (test helper)."""

    def __init__(self, sim):
        tool = np.eye(4)
        tool[2, 3] = 0.145
        self.sim = sim
        self.kin = UR5eKinematics.from_yaml(KIN, tool=tool)
        T_w_bl = np.eye(4)
        p, _ = sim.robot.link_pose("base_link")
        T_w_bl[:3, 3] = p
        self.T_base_w = np.linalg.inv(T_w_bl @ T_BASE_LINK_BASE)

    def tcp_down(self, xyz):
        T = np.eye(4)
        T[:3, 0], T[:3, 2] = [0, 1, 0], [0, 0, -1]
        T[:3, 1] = np.cross(T[:3, 2], T[:3, 0])
        T[:3, 3] = xyz
        return self.T_base_w @ T

    def move(self, xyz, duration):
        q, qd, _ = self.sim.arm.state()
        goal = self.kin.ik_best(self.tcp_down(xyz), q)
        tr = PiecewiseTrajectory.from_waypoints([Waypoint(duration, goal, np.zeros(6))], q, qd)
        self.sim.arm.start(1, tr, self.sim.t)
        for _ in range(int((duration + 1.0) / self.sim.dt)):
            out = self.sim.step()
            if out is not None:
                assert out.code == 0, out.message
                return goal
        raise AssertionError("arm goal did not finish")
