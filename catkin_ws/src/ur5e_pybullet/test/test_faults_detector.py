#!/usr/bin/env python3
"""rostest (faults_detector.test): kill_node crashes the lip detector; roslaunch respawns it and
its service answers again."""
import os
import time
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import Image
from ur5e_station_msgs.srv import GetPoses

from ur5e_pybullet.errors import SimError
from ur5e_pybullet.node_faults import kill_node, node_pid

NODE = "/object_detect"


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a killed child stays a zombie until roslaunch reaps it
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def _wait(pred, timeout, what):
    t0 = time.time()
    while not pred():
        if time.time() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


class TestDetectorKill(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_faults_detector")
        rospy.wait_for_service(NODE + "/get_poses", 120)

    def ask(self):
        img = np.zeros((48, 64, 3), np.uint8)
        msg = Image(height=48, width=64, encoding="rgb8", step=64 * 3, data=img.tobytes())
        return rospy.ServiceProxy(NODE + "/get_poses", GetPoses)(msg)

    def test_a_killed_detector_respawns_and_answers(self):
        self.assertTrue(self.ask().success, "the detector must answer before the kill")
        pid0 = node_pid(NODE)
        what = kill_node(NODE)
        self.assertIn("SIGKILL", what, f"roslaunch started it here, so it must be killed by signal: {what}")
        _wait(lambda: not _alive(pid0), 10, f"pid {pid0} to die")

        def new_pid():
            try:
                return node_pid(NODE) != pid0
            except SimError:
                return False
        _wait(new_pid, 90, "the respawned detector to register")
        rospy.wait_for_service(NODE + "/get_poses", 90)
        res = self.ask()
        self.assertTrue(res.success, f"the respawned detector must answer: {res.message}")
        with self.assertRaises(SimError):
            kill_node("/no_such_node")


if __name__ == "__main__":
    rostest.rosrun("ur5e_pybullet", "faults_detector", TestDetectorKill)
