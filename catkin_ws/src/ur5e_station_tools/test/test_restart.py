#!/usr/bin/env python3
"""rostest: nodes killed mid-work (see restart.test)."""
import os
import signal
import time
import unittest

import rospy
import rostest
import stationtest
from geometry_msgs.msg import Point, Pose, Quaternion
from std_msgs.msg import ColorRGBA
from ur5e_station_msgs.msg import BottleState, BottleStateArray, ControllerStatus, MovementAction, MovementGoal
from ur5e_station_msgs.srv import SpawnBottle, SpawnBottleRequest

from model_spawner.bottle import BottleSpec, bottle_urdf
from ur5e_controller import picklog
from ur5e_motion.ros.action_client import SimpleActionClient


def node_pid(name):
    return stationtest.node_pid(name, "/test_restart")


class TestRestart(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_restart")
        cls.log_path = rospy.get_param("~pick_log")
        cls.truth, cls.status = None, None
        rospy.Subscriber("sim/ground_truth", BottleStateArray, lambda m: setattr(cls, "truth", m), queue_size=1)
        rospy.Subscriber("controller/status", ControllerStatus, lambda m: setattr(cls, "status", m), queue_size=5)
        cls.move = SimpleActionClient("movement", MovementAction)
        assert cls.move.wait_for_server(rospy.Duration(300)), "no movement server"
        w0 = time.time()
        while cls.status is None and time.time() - w0 < 300:
            time.sleep(0.2)
        assert cls.status is not None, "the controller never came up"
        cls.spawn = rospy.ServiceProxy("sim/spawn_bottle", SpawnBottle)

    def bottle(self, bid):
        for b in (self.truth.bottles if self.truth else []):
            if b.id == bid:
                return b
        return None

    def wait_for(self, cond, sim_seconds, what):
        stationtest.wait_until(self, cond, sim_seconds, what, poll=0.05)

    def hold_a_bottle(self, name, x, color):
        """A bottle spawned on the (still) belt at world x and picked by the test through the
        movement action, as a crashed pick leaves it: held. Returns its id."""
        res = self.spawn(SpawnBottleRequest(name=name, model_xml=bottle_urdf(BottleSpec()),
                                            pose=Pose(Point(x, 0.5, 0.7505), Quaternion(0, 0, 0, 1)),
                                            color=ColorRGBA(*color), lip_diameter=0.02, height=BottleSpec().height))
        self.assertTrue(res.success, res.message)
        self.wait_for(lambda: self.bottle(res.id) is not None, 5, "the spawned bottle in the ground truth")
        lip = self.bottle(res.id).lip
        g = MovementGoal(frame_id="world", x=lip.x, y=lip.y, z=lip.z, pick=True, max_duration=5.0,
                         close_gripper_time=rospy.get_time() + 3.0)
        self.move.send_goal(g)
        self.assertTrue(self.move.wait_for_result(rospy.Duration(60)), "the test's own pick did not end")
        self.assertTrue(self.move.get_result().success, self.move.get_result().reason)
        self.assertEqual(self.bottle(res.id).state, BottleState.GRASPED)
        return res.id

    def test_killed_controller_places_the_held_bottle_after_its_respawn(self):
        bid = self.hold_a_bottle("held", 0.1, (0.2, 0.6, 0.9, 1))
        pid = node_pid("/controller")
        os.kill(pid, signal.SIGKILL)  # a crash: no shutdown hooks, the log is what it was
        self.wait_for(lambda: self.bottle(bid).state == BottleState.IN_BIN, 120,
                      f"the respawned controller placing the held bottle (state {self.bottle(bid).state})")
        self.assertNotEqual(node_pid("/controller"), pid, "the controller was not respawned")
        # the controller logs the place once its motion (release, lift, home) has ended
        self.wait_for(lambda: any(r["kind"] == "note" for r in picklog.read(self.log_path)), 30,
                      "the pick log's row for the bottle placed at start")
        rows = picklog.read(self.log_path)
        starts = [r for r in rows if r["kind"] == "start"]
        self.assertGreaterEqual(len(starts), 2, f"the pick log lost the first start or never saw the second: {rows}")
        notes = [r for r in rows if r["kind"] == "note" and "held at start" in r["reason"]]
        self.assertTrue(notes and notes[-1]["success"], f"no successful 'placed a bottle held at start' row: {rows}")

    def test_m_killed_movement_server_keeps_the_held_bottle_and_it_is_placed(self):
        """Manual mode: the movement server crashes while the gripper holds a bottle. Its respawn
        must not open the gripper (no closing-time measurement while anything may be held), and
        the bottle is placed in the bin before anything else."""
        bid = self.hold_a_bottle("held2", 0.05, (0.9, 0.6, 0.2, 1))
        self.assertEqual(self.status.mode, "manual")
        states = []
        sub = rospy.Subscriber("sim/ground_truth", BottleStateArray,
                               lambda m: states.extend(b.state for b in m.bottles if b.id == bid), queue_size=5)
        pid = node_pid("/movement")
        os.kill(pid, signal.SIGKILL)
        self.wait_for(lambda: self.bottle(bid).state == BottleState.IN_BIN, 120,
                      f"the held bottle placed after the movement server's respawn (state {self.bottle(bid).state})")
        sub.unregister()
        self.assertNotEqual(node_pid("/movement"), pid, "the movement server was not respawned")
        # held, then falling free into the bin (released over it), then in it: nothing else
        dropped = sorted(set(states) - {BottleState.GRASPED, BottleState.FREE, BottleState.IN_BIN})
        self.assertEqual(dropped, [], f"the bottle left the gripper elsewhere than in the bin (states {dropped})")
        self.wait_for(lambda: self.status.state == "idle" and not self.status.holding, 60,
                      f"the controller idle after the place (state {self.status.state}: {self.status.message[:120]!r})")

    def test_z_movement_server_respawns_and_serves_again(self):
        pid = node_pid("/movement")
        os.kill(pid, signal.SIGKILL)
        t0 = time.time()
        while time.time() - t0 < 120:
            try:
                if node_pid("/movement") != pid:
                    break
            except Exception:
                pass
            time.sleep(0.5)
        self.assertNotEqual(node_pid("/movement"), pid, "the movement server was not respawned")
        self.assertTrue(self.move.wait_for_server(rospy.Duration(120)), "the respawned movement server is not up")
        g = MovementGoal(frame_id="world", x=0.55, y=0.0, z=1.05, pick=False, max_duration=10.0)  # the place point
        self.move.send_goal(g)
        self.assertTrue(self.move.wait_for_result(rospy.Duration(60)), "no result from the respawned server")
        self.assertTrue(self.move.get_result().success, self.move.get_result().reason)


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_restart", TestRestart)
