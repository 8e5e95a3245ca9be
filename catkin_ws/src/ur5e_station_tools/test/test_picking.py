#!/usr/bin/env python3
"""rostest, end to end: in auto mode the station picks and places bottles, judged from the
simulator's physics (bottles reaching the bin's IN_BIN state, /sim/bottle_events), and the
controller node reads no ground truth (its subscriptions, from the master). With ~expect_prefix
(an install space), every station package and Python module is found there, not in the source or
devel trees."""
import importlib
import os
import time
import unittest

import rosgraph
import rospkg
import rospy
import rostest
from ur5e_station_msgs.msg import BottleEvent, BottleState, ControllerStatus, PickEvent


class TestPicking(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_picking")
        cls.binned, cls.results, cls.status = [], [], None
        rospy.Subscriber("sim/bottle_events", BottleEvent,
                         lambda e: e.event == "state" and e.new_state == BottleState.IN_BIN and cls.binned.append(e.id),
                         queue_size=100)
        rospy.Subscriber("controller/pick_events", PickEvent,
                         lambda e: e.event == "result" and cls.results.append(e), queue_size=100)
        rospy.Subscriber("controller/status", ControllerStatus, lambda m: setattr(cls, "status", m), queue_size=5)
        w0 = time.time()
        while cls.status is None and time.time() - w0 < 300:
            time.sleep(0.2)

    def test_1_controller_reads_no_ground_truth(self):
        self.assertIsNotNone(self.status, "the controller never published its status")
        pubs, subs, _ = rosgraph.Master("/test_picking").getSystemState()
        mine = sorted(topic for topic, nodes in subs if "/controller" in nodes)
        self.assertIn("/object_detect/detections", mine, f"the controller's subscriptions: {mine}")
        truth = [t for t in mine if t.startswith("/sim/")]
        self.assertEqual(truth, [], f"the controller subscribes to ground truth: {truth}")
        for node in ("/movement", "/object_detect"):
            theirs = sorted(topic for topic, nodes in subs if node in nodes and topic.startswith("/sim/"))
            self.assertEqual(theirs, [], f"{node} subscribes to ground truth: {theirs}")

    def test_0_everything_comes_from_the_expected_prefix(self):
        prefix = rospy.get_param("~expect_prefix", "")
        if not prefix:
            self.skipTest("no ~expect_prefix: run from the workspace (scripts/run_tests runs it from an install)")
        prefix = os.path.realpath(prefix)
        rp, outside = rospkg.RosPack(), []
        for pkg in ("ur5e_controller", "ur5e_motion", "ur5e_pybullet", "model_spawner", "ur5e_station_description",
                    "ur5e_description", "ur5e_calibration", "ur5e_station_tools", "conveyor_belt_description"):
            path = os.path.realpath(rp.get_path(pkg))
            mod = importlib.import_module(pkg) if pkg not in ("ur5e_station_description", "ur5e_description") else None
            for what in [path] + ([os.path.realpath(mod.__file__)] if mod is not None else []):
                if not what.startswith(prefix + os.sep):
                    outside.append(f"{pkg}: {what}")
        self.assertEqual(outside, [], f"found outside the install space {prefix}")
        for var in ("ROS_PACKAGE_PATH", "PYTHONPATH"):
            src = [p for p in os.environ.get(var, "").split(os.pathsep) if "/catkin_ws/src" in p or "/catkin_ws/devel" in p]
            self.assertEqual(src, [], f"{var} names the source or devel tree: {src}")

    def test_2_auto_mode_picks_and_places(self):
        self.assertIsNotNone(self.status, "the controller never published its status")
        need = rospy.get_param("~placed_needed", 3)
        limit = rospy.get_param("~sim_seconds", 150.0)
        t0 = rospy.get_time()
        while len(set(self.binned)) < need and rospy.get_time() - t0 < limit and not rospy.is_shutdown():
            time.sleep(0.5)
        results = [(r.track_id, r.success, r.cause, r.reason[:90]) for r in self.results]
        self.assertGreaterEqual(len(set(self.binned)), need,
                                f"{len(set(self.binned))} bottles in the bin after {rospy.get_time() - t0:.0f} s of sim "
                                f"time; the controller's results: {results}")
        self.assertGreaterEqual(sum(r.success for r in self.results), need - 1,
                                f"the controller reports fewer successes than the bin holds: {results}")


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_picking", TestPicking)
