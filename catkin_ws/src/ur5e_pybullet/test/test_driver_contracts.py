#!/usr/bin/env python3
"""rostest of the simulator's driver:=real profile (driver_contracts.test): the contracts of
ros-industrial's robotiq_2f_gripper_action_server and of ur_robot_driver with its
scaled_pos_joint_traj_controller, judged from the outside on sim time (docs/simulation.md,
"Driver profiles"). The tests run in order: the first gripper goal of the run is the
out-of-range one (before any command, the real server never ends it)."""
import math
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
    GripperCommand,
    GripperCommandAction,
    GripperCommandGoal,
)
from rosgraph_msgs.msg import Clock, Log
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectoryPoint
from ur5e_station_msgs.srv import InjectFault, SetSpeedSliderFraction
from ur_dashboard_msgs.msg import RobotMode, SafetyMode

# test-time only: this client keeps an answer that comes before send_goal returns
from ur5e_motion.ros.action_client import SimpleActionClient

ARM_NS = "scaled_pos_joint_traj_controller/follow_joint_trajectory"
GRIP_NS = "gripper"
ARM = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
FINGERS = ["left_finger_joint", "right_finger_joint"]
DPT = 0.102 / 255          # m per position register tick (the server's defaults)
NOT_RUNNING = "Can't accept new action goals. Controller is not running."


class Recorder:
    """Keeps the messages of a topic."""

    def __init__(self, topic, cls, queue_size=5000):
        self.msgs, self.lock, self._last = [], threading.Lock(), None
        self.sub = rospy.Subscriber(topic, cls, self._cb, queue_size=queue_size)

    def _cb(self, m):
        with self.lock:
            self.msgs.append(m)
            self._last = m

    def take(self):
        with self.lock:
            out, self.msgs = self.msgs, []
        return out

    def last(self):
        """The newest message, taken or not."""
        with self.lock:
            return self._last

    def all(self):
        with self.lock:
            return list(self.msgs)


def wait_sim(seconds, timeout=120.0):
    t_end, w0 = rospy.get_time() + seconds, time.time()
    while rospy.get_time() < t_end:
        if time.time() - w0 > timeout:
            raise AssertionError(f"sim time did not advance {seconds} s within {timeout} s wall")
        time.sleep(0.002)


def wait_for(pred, timeout_sim, what, timeout_wall=120.0):
    t_end, w0 = rospy.get_time() + timeout_sim, time.time()
    while not pred():
        if rospy.get_time() > t_end or time.time() - w0 > timeout_wall:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.002)


