#!/usr/bin/env python3
"""rostest of the simulated station (station.test): clock, joint states, camera, arm and gripper
actions, belt, a physical grasp, and bad goals, all judged on sim time and ground truth."""
import math
import threading
import time
import unittest

import numpy as np
import rospkg
import rospy
import rostest
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
    GripperCommandAction,
    GripperCommandGoal,
)
from geometry_msgs.msg import Point, Pose, Quaternion
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import ColorRGBA
from trajectory_msgs.msg import JointTrajectoryPoint
from ur5e_station_msgs.msg import BottleState, BottleStateArray
from ur5e_station_msgs.srv import SetBeltSpeed, SpawnBottle, SpawnBottleRequest

from model_spawner.bottle import BottleSpec, bottle_urdf
from ur5e_motion.kinematics import JOINT_NAMES, UR5eKinematics

# test-time only: the simulator package does not depend on the controller; this client keeps
# an answer that comes before send_goal returns (actionlib's drops it, see action_client.py)
from ur5e_motion.ros.action_client import SimpleActionClient

ARM_NS = "scaled_pos_joint_traj_controller/follow_joint_trajectory"
GRIP_NS = "gripper_controller/gripper_cmd"


class Recorder:
    """Keeps messages of a topic with the time they came in."""

    def __init__(self, topic, cls, queue_size=200):
        self.msgs = []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, cls, self._cb, queue_size=queue_size)

    def _cb(self, m):
        with self.lock:
            self.msgs.append(m)

    def take(self):
        with self.lock:
            out, self.msgs = self.msgs, []
        return out

    def last(self):
        with self.lock:
            return self.msgs[-1] if self.msgs else None


def wait_sim(seconds, timeout=120.0):
    """Sleep `seconds` of sim time (with a wall-time timeout)."""
    t_end = rospy.get_time() + seconds
    w0 = time.time()
    while rospy.get_time() < t_end:
        if time.time() - w0 > timeout:
            raise AssertionError(f"sim time did not advance {seconds} s within {timeout} s wall")
        time.sleep(0.005)


def wait_for(pred, timeout_sim, what, timeout_wall=180.0):
    t_end = rospy.get_time() + timeout_sim
    w0 = time.time()
    while not pred():
        if rospy.get_time() > t_end or time.time() - w0 > timeout_wall:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.005)


