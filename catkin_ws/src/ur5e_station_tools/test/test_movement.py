#!/usr/bin/env python3
"""rostest of the movement action server: pick a bottle off the stopped belt and place it in the
bin (success judged from the simulator's ground truth), fail fast on max_duration, cancel, and
malformed goals."""
import math
import os
import signal
import time
import unittest
import xmlrpc.client

import numpy as np
import rosgraph
import rospy
import rostest
import yaml
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Point, Pose, Quaternion
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from std_srvs.srv import Trigger
from ur5e_station_msgs.msg import BottleState, BottleStateArray, MovementAction, MovementActionFeedback, MovementGoal
from ur5e_station_msgs.srv import SpawnBottle, SpawnBottleRequest

from model_spawner.bottle import BottleSpec, bottle_urdf
from ur5e_motion.config import default_paths
from ur5e_motion.ros.action_client import SimpleActionClient


class TestMovement(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_movement")
        cls.client = SimpleActionClient("movement", MovementAction)
        assert cls.client.wait_for_server(rospy.Duration(120)), "no movement action server"
        cls.truth = None
        rospy.Subscriber("sim/ground_truth", BottleStateArray, lambda m: setattr(cls, "truth", m), queue_size=1)
        cls.js = None
        # feedback straight from the topic, by goal id: SimpleActionClient drops feedback that arrives
        # before send_goal() has returned (its goal handle is not set yet), and a server that plans in
        # milliseconds sends "planned" and "executing" within that window
        cls.feedback = {}
        rospy.Subscriber("movement/feedback", MovementActionFeedback,
                         lambda m: cls.feedback.setdefault(m.status.goal_id.id, []).append(m.feedback.progress),
                         queue_size=100)
        rospy.Subscriber("joint_states", JointState, lambda m: setattr(cls, "js", m), queue_size=1)
        rospy.wait_for_service("sim/spawn_bottle", 60)
        cls.spawn = rospy.ServiceProxy("sim/spawn_bottle", SpawnBottle)
        with open(default_paths()["motion"]) as f:
            cls.motion = yaml.safe_load(f)

    def progress(self):
        """Feedback progress values of the client's current goal, in order."""
        return list(self.feedback.get(self.client.gh.comm_state_machine.action_goal.goal_id.id, []))

    def dump(self):
        """On a hang: make the movement node print every thread's stack (faulthandler, SIGUSR1)."""
        try:
            uri = rosgraph.Master("/test").lookupNode("/movement")
            pid = xmlrpc.client.ServerProxy(uri).getPid("/test")[2]
            os.kill(pid, signal.SIGUSR1)
            time.sleep(1.0)
        except Exception as e:
            print("dump failed", e)

    def bottle(self, bid):
        for b in (self.truth.bottles if self.truth else []):
            if b.id == bid:
                return b
        return None

    def arm(self, values):
        """The six arm joints' entries of a joint_states field, in the UR order (the real driver
        publishes its joints sorted by name)."""
        names = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
                 "wrist_3_joint"]
        return np.array([values[list(self.js.name).index(n)] for n in names])

    def wait_sim(self, seconds):
        end = rospy.get_time() + seconds
        while rospy.get_time() < end:
            time.sleep(0.01)

    def send(self, goal, timeout=60.0):
        self.client.send_goal(goal)
        ok = self.client.wait_for_result(rospy.Duration(timeout))
        if not ok:
            self.dump()
        self.assertTrue(ok, "no result from the movement server")
        self.t_result = rospy.get_time()
        self.wait_sim(0.2)  # feedback and result travel on different topics
        return self.client.get_state(), self.client.get_result(), self.progress()

    def pick_goal(self, lip, close_in=3.0, max_duration=5.0):
        return MovementGoal(frame_id="world", x=lip[0], y=lip[1], z=lip[2], pick=True, max_duration=max_duration,
                            close_gripper_time=rospy.get_time() + close_in)

    def test_1_pick_from_the_stopped_belt_and_place_in_the_bin(self):
        res = self.spawn(SpawnBottleRequest(name="probe", model_xml=bottle_urdf(BottleSpec()),
                                            pose=Pose(Point(0.1, 0.5, 0.7505), Quaternion(0, 0, 0, 1)),
                                            color=ColorRGBA(0.2, 0.6, 0.9, 1), lip_diameter=0.02, height=BottleSpec().height))
        self.assertTrue(res.success, res.message)
        self.wait_sim(0.5)
        b = self.bottle(res.id)
        lip = (b.lip.x, b.lip.y, b.lip.z)
        state, result, fb = self.send(self.pick_goal(lip))
        self.assertEqual(state, GoalStatus.SUCCEEDED, result.reason)
        self.assertTrue(result.success, result.reason)
        self.assertEqual(fb, [1, 2, 3, 4, 5], f"feedback progress {fb}")
        self.assertGreater(result.planned_duration, 0.0)
        self.assertLess(result.target_reached_time, result.gripper_done_time)
        self.assertEqual(self.bottle(res.id).state, BottleState.GRASPED, "the simulator says the bottle is not held")
        held = self.bottle(res.id).lip
        if not self.motion["grasp"].get("home_after_pick", False):  # the pick ends lifted above where it grasped
            up = self.motion["grasp"]["lift_height"]
            self.assertLess(math.dist((held.x, held.y, held.z), (lip[0], lip[1], lip[2] + up)), 0.02,
                            f"the held lip is at {held}, not {up} m above where it was picked {lip}")
        # a pick while holding it would open the fingers over the belt: refused, the bottle stays held
        state, result, fb = self.send(self.pick_goal((0.3, 0.5, 0.90)))
        self.assertEqual(state, GoalStatus.REJECTED, result.reason)
        self.assertIn("holds something", result.reason)
        self.wait_sim(0.5)
        self.assertEqual(self.bottle(res.id).state, BottleState.GRASPED, "a refused pick dropped the held bottle")
        place = self.motion["place"]
        state, result, fb = self.send(MovementGoal(frame_id=place["frame_id"], x=place["xyz"][0], y=place["xyz"][1],
                                                   z=place["xyz"][2], pick=False, max_duration=5.0))
        self.assertEqual(state, GoalStatus.SUCCEEDED, result.reason)
        self.assertEqual(fb, [1, 2, 3, 4, 5], f"feedback progress {fb}")
        if self.motion["place"].get("release_radius", 0.0) > 0:  # the release was sent in flight
            # opening from the lip to release_gap takes about 0.3 s; sent on arrival it ends later
            self.assertLess(result.gripper_done_time - result.target_reached_time, 0.25,
                            "the gripper opened after the arrival, not on the way")
        self.wait_sim(1.0)
        self.assertEqual(self.bottle(res.id).state, BottleState.IN_BIN, "the bottle did not end up in the bin")

    def test_2_a_goal_that_cannot_be_reached_in_time_fails_fast(self):
        t0 = rospy.get_time()
        state, result, fb = self.send(self.pick_goal((0.3, 0.5, 0.90), max_duration=0.3))
        self.assertEqual(state, GoalStatus.ABORTED)
        self.assertFalse(result.success)
        self.assertIn("max_duration", result.reason)
        self.assertLess(self.t_result - t0, 1.0, "did not fail fast")
        self.assertNotIn(2, fb, "it must not move")

    def test_3_cancel_mid_motion_stops_the_arm(self):
        self.client.send_goal(self.pick_goal((0.4, 0.5, 0.90), close_in=6.0))
        t0 = rospy.get_time()
        while 2 not in self.progress() and rospy.get_time() - t0 < 10:
            time.sleep(0.01)
        fb = self.progress()
        self.assertIn(2, fb, f"the arm did not start moving (feedback {fb})")
        self.wait_sim(0.3)
        self.client.cancel_goal()
        ok = self.client.wait_for_result(rospy.Duration(30))
        if not ok:
            self.dump()
        self.assertTrue(ok, f"no result after the cancel (feedback {fb})")
        self.assertEqual(self.client.get_state(), GoalStatus.PREEMPTED)
        self.assertIn("cancel", self.client.get_result().reason)
        self.wait_sim(1.5)
        self.assertLess(np.abs(self.arm(self.js.velocity)).max(), 0.01, "the arm still moves after the cancel")
        home = rospy.ServiceProxy("movement/go_home", Trigger)()
        self.assertTrue(home.success, home.message)

    def test_3b_go_home_at_once_after_a_cancel(self):
        """Right after a cancelled motion (the arm may still be settling) go home must work: the
        server starts the trajectory where the arm is once it is at rest (the arm controller
        refuses a start that is not the arm's position)."""
        self.client.send_goal(self.pick_goal((0.4, 0.5, 0.90), close_in=6.0))
        t0 = rospy.get_time()
        while 2 not in self.progress() and rospy.get_time() - t0 < 10:
            time.sleep(0.01)
        self.wait_sim(0.4)
        self.client.cancel_goal()
        self.assertTrue(self.client.wait_for_result(rospy.Duration(30)), "no result after the cancel")
        home = rospy.ServiceProxy("movement/go_home", Trigger)()
        self.assertTrue(home.success, home.message)
        self.assertLess(np.abs(self.arm(self.js.position) - self.motion["home_joints"]).max(), 0.01,
                        "go home said home but the arm is not there")

    def test_4_malformed_goals_are_rejected_with_a_reason(self):
        cases = {
            "NaN": MovementGoal(frame_id="world", x=math.nan, y=0.5, z=0.9, pick=False, max_duration=5),
            "unknown frame": MovementGoal(frame_id="nowhere", x=0.0, y=0.5, z=0.9, pick=False, max_duration=5),
            "out of reach": MovementGoal(frame_id="world", x=2.0, y=0.5, z=0.9, pick=False, max_duration=5),
            "max_duration": MovementGoal(frame_id="world", x=0.0, y=0.5, z=0.9, pick=False, max_duration=0.0),
            "too soon": MovementGoal(frame_id="world", x=0.0, y=0.5, z=0.9, pick=True, max_duration=5,
                                     close_gripper_time=rospy.get_time() - 1.0),
        }
        for what, goal in cases.items():
            state, result, fb = self.send(goal, timeout=10)
            self.assertEqual(state, GoalStatus.REJECTED, f"{what}: {GoalStatus.to_string(state)}")
            self.assertFalse(result.success)
            self.assertTrue(result.reason, f"{what}: no reason")
        # still up and working
        home = rospy.ServiceProxy("movement/go_home", Trigger)()
        self.assertTrue(home.success, home.message)

    def test_5_a_slower_gripper_is_learned_from_one_close_and_from_a_release(self):
        """The gripper gets 1.5 times slower (the simulator's gripper_slow fault): after one free
        close the server times its closes with the new closing time and publishes it. Back to
        normal speed, the next place's release (opening from closed) brings it back."""
        from ur5e_station_msgs.srv import InjectFault

        inject = rospy.ServiceProxy("sim/inject_fault", InjectFault)
        T0 = rospy.get_param("/movement/gripper_closing_time")
        r = inject(kind="gripper_slow", start=rospy.get_time(), duration=0.0, params_yaml="{factor: 1.5}")
        self.assertTrue(r.success, r.message)
        # closes on nothing: the fingers run the whole stroke
        state, result, fb = self.send(self.pick_goal((0.3, 0.5, 0.90), close_in=3.0))
        self.assertEqual(state, GoalStatus.ABORTED, result.reason)
        self.assertIn("closed on nothing", result.reason)
        T = rospy.get_param("/movement/gripper_closing_time")
        self.assertAlmostEqual(T / T0, 1.5, delta=0.15, msg=f"gripper 1.5x slower: closing time {T0:.3f} -> {T:.3f} s "
                                                           "after one close")
        r = inject(kind="gripper_slow", start=rospy.get_time(), duration=0.0, params_yaml="{factor: 1.0}")
        self.assertTrue(r.success, r.message)
        place = self.motion["place"]
        state, result, fb = self.send(MovementGoal(frame_id=place["frame_id"], x=place["xyz"][0], y=place["xyz"][1],
                                                   z=place["xyz"][2], pick=False, max_duration=5.0))
        self.assertEqual(state, GoalStatus.SUCCEEDED, result.reason)
        T = rospy.get_param("/movement/gripper_closing_time")
        self.assertAlmostEqual(T / T0, 1.0, delta=0.1, msg=f"gripper back to normal: closing time {T:.3f} s after the "
                                                          f"release (start-up {T0:.3f} s)")

if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_movement", TestMovement)
