#!/usr/bin/env python3
"""rostest: the station on the real-driver profile (see real_driver.test). Ground truth (the
simulator's bottle states) judges; the controller side never reads it."""
import math
import time
import unittest

import numpy as np
import rospy
import rostest
from control_msgs.msg import GripperCommandActionGoal
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from ur5e_station_msgs.msg import BottleEvent, BottleState, ControllerStatus, GripperState, PickEvent
from ur5e_station_msgs.srv import InjectFault, SetSpeedSliderFraction

from ur5e_pybullet.node_faults import kill_node, node_pid

ARM = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]


class TestRealDriver(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_real_driver")
        cls.states, cls.binned, cls.results, cls.status, cls.gripper = {}, [], [], None, None
        cls.grip_goals, cls.js = [], None
        rospy.Subscriber("sim/bottle_events", BottleEvent, cls._on_event, queue_size=500)
        rospy.Subscriber("controller/pick_events", PickEvent,
                         lambda e: e.event == "result" and cls.results.append(e), queue_size=200)
        rospy.Subscriber("controller/status", ControllerStatus, lambda m: setattr(cls, "status", m), queue_size=20)
        rospy.Subscriber("movement/gripper_state", GripperState, lambda m: setattr(cls, "gripper", m), queue_size=5)
        rospy.Subscriber("gripper/goal", GripperCommandActionGoal, lambda m: cls.grip_goals.append(m.goal.command),
                         queue_size=200)
        rospy.Subscriber("joint_states", JointState, lambda m: setattr(cls, "js", m), queue_size=5)
        w0 = time.time()
        while cls.status is None and time.time() - w0 < 300:
            time.sleep(0.2)
        assert cls.status is not None, "the controller never came up"
        cls.slider = rospy.ServiceProxy("sim/set_speed_slider", SetSpeedSliderFraction)
        cls.inject = rospy.ServiceProxy("sim/inject_fault", InjectFault)
        cls.unlock = rospy.ServiceProxy("ur_hardware_interface/dashboard/unlock_protective_stop", Trigger)
        cls.play = rospy.ServiceProxy("ur_hardware_interface/dashboard/play", Trigger)
        cls.auto = rospy.ServiceProxy("controller/auto", SetBool)

    @classmethod
    def _on_event(cls, e):
        if e.event != "state":
            return
        cls.states.setdefault(e.id, []).append((e.header.stamp.to_sec(), e.old_state, e.new_state))
        if e.new_state == BottleState.IN_BIN:
            cls.binned.append(e.id)

    def wait_for(self, cond, sim_seconds, what):
        t0, w0 = rospy.get_time(), time.time()
        while not cond():
            if rospy.get_time() - t0 > sim_seconds or time.time() - w0 > 20 * sim_seconds + 60:
                self.fail(f"{what}: not within {sim_seconds} s of sim time (status: {self.status.state}, "
                          f"{self.status.message[:160]!r})")
            time.sleep(0.05)

    def joints(self):
        m = self.js
        return np.array([m.position[m.name.index(n)] for n in ARM])

    def dropped_outside_the_bin(self, settle: float = 3.0):
        """Bottles once held that ended anywhere but in the bin (or the gripper): their last state
        for `settle` s (a released bottle falls into the bin through other states)."""
        now = rospy.get_time()
        return [(bid, [(round(t, 2), o, n) for t, o, n in ch]) for bid, ch in self.states.items()
                if any(n == BottleState.GRASPED for _, _, n in ch)
                and ch[-1][2] not in (BottleState.IN_BIN, BottleState.GRASPED) and now - ch[-1][0] > settle]

    def test_1_picks_run_and_a_slow_slider_makes_none_close_on_nothing(self):
        self.wait_for(lambda: len(set(self.binned)) >= 2, 200, "two bottles placed at full speed")
        n0 = len(self.results)
        r = self.slider(0.5)
        self.assertTrue(r.success, "the slider service refused 0.5")
        self.wait_for(lambda: "speed scaling" in self.status.robot or "speed scaling" in self.status.message, 10,
                      "the controller saying the speed scaling is low")
        t_low = rospy.get_time()
        while rospy.get_time() - t_low < 25.0:
            time.sleep(0.1)
        during = self.results[n0:]
        grasp = [(e.track_id, e.reason[:80]) for e in during if e.cause == "grasp"]
        self.assertEqual(grasp, [], f"a pick closed on nothing with the slider at 0.5: {grasp}")
        self.assertTrue(self.slider(1.0).success)
        n1 = len(set(self.binned))
        self.wait_for(lambda: len(set(self.binned)) > n1, 150, "picking again at full speed")
        rospy.loginfo("test: during the slow slider: %d results (%s)", len(during),
                      ", ".join(f"{e.cause}: {e.reason[:60]}" for e in during) or "none: timed picks were not sent")

    def test_2_a_protective_stop_stops_everything_until_auto_is_turned_on_again(self):
        self.wait_for(lambda: self.status.state == "picking" and self.status.progress == 2, 200,
                      "a pick executing")
        n0 = len(self.results)
        r = self.inject(kind="protective_stop", start=0.0, duration=0.0, params_yaml="")
        self.assertTrue(r.success, r.message)
        self.wait_for(lambda: self.status.state == "stopped", 10, "the controller stopped")
        self.wait_for(lambda: self.status.mode == "manual", 2, "auto mode off at the protective stop")
        self.wait_for(lambda: "protective stop" in self.status.robot, 5, "the status saying the robot protective-stopped")
        self.assertIn("stopped", self.status.message)
        self.assertFalse(self.status.robot_ok)
        self.wait_for(lambda: len(self.results) > n0, 10, "the running pick's result")
        self.assertEqual(self.results[n0].cause, "robot", f"the pick ended {self.results[n0].cause}: "
                                                          f"{self.results[n0].reason}")
        t0 = rospy.get_time()
        self.wait_for(lambda: rospy.get_time() - t0 > 1.0, 5, "a second")
        q0 = self.joints()

        def still(seconds, what):
            t = rospy.get_time()
            while rospy.get_time() - t < seconds:
                self.assertLess(float(np.abs(self.joints() - q0).max()), 1e-3, f"the arm moved by itself {what}")
                time.sleep(0.05)

        # PolyScope refuses to unlock within 5 s of the stop (the simulator too); then unlocked and
        # the program played again: still nothing moves (auto is off)
        still(5.5, "during the protective stop")
        r = self.unlock()
        self.assertTrue(r.success, f"unlock refused: {r.message}")
        r = self.play()
        self.assertTrue(r.success, f"play refused: {r.message}")
        self.wait_for(lambda: self.status.robot_ok, 10, "the robot running again (robot_program_running)")
        still(8.0, "after the program was played again")
        self.assertEqual(self.status.state, "stopped")
        n1 = len(set(self.binned))
        r = self.auto(True)
        self.assertTrue(r.success, r.message)
        self.wait_for(lambda: len(set(self.binned)) > n1, 200, "picking resumed after auto on")

    def test_3_a_respawned_movement_server_never_drops_a_held_bottle(self):
        def held():
            return [bid for bid, ch in self.states.items() if ch[-1][2] == BottleState.GRASPED]

        self.wait_for(lambda: len(held()) == 1 and self.status.state in ("picking", "placing"), 200,
                      "a bottle held (the simulator's truth)")
        held = held()
        pid = node_pid("/movement")
        kill_node("/movement")
        self.wait_for(lambda: BottleState.IN_BIN == self.states[held[0]][-1][2], 240,
                      f"the held bottle {held[0]} in the bin after the movement server's respawn "
                      f"(its states {self.states[held[0]]})")
        self.assertNotEqual(node_pid("/movement"), pid, "the movement server was not respawned")
        self.assertEqual(self.dropped_outside_the_bin(), [], "a bottle left the gripper outside the bin")
        if self.status.state == "stopped":  # a goal the kill aborted for the robot's sake: resume
            self.auto(True)
        n1 = len(set(self.binned))
        self.wait_for(lambda: len(set(self.binned)) > n1, 200, "picking after the respawn")

    def test_4_no_gripper_goal_outside_the_drivers_bounds_in_the_whole_run(self):
        self.assertGreater(len(self.grip_goals), 10, "too few gripper goals seen for the check to mean anything")
        bad = [(round(c.position, 4), round(c.max_effort, 1)) for c in self.grip_goals
               if not (30.0 - 1e-9 <= c.max_effort <= 100.0 + 1e-9 and -0.017 - 1e-9 <= c.position <= 0.085 + 1e-9)]
        self.assertEqual(bad, [], f"gripper goals the driver would never run (position m, effort N): {bad}")
        self.assertEqual(self.dropped_outside_the_bin(), [], "a bottle left the gripper outside the bin")
        self.assertTrue(all(math.isfinite(c.position) for c in self.grip_goals))


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_real_driver", TestRealDriver)