class TestStation(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_station")
        rospy.wait_for_message("clock", Clock, timeout=120)
        cls.js = Recorder("joint_states", JointState, queue_size=2000)
        cls.gt = Recorder("sim/ground_truth", BottleStateArray)
        cls.arm = SimpleActionClient(ARM_NS, FollowJointTrajectoryAction)
        cls.grip = SimpleActionClient(GRIP_NS, GripperCommandAction)
        assert cls.arm.wait_for_server(rospy.Duration(60)), "no FollowJointTrajectory server"
        assert cls.grip.wait_for_server(rospy.Duration(60)), "no GripperCommand server"
        rospy.wait_for_service("sim/spawn_bottle", 60)
        cls.spawn = rospy.ServiceProxy("sim/spawn_bottle", SpawnBottle)
        cls.belt = rospy.ServiceProxy("sim/set_belt_speed", SetBeltSpeed)
        cls.tf = tf2_ros.Buffer()
        cls.tfl = tf2_ros.TransformListener(cls.tf)
        rp = rospkg.RosPack()
        tool = np.eye(4)
        tool[2, 3] = 0.145  # tool0 -> gripper_tcp (robotiq_2f85.yaml tcp_offset)
        cls.kin = UR5eKinematics.from_yaml(
            rp.get_path("ur5e_description") + "/config/ur5e/default_kinematics.yaml", tool=tool)
        cls.bottle_urdf = bottle_urdf(BottleSpec())
        wait_for(lambda: cls.js.last() is not None, 30, "joint states")

    # ------------------------------------------------------------------ helpers
    def joints(self):
        m = self.js.last()
        return np.array([m.position[m.name.index(n)] for n in JOINT_NAMES])

    def send_joints(self, q, duration, wait=True):
        g = FollowJointTrajectoryGoal()
        g.trajectory.joint_names = list(JOINT_NAMES)
        g.trajectory.points = [JointTrajectoryPoint(positions=list(q), velocities=[0.0] * 6,
                                                    time_from_start=rospy.Duration(duration))]
        self.arm.send_goal(g)
        if wait:
            self.assertTrue(self.arm.wait_for_result(rospy.Duration(duration + 30)), "trajectory did not finish")
            return self.arm.get_result()

    def T_base_world(self):
        t = self.tf.lookup_transform("base", "world", rospy.Time(0), rospy.Duration(10))
        q = t.transform.rotation
        x, y, z, w = q.x, q.y, q.z, q.w
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]
        return T

    def tcp_down_joints(self, xyz, seed):
        T = np.eye(4)
        T[:3, 0], T[:3, 2] = [0, 1, 0], [0, 0, -1]
        T[:3, 1] = np.cross(T[:3, 2], T[:3, 0])
        T[:3, 3] = xyz
        return self.kin.ik_best(self.T_base_world() @ T, seed)

    def bottle(self, bid):
        m = self.gt.last()
        for b in (m.bottles if m else []):
            if b.id == bid:
                return b
        return None

    def spawn_at(self, xyz, name):
        req = SpawnBottleRequest(name=name, model_xml=self.bottle_urdf,
                                 pose=Pose(Point(*xyz), Quaternion(0, 0, 0, 1)), color=ColorRGBA(0.9, 0.3, 0.1, 1),
                                 match_belt_velocity=True, lip_diameter=0.02, height=BottleSpec().height)
        res = self.spawn(req)
        self.assertTrue(res.success, res.message)
        wait_for(lambda: self.bottle(res.id) is not None, 5, f"{name} in the ground truth")
        return res.id

    # ------------------------------------------------------------------ tests
    def test_01_clock_advances(self):
        t0 = rospy.get_time()
        wait_for(lambda: rospy.get_time() - t0 > 0.2, 30, "sim time to advance 0.2 s")

    def test_02_joint_states_at_least_100_hz_sim_time(self):
        self.js.take()
        wait_sim(2.0)
        msgs = self.js.take()
        stamps = np.array([m.header.stamp.to_sec() for m in msgs])
        rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        self.assertGreaterEqual(rate, 100.0, f"joint_states at {rate:.1f} Hz sim time")
        for n in JOINT_NAMES:
            self.assertIn(n, msgs[-1].name)

    def test_03_camera_at_its_rate_with_matching_camera_info(self):
        imgs, infos = Recorder("ur5e/camera/image_raw", Image), Recorder("ur5e/camera/camera_info", CameraInfo)
        wait_sim(4.0)
        im, inf = imgs.take(), infos.take()
        imgs.sub.unregister()
        infos.sub.unregister()
        rate = float(rospy.get_param("/ur5e_sim/camera/rate"))
        stamps = np.array([m.header.stamp.to_sec() for m in im[1:]])
        self.assertGreater(len(stamps), 10, "too few camera frames")
        measured = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        self.assertAlmostEqual(measured, rate, delta=0.1 * rate, msg=f"camera at {measured:.2f} Hz, configured {rate}")
        info_by_stamp = {m.header.stamp: m for m in inf}
        for m in im[1:-1]:
            self.assertIn(m.header.stamp, info_by_stamp, "an image without a camera_info of the same stamp")
            ci = info_by_stamp[m.header.stamp]
            self.assertEqual((ci.width, ci.height), (m.width, m.height))
            self.assertEqual(ci.header.frame_id, m.header.frame_id)
            self.assertEqual(m.encoding, "rgb8")
            self.assertEqual(len(m.data), m.width * m.height * 3)

    def test_04_bottle_moves_at_belt_speed(self):
        speed = float(rospy.get_param("/ur5e_sim/belt/speed"))
        bid = self.spawn_at((-0.8, 0.50, 0.7505), "speed_probe")
        wait_sim(0.5)
        b0, t0 = self.bottle(bid), self.gt.last().header.stamp.to_sec()
        wait_sim(3.0)
        b1, t1 = self.bottle(bid), self.gt.last().header.stamp.to_sec()
        v = (b1.pose.position.x - b0.pose.position.x) / (t1 - t0)
        self.assertAlmostEqual(v, speed, delta=0.02 * speed, msg=f"bottle at {v:.4f} m/s, belt at {speed}")
        self.assertEqual(b1.state, BottleState.ON_BELT)

    def test_05_trajectory_goal_ends_at_its_last_point(self):
        q0 = self.joints()
        target = q0 + np.array([0.3, -0.2, 0.25, 0.1, 0.2, -0.3])
        res = self.send_joints(target, 2.0)
        self.assertEqual(self.arm.get_state(), GoalStatus.SUCCEEDED, res.error_string)
        self.assertEqual(res.error_code, FollowJointTrajectoryResult.SUCCESSFUL)
        wait_sim(0.1)
        err = np.abs(self.joints() - target).max()
        self.assertLess(err, 0.01, f"arm {err:.4f} rad from the goal")
        self.send_joints(q0, 2.0)

    def test_06_cancel_stops_the_arm_smoothly(self):
        q0 = self.joints()
        self.send_joints(q0 + np.array([1.0, 0.0, 0.0, 0.0, 0.0, 1.5]), 3.0, wait=False)
        wait_sim(1.0)
        self.js.take()
        self.arm.cancel_goal()
        self.assertTrue(self.arm.wait_for_result(rospy.Duration(30)))
        self.assertEqual(self.arm.get_state(), GoalStatus.PREEMPTED)
        wait_sim(1.5)
        msgs = self.js.take()
        v = np.array([[m.velocity[m.name.index(n)] for n in JOINT_NAMES] for m in msgs])
        t = np.array([m.header.stamp.to_sec() for m in msgs])
        self.assertLess(np.abs(v[-1]).max(), 0.01, "arm still moving after the cancel")
        acc = (np.abs(np.diff(v, axis=0)).max(axis=1) / np.diff(t)).max()
        self.assertLess(acc, 6.0, f"stop with {acc:.1f} rad/s^2 is not smooth")
        self.send_joints(q0, 3.0)

    def test_07_gripper_full_close_takes_its_closing_time(self):
        closing = float(rospy.get_param("/ur5e_sim/gripper/closing_time"))
        self.grip.send_goal_and_wait(GripperCommandGoal(command=_gc(0.085)), rospy.Duration(30))
        try:
            self.js.take()
            self.grip.send_goal(GripperCommandGoal(command=_gc(0.0)))
            self.assertTrue(self.grip.wait_for_result(rospy.Duration(30)))
            wait_sim(0.2)
            res = self.grip.get_result()
            self.assertTrue(res.reached_goal and not res.stalled, f"close on nothing: {res}")
            msgs = self.js.take()
            gap = np.array([m.position[m.name.index("left_finger_joint")] + m.position[m.name.index("right_finger_joint")]
                            for m in msgs])
            t = np.array([m.header.stamp.to_sec() for m in msgs])
            # the closing speed from a line through the samples in mid-stroke: a busy machine may
            # drop a few joint states from the test's queue, which must not shift the figure
            mid = (gap < 0.080) & (gap > 0.005)
            self.assertGreaterEqual(int(mid.sum()), 10, f"too few joint states in mid-stroke: {int(mid.sum())}")
            slope, _ = np.polyfit(t[mid], gap[mid], 1)
            duration = 0.085 / -slope
            self.assertAlmostEqual(duration, closing, delta=0.1 * closing,
                                   msg=f"full close took {duration:.3f} s (from {int(mid.sum())} samples)")
            self.assertLess(gap[-1], 0.0015, "the fingers end closed")
        finally:
            self.grip.send_goal_and_wait(GripperCommandGoal(command=_gc(0.085)), rospy.Duration(30))

    def test_08_a_bottle_between_the_fingers_is_held_lifted_and_released(self):
        self.grip.send_goal_and_wait(GripperCommandGoal(command=_gc(0.085)), rospy.Duration(30))
        self.assertGreater(self.grip.get_result().position, 0.083, "the gripper must be open before the grasp")
        self.assertTrue(self.belt(0.0).success)
        wait_sim(0.5)
        bid = self.spawn_at((0.0, 0.50, 0.7505), "grasp_probe")
        wait_sim(0.5)
        lip = np.array([self.bottle(bid).lip.x, self.bottle(bid).lip.y, self.bottle(bid).lip.z])
        home = self.joints()
        above = self.tcp_down_joints(lip + [0, 0, 0.10], home)
        self.send_joints(above, 3.0)
        grasp = self.tcp_down_joints(lip + [0, 0, -0.012], above)
        self.send_joints(grasp, 1.5)
        self.grip.send_goal(GripperCommandGoal(command=_gc(0.0, 100.0)))
        self.assertTrue(self.grip.wait_for_result(rospy.Duration(30)))
        res = self.grip.get_result()
        self.assertTrue(res.stalled and 0.015 < res.position < 0.025, f"fingers should stop on the lip: {res}")
        wait_sim(0.2)
        self.assertEqual(self.bottle(bid).state, BottleState.GRASPED)
        lift = self.tcp_down_joints(lip + [0, 0, 0.15], grasp)
        self.send_joints(lift, 1.5)
        wait_sim(0.2)
        b = self.bottle(bid)
        self.assertEqual(b.state, BottleState.GRASPED)
        self.assertAlmostEqual(b.lip.z, lip[2] + 0.162, delta=0.005, msg="the bottle did not rise with the gripper")
        self.grip.send_goal_and_wait(GripperCommandGoal(command=_gc(0.085)), rospy.Duration(30))
        wait_sim(1.0)
        b = self.bottle(bid)
        self.assertNotEqual(b.state, BottleState.GRASPED, "still held after opening")
        self.assertLess(b.lip.z, lip[2] + 0.05, "released, it must fall")
        self.send_joints(home, 3.0)
        self.assertTrue(self.belt(float(rospy.get_param("/ur5e_sim/belt/speed"))).success)

    def test_09_bad_goals_are_rejected_and_the_sim_keeps_running(self):
        q = list(self.joints())
        cases = {
            "unknown joint": (["bogus_joint"] + list(JOINT_NAMES[1:]), [JointTrajectoryPoint(positions=q, time_from_start=rospy.Duration(1))],
                              FollowJointTrajectoryResult.INVALID_JOINTS),
            "missing joints": (list(JOINT_NAMES[:3]), [JointTrajectoryPoint(positions=q[:3], time_from_start=rospy.Duration(1))],
                               FollowJointTrajectoryResult.INVALID_JOINTS),
            "NaN": (list(JOINT_NAMES), [JointTrajectoryPoint(positions=[math.nan] + q[1:], time_from_start=rospy.Duration(1))],
                    FollowJointTrajectoryResult.INVALID_GOAL),
            "non-increasing times": (list(JOINT_NAMES), [JointTrajectoryPoint(positions=q, time_from_start=rospy.Duration(1)),
                                                          JointTrajectoryPoint(positions=q, time_from_start=rospy.Duration(1))],
                                     FollowJointTrajectoryResult.INVALID_GOAL),
            "position limit": (list(JOINT_NAMES), [JointTrajectoryPoint(positions=[q[0], q[1], 4.0] + q[3:], time_from_start=rospy.Duration(5))],
                               FollowJointTrajectoryResult.INVALID_GOAL),
            "velocity limit": (list(JOINT_NAMES), [JointTrajectoryPoint(positions=[q[0] + 2.0] + q[1:], time_from_start=rospy.Duration(0.2))],
                               FollowJointTrajectoryResult.INVALID_GOAL),
            "no points": (list(JOINT_NAMES), [], FollowJointTrajectoryResult.INVALID_GOAL),
        }
        for what, (names, points, code) in cases.items():
            g = FollowJointTrajectoryGoal()
            g.trajectory.joint_names = names
            g.trajectory.points = points
            self.arm.send_goal(g)
            self.assertTrue(self.arm.wait_for_result(rospy.Duration(10)), f"{what}: no answer")
            self.assertEqual(self.arm.get_state(), GoalStatus.REJECTED, f"{what}: not rejected")
            res = self.arm.get_result()
            self.assertEqual(res.error_code, code, f"{what}: error code {res.error_code}")
            self.assertTrue(res.error_string, f"{what}: no reason given")
        self.grip.send_goal(GripperCommandGoal(command=_gc(math.inf)))
        self.assertTrue(self.grip.wait_for_result(rospy.Duration(10)))
        self.assertEqual(self.grip.get_state(), GoalStatus.REJECTED)
        res = self.spawn(SpawnBottleRequest(name="bad", model_xml="<robot", pose=Pose(orientation=Quaternion(0, 0, 0, 1))))
        self.assertFalse(res.success)
        self.assertIn("URDF", res.message)
        self.assertFalse(self.belt(math.nan).success)
        # still alive and still working
        t0 = rospy.get_time()
        wait_for(lambda: rospy.get_time() > t0, 30, "sim time to advance after bad input")
        res = self.send_joints(self.joints(), 0.5)
        self.assertEqual(self.arm.get_state(), GoalStatus.SUCCEEDED, res.error_string)


def _gc(position, effort=0.0):
    from control_msgs.msg import GripperCommand

    return GripperCommand(position=position, max_effort=effort)


if __name__ == "__main__":
    rostest.rosrun("ur5e_pybullet", "station", TestStation)