class TestDriverContracts(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_driver_contracts")
        rospy.wait_for_message("clock", Clock, timeout=120)
        cls.js = Recorder("joint_states", JointState)
        cls.gjs = Recorder("sim/gripper_joint_states", JointState)
        cls.scaling = Recorder("speed_scaling_factor", Float64, queue_size=100)
        cls.running = Recorder("ur_hardware_interface/robot_program_running", Bool, queue_size=50)
        cls.safety = Recorder("ur_hardware_interface/safety_mode", SafetyMode, queue_size=50)
        cls.robot_mode = Recorder("ur_hardware_interface/robot_mode", RobotMode, queue_size=50)
        cls.log = Recorder("/rosout", Log, queue_size=1000)
        cls.arm = SimpleActionClient(ARM_NS, FollowJointTrajectoryAction)
        cls.grip = SimpleActionClient(GRIP_NS, GripperCommandAction)
        assert cls.arm.wait_for_server(rospy.Duration(60)), "no FollowJointTrajectory server"
        assert cls.grip.wait_for_server(rospy.Duration(60)), f"no GripperCommand server at {GRIP_NS}"
        for s in ("sim/set_speed_slider", "sim/inject_fault", "ur_hardware_interface/dashboard/play",
                  "ur_hardware_interface/dashboard/unlock_protective_stop", "ur_hardware_interface/resend_robot_program"):
            rospy.wait_for_service(s, 60)
        cls.slider = rospy.ServiceProxy("sim/set_speed_slider", SetSpeedSliderFraction)
        cls.fault = rospy.ServiceProxy("sim/inject_fault", InjectFault)
        cls.play = rospy.ServiceProxy("ur_hardware_interface/dashboard/play", Trigger)
        cls.unlock = rospy.ServiceProxy("ur_hardware_interface/dashboard/unlock_protective_stop", Trigger)
        cls.resend = rospy.ServiceProxy("ur_hardware_interface/resend_robot_program", Trigger)
        wait_for(lambda: cls.js.last() is not None and cls.gjs.last() is not None, 30, "joint states")

    # ------------------------------------------------------------------ helpers
    def joints(self):
        m = self.js.last()
        return np.array([m.position[m.name.index(n)] for n in ARM])

    def gap(self):
        """The fingers' gap from a gripper joint state stamped now or later in sim time (on a
        loaded machine the last one received can be from before the motion ended)."""
        now = rospy.get_time()
        wait_for(lambda: self.gjs.last() is not None and self.gjs.last().header.stamp.to_sec() >= now, 5,
                 "a gripper joint state stamped after now")
        m = self.gjs.last()
        return m.position[m.name.index(FINGERS[0])] + m.position[m.name.index(FINGERS[1])]

    def traj_goal(self, q, duration):
        g = FollowJointTrajectoryGoal()
        g.trajectory.joint_names = list(ARM)
        g.trajectory.points = [JointTrajectoryPoint(positions=list(q), velocities=[0.0] * 6,
                                                    time_from_start=rospy.Duration(duration))]
        return g

    def run_traj(self, q, duration):
        """Send a trajectory from rest; (sim s from the send to the arm within 2 mrad of q, state)."""
        self.js.take()
        t_send = rospy.get_time()
        self.arm.send_goal(self.traj_goal(q, duration))
        self.assertTrue(self.arm.wait_for_result(rospy.Duration(60)), "trajectory did not finish")
        wait_sim(0.1)
        t_end = None
        for m in self.js.take():
            p = np.array([m.position[m.name.index(n)] for n in ARM])
            if np.abs(p - q).max() < 0.002:
                t_end = m.header.stamp.to_sec()
                break
        self.assertIsNotNone(t_end, f"the arm never came within 2 mrad of the goal: {self.joints() - q}")
        return t_end - t_send, self.arm.get_state()

    def logged(self, text):
        return any(text in m.msg for m in self.log.all())

    # ------------------------------------------------------------------ gripper
    def test_01_an_out_of_range_effort_goal_is_accepted_moves_nothing_and_never_ends(self):
        gap0 = self.gap()
        self.grip.send_goal(GripperCommandGoal(command=GripperCommand(position=0.0, max_effort=0.0)))
        wait_sim(3.0)
        self.assertEqual(self.grip.get_state(), GoalStatus.ACTIVE,
                         "the real server accepts an out-of-range goal and never ends it (no command issued yet)")
        self.assertAlmostEqual(self.gap(), gap0, delta=1e-4, msg="the fingers moved on an out-of-range goal")
        wait_for(lambda: self.logged("Goal gripper effort out of range (30.000000 to 100.000000 N): 0.000000 N"),
                 5, "the real server's warning on /rosout")
        self.grip.cancel_goal()
        self.assertTrue(self.grip.wait_for_result(rospy.Duration(30)), "cancel not answered")
        self.assertEqual(self.grip.get_state(), GoalStatus.PREEMPTED)

    def test_02_a_close_and_an_open_report_the_register_semantics(self):
        fb = []
        t0 = rospy.get_time()
        self.grip.send_goal(GripperCommandGoal(command=GripperCommand(position=0.0, max_effort=50.0)),
                            feedback_cb=lambda f: fb.append(rospy.get_time()))
        self.assertTrue(self.grip.wait_for_result(rospy.Duration(30)), "close did not finish")
        t1 = rospy.get_time()
        self.assertEqual(self.grip.get_state(), GoalStatus.SUCCEEDED)
        res = self.grip.get_result()
        wait_sim(0.1)
        self.assertLess(self.gap(), 0.001, f"fingers at {self.gap() * 1000:.2f} mm after a close to 0")
        self.assertTrue(res.reached_goal and not res.stalled, f"close on nothing: {res}")
        # position = gPO * dist_per_tick + min_gap: rPR int(0.085 / 0.0004) = 212 reached
        self.assertAlmostEqual(res.position, 212 * DPT - 0.017, delta=1e-6,
                               msg="the result's position must be the register's (inverted), not the gap")
        rate = len(fb) / (t1 - t0)
        self.assertTrue(35.0 < rate < 60.0, f"feedback at {rate:.1f} Hz of sim time (status rate 50 Hz)")
        self.grip.send_goal(GripperCommandGoal(command=GripperCommand(position=0.085, max_effort=30.0)))
        self.assertTrue(self.grip.wait_for_result(rospy.Duration(30)), "open did not finish")
        res = self.grip.get_result()
        wait_sim(0.1)
        self.assertAlmostEqual(self.gap(), 0.085, delta=0.0005)
        self.assertTrue(res.reached_goal, f"open: {res}")
        self.assertAlmostEqual(res.position, -0.017, delta=1e-6, msg="open reports min_gap (gPO 0)")

    def test_03_an_out_of_range_goal_after_a_command_ends_as_that_command_did(self):
        gap0 = self.gap()
        self.grip.send_goal(GripperCommandGoal(command=GripperCommand(position=0.1, max_effort=50.0)))
        self.assertTrue(self.grip.wait_for_result(rospy.Duration(10)),
                        "the real server ends it at the next status (the last command's echo matches)")
        self.assertEqual(self.grip.get_state(), GoalStatus.SUCCEEDED)
        res = self.grip.get_result()
        self.assertAlmostEqual(res.position, -0.017, delta=1e-6, msg="the last (open) command's result")
        self.assertAlmostEqual(self.gap(), gap0, delta=1e-4, msg="the fingers moved on an out-of-range goal")

    # ------------------------------------------------------------------ joint states
    def test_04_no_finger_joints_on_joint_states_but_on_sim_gripper_joint_states(self):
        wait_sim(0.2)
        m = self.js.last()
        self.assertEqual(list(m.name), sorted(ARM), "the six arm joints, in ros_control's (sorted) order")
        for n in FINGERS:
            self.assertNotIn(n, m.name)
            self.assertIn(n, self.gjs.last().name)
        # rviz still sees the fingers: the second robot_state_publisher's TF from sim/gripper_joint_states
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        t = buf.lookup_transform("robotiq_coupling", "left_finger", rospy.Time(0), rospy.Duration(30))
        g = self.gjs.last()
        self.assertAlmostEqual(t.transform.translation.x, g.position[g.name.index(FINGERS[0])], delta=1e-3,
                               msg="no finger TF from sim/gripper_joint_states")

    def test_05_joint_states_at_500_hz_of_sim_time(self):
        self.js.take()
        wait_sim(2.0)
        ns = np.array([m.header.stamp.to_nsec() for m in self.js.take()], dtype=np.int64)
        # a loaded machine may drop some in transport (the test's queue): the stamps say the rate
        self.assertGreater(len(ns), 500, f"only {len(ns)} joint states in 2 s of sim time")
        d = np.diff(ns)
        self.assertTrue(np.all(d > 0), "joint state stamps must increase")
        self.assertEqual(int(np.median(d)), 2_000_000, f"median spacing {np.median(d) / 1e6:.3f} ms, not 2 ms")
        self.assertGreaterEqual(int(d.min()), 2_000_000 - 1000, f"stamps {d.min() / 1e6:.3f} ms apart")
        self.assertTrue(np.all(np.abs((ns + 1000) % 2_000_000 - 1000) <= 1000), "stamps off the 2 ms grid")
        rate = (len(ns) - 1) / ((ns[-1] - ns[0]) * 1e-9)
        self.assertGreater(rate, 0.8 * 500.0, f"joint_states received at {rate:.1f} Hz of sim time")

    # ------------------------------------------------------------------ speed scaling
    def test_06_the_speed_slider_at_half_doubles_a_trajectorys_time(self):
        q0 = self.joints()
        q1 = q0 + np.array([0.4, -0.2, 0.3, 0.2, 0.3, -0.4])
        full, st = self.run_traj(q1, 1.5)
        self.assertEqual(st, GoalStatus.SUCCEEDED)
        self.assertAlmostEqual(full, 1.5, delta=0.15, msg=f"at slider 1.0 the 1.5 s trajectory took {full:.3f} s")
        self.assertFalse(self.slider(1.5).success, "a fraction above 1 must be refused")
        self.assertFalse(self.slider(math.nan).success, "NaN must be refused")
        self.assertTrue(self.slider(0.5).success)
        try:
            wait_for(lambda: self.scaling.last() is not None and abs(self.scaling.last().data - 0.5) < 1e-9,
                     2, "speed_scaling_factor 0.5")
            half, st = self.run_traj(q0, 1.5)
            self.assertEqual(st, GoalStatus.SUCCEEDED)
            self.assertTrue(1.9 < half / full < 2.1, f"at slider 0.5 it took {half:.3f} s, at 1.0 {full:.3f} s")
        finally:
            self.assertTrue(self.slider(1.0).success)

    # ------------------------------------------------------------------ protective stop
    def test_07_a_protective_stop_ends_the_goal_and_needs_unlock_and_play(self):
        wait_for(lambda: self.running.last() is not None and self.running.last().data, 5, "program running")
        self.assertEqual(self.robot_mode.last().mode, RobotMode.RUNNING)
        q0 = self.joints()
        self.arm.send_goal(self.traj_goal(q0 + np.array([1.0, 0.0, 0.0, 0.0, 0.0, 1.2]), 3.0))
        wait_sim(1.0)
        self.assertEqual(self.arm.get_state(), GoalStatus.ACTIVE)
        r = self.fault(kind="protective_stop", start=0.0, duration=0.0, params_yaml="")
        self.assertTrue(r.success, r.message)
        t_stop = rospy.get_time()
        self.assertTrue(self.arm.wait_for_result(rospy.Duration(10)), "the goal did not end on the protective stop")
        # ur_robot_driver: controller_stopper stops the controller, whose stopping() cancels the goal
        self.assertEqual(self.arm.get_state(), GoalStatus.PREEMPTED, "the real stack preempts the running goal")
        wait_for(lambda: not self.running.last().data, 2, "robot_program_running false")
        wait_for(lambda: self.safety.last().mode == SafetyMode.PROTECTIVE_STOP, 2, "safety_mode PROTECTIVE_STOP")
        wait_for(lambda: self.scaling.last().data == 0.0, 2, "speed_scaling_factor 0")
        wait_sim(0.5)
        v = np.abs(np.array(self.js.last().velocity)).max()
        self.assertLess(v, 0.01, f"the arm still moves at {v:.3f} rad/s 0.5 s after the protective stop")
        q_stop = self.joints()
        self.arm.send_goal(self.traj_goal(q0, 2.0))
        self.assertTrue(self.arm.wait_for_result(rospy.Duration(10)))
        self.assertEqual(self.arm.get_state(), GoalStatus.REJECTED, "a goal while the program does not run")
        res = self.arm.get_result()
        self.assertEqual(res.error_code, FollowJointTrajectoryResult.INVALID_GOAL)
        self.assertEqual(res.error_string, NOT_RUNNING)
        r = self.play()
        self.assertFalse(r.success, "play must fail during a protective stop")
        self.assertIn("Failed", r.message)
        r = self.unlock()
        self.assertFalse(r.success, "unlocking within 5 s of the stop must fail")
        self.assertIn("5s", r.message)
        wait_for(lambda: rospy.get_time() > t_stop + 5.1, 10, "5 s after the protective stop")
        r = self.unlock()
        self.assertTrue(r.success, r.message)
        wait_for(lambda: self.safety.last().mode == SafetyMode.NORMAL, 2, "safety_mode NORMAL after the unlock")
        wait_sim(1.0)
        self.assertFalse(self.running.last().data, "the program must not run again before play")
        self.arm.send_goal(self.traj_goal(q0, 2.0))
        self.assertTrue(self.arm.wait_for_result(rospy.Duration(10)))
        self.assertEqual(self.arm.get_state(), GoalStatus.REJECTED, "unlocked but not played")
        self.assertLess(np.abs(self.joints() - q_stop).max(), 1e-3, "the arm moved while stopped")
        r = self.play()
        self.assertTrue(r.success, r.message)
        wait_for(lambda: self.running.last().data, 3, "robot_program_running true after play")
        wait_for(lambda: self.scaling.last().data == 1.0, 2, "speed_scaling_factor back to the slider")
        _, st = self.run_traj(q0, 2.0)
        self.assertEqual(st, GoalStatus.SUCCEEDED, self.arm.get_result().error_string)

    def test_08_a_program_stop_needs_a_resend_and_the_slider_fault_acts(self):
        r = self.fault(kind="program_stop", start=0.0, duration=0.0, params_yaml="")
        self.assertTrue(r.success, r.message)
        wait_for(lambda: not self.running.last().data, 2, "robot_program_running false")
        self.assertEqual(self.safety.last().mode, SafetyMode.NORMAL)
        self.arm.send_goal(self.traj_goal(self.joints(), 1.0))
        self.assertTrue(self.arm.wait_for_result(rospy.Duration(10)))
        self.assertEqual(self.arm.get_state(), GoalStatus.REJECTED)
        r = self.resend()
        self.assertTrue(r.success, r.message)
        wait_for(lambda: self.running.last().data, 3, "robot_program_running true after resend_robot_program")
        r = self.fault(kind="speed_slider", start=0.0, duration=1.0, params_yaml="{fraction: 0.25}")
        self.assertTrue(r.success, r.message)
        wait_for(lambda: self.scaling.last().data == 0.25, 2, "speed_scaling_factor 0.25 from the fault")
        wait_for(lambda: self.scaling.last().data == 1.0, 3, "the slider back after the fault")
        r = self.fault(kind="protective_stop", start=0.0, duration=2.0, params_yaml="")
        self.assertFalse(r.success, "a protective stop lasts until unlocked: a duration is refused")
        self.assertIn("duration", r.message)


if __name__ == "__main__":
    rostest.rosrun("ur5e_pybullet", "driver_contracts", TestDriverContracts)
