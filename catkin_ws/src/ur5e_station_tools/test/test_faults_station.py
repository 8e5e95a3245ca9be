#!/usr/bin/env python3
"""rostest: the station's behaviour under faults (see faults_station.test)."""
import time
import unittest

import rospy
import rostest
from std_srvs.srv import SetBool
from ur5e_station_msgs.msg import BottleEvent, BottleState, ControllerStatus, PickEvent, TrackedBottleArray
from ur5e_station_msgs.srv import InjectFault

from ur5e_pybullet.node_faults import kill_node, node_pid


class TestFaultsStation(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_faults_station")
        cls.binned, cls.results, cls.status, cls.tracks = [], [], None, []
        cls.states = {}
        rospy.Subscriber("sim/bottle_events", BottleEvent, cls._on_event, queue_size=200)
        rospy.Subscriber("controller/pick_events", PickEvent,
                         lambda e: e.event == "result" and cls.results.append(e), queue_size=100)
        rospy.Subscriber("controller/status", ControllerStatus, lambda m: setattr(cls, "status", m), queue_size=5)
        rospy.Subscriber("controller/tracks", TrackedBottleArray, lambda m: cls.tracks.append(
            (m.header.stamp.to_sec(), {b.id for b in m.bottles if b.confirmed})), queue_size=50)
        w0 = time.time()
        while cls.status is None and time.time() - w0 < 300:
            time.sleep(0.2)
        rospy.wait_for_service("sim/inject_fault", 60)
        cls.inject = rospy.ServiceProxy("sim/inject_fault", InjectFault)

    @classmethod
    def _on_event(cls, e):
        if e.event != "state":
            return
        cls.states.setdefault(e.id, []).append(e.new_state)
        if e.new_state == BottleState.IN_BIN:
            cls.binned.append(e.id)

    def fault(self, kind, start, duration, params=""):
        r = self.inject(kind=kind, start=start, duration=duration, params_yaml=params)
        self.assertTrue(r.success, f"{kind}: {r.message}")

    def wait_sim(self, s):
        t0 = rospy.get_time()
        while rospy.get_time() - t0 < s and not rospy.is_shutdown():
            time.sleep(0.05)

    def test_the_station_keeps_picking_through_faults(self):
        self.assertIsNotNone(self.status, "the controller never came up")
        t0 = rospy.get_time()
        self.fault("camera_latency", t0, 0.0, "{latency: 0.05, jitter: 0.02}")
        self.fault("gripper_slow", t0 + 60, 40.0, "{factor: 1.3}")
        self.fault("nudge", t0 + 30, 0.0, "{x: -0.30, dy: 0.03}")
        self.fault("nudge", t0 + 90, 0.0, "{x: -0.25, dy: -0.03}")
        # a dropout while the arm is home (auto mode paused: no pick takes the camera away) and
        # tracks are confirmed: they coast through it and keep their IDs
        auto = rospy.ServiceProxy("controller/auto", SetBool)
        self.assertTrue(auto(False).success)
        w0 = time.time()
        while time.time() - w0 < 300:
            if self.status.state == "idle" and self.tracks and len(self.tracks[-1][1]) >= 3:
                break
            time.sleep(0.05)
        before = set(self.tracks[-1][1])
        t_drop = rospy.get_time() + 0.2
        self.fault("camera_dropout", t_drop, 1.5)
        self.wait_sim(2.5)
        self.assertTrue(auto(True).success)
        after = [ids for s, ids in self.tracks if s > t_drop + 1.5]
        self.assertTrue(after, "no tracks after the dropout")
        kept = before & after[0]
        self.assertGreaterEqual(len(kept), len(before) - 1,
                                f"tracks {before} before the 1.5 s dropout, {after[0]} after: they should coast through")
        # the detector crashes; it respawns and the picking goes on
        pid = node_pid("/object_detect")
        kill_node("/object_detect")
        need = rospy.get_param("~placed_needed", 3)
        limit = rospy.get_param("~sim_seconds", 160.0)
        while len(set(self.binned)) < need and rospy.get_time() - t0 < limit and not rospy.is_shutdown():
            time.sleep(0.5)
        results = [(r.track_id, r.success, r.cause, r.reason[:90]) for r in self.results]
        self.assertNotEqual(node_pid("/object_detect"), pid, "the detector was not respawned")
        self.assertGreaterEqual(len(set(self.binned)), need,
                                f"{len(set(self.binned))} bottles in the bin after {rospy.get_time() - t0:.0f} s under "
                                f"faults; the controller's results: {results}")
        for r in self.results:
            if not r.success:
                self.assertTrue(r.cause and r.reason, f"a failed pick without a cause and reason: {r}")
        dropped = [b for b, sts in self.states.items()
                   if BottleState.GRASPED in sts and sts[-1] not in (BottleState.IN_BIN, BottleState.GRASPED)]
        self.assertEqual(dropped, [], f"bottles held and then dropped outside the bin: "
                                      f"{ {b: self.states[b] for b in dropped} }")


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_faults_station", TestFaultsStation)
