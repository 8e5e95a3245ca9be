#!/usr/bin/env python3
"""rostest: the calibration's health check, a bumped camera, the recalibration (see
calibration_health.test)."""
import math
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import TransformStamped
from scipy.spatial.transform import Rotation
from std_srvs.srv import SetBool
from ur5e_station_msgs.msg import BottleEvent, BottleState, CalibrationCheck, ControllerStatus, PickEvent
from ur5e_station_msgs.srv import InjectFault

from ur5e_motion.ros.conversions import transform_matrix


class TestCalibrationHealth(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_calibration_health")
        cls.checks, cls.events, cls.binned, cls.status, cls.truth = [], [], [], None, None
        rospy.Subscriber("controller/calibration_check", CalibrationCheck, lambda m: cls.checks.append(m), queue_size=20)
        rospy.Subscriber("controller/pick_events", PickEvent, lambda e: cls.events.append(e), queue_size=200)
        rospy.Subscriber("controller/status", ControllerStatus, lambda m: setattr(cls, "status", m), queue_size=20)
        rospy.Subscriber("sim/bottle_events", BottleEvent, lambda e: e.event == "state" and e.new_state ==
                         BottleState.IN_BIN and cls.binned.append(e.id), queue_size=200)
        rospy.Subscriber("sim/camera_mount_truth", TransformStamped, lambda m: setattr(cls, "truth", m), queue_size=2)
        cls.tf = tf2_ros.Buffer(rospy.Duration(60))
        cls.tfl = tf2_ros.TransformListener(cls.tf)
        cls.inject = rospy.ServiceProxy("sim/inject_fault", InjectFault)
        w0 = time.time()
        while cls.status is None and time.time() - w0 < 300:
            time.sleep(0.2)
        assert cls.status is not None, "the controller never came up"

    def wait_for(self, cond, sim_seconds, what):
        t0, w0 = rospy.get_time(), time.time()
        while not cond():
            if rospy.get_time() - t0 > sim_seconds or time.time() - w0 > 20 * sim_seconds + 60:
                self.fail(f"{what}: not within {sim_seconds} s of sim time (status {self.status.state}: "
                          f"{self.status.message[:200]!r}; drift monitor {self.status.drift!r}; setup "
                          f"{self.status.setup[:300]!r}; checks {[(c.trigger, c.verdict) for c in self.checks]})")
            time.sleep(0.05)

    def mount_error(self):
        """(mm, deg) of the calibrated mount in TF against the simulator's true camera."""
        cal = transform_matrix(self.tf.lookup_transform("tool0", "camera_optical_frame_calibrated", rospy.Time(0),
                                                        rospy.Duration(5)))
        nom = transform_matrix(self.tf.lookup_transform("tool0", "camera_optical_frame", rospy.Time(0), rospy.Duration(5)))
        E = np.linalg.inv(cal) @ nom @ transform_matrix(self.truth)
        return float(np.linalg.norm(E[:3, 3]) * 1000), math.degrees(np.linalg.norm(Rotation.from_matrix(E[:3, :3]).as_rotvec()))

    def test_1_the_shipped_calibration_passes_at_start_and_picking_goes_on(self):
        self.wait_for(lambda: self.checks, 300, "the check at start")
        c = self.checks[0]
        self.assertEqual(c.trigger, "start")
        self.assertTrue(c.ok, f"the shipped calibration failed its check: {c.reason}")
        self.assertLess(c.translation_mm, 1.0, c.reason)
        self.wait_for(lambda: len(set(self.binned)) >= 2, 200, "two bottles placed after the check")

    def test_2_a_bump_is_caught_no_pick_is_sent_on_it_and_the_station_recalibrates(self):
        # the drift monitor measures the belt's heading over 10 s of settled estimates after each passed
        # check; a bump inside that time becomes part of its reference (docs/calibration.md)
        self.wait_for(lambda: self.status.drift.startswith("watching the lips' jumps, the belt's heading"), 200,
                      "the drift monitor's reference measured")
        self.wait_for(lambda: self.status.state == "idle" and self.status.mode == "auto" and self.truth is not None, 200,
                      "the station idle between picks")
        # The bump comes while the station waits at the observation pose: manual mode for the moment
        # of the bump, auto again as soon as the drift monitor raises its alarm. A bump at the very
        # moment the next pick leaves can go unseen: the lips' jump needs frames at the pose before
        # and after it, and this bump (a roll of the camera) moves them along the belt, which the
        # heading and centre-line signals do not see (docs/calibration.md; CI 2026-12-24). What
        # follows a caught bump is this test's subject: no pick on it, the recalibration by itself.
        auto = rospy.ServiceProxy("controller/auto", SetBool)
        self.assertTrue(auto(False).success, "manual mode for the bump")
        self.wait_for(lambda: self.status.state == "idle" and self.status.mode == "manual", 120,
                      "the station idle at the observation pose in manual mode")
        t_pose = rospy.get_time()
        self.wait_for(lambda: rospy.get_time() - t_pose > 1.0, 5, "a second at the observation pose")
        n_checks, n_events = len(self.checks), len(self.events)
        t_bump = rospy.get_time()
        r = self.inject(kind="camera_bump", start=0.0, duration=0.0, params_yaml="{rpy_deg: [2.0, 0.0, 0.0]}")
        self.assertTrue(r.success, r.message)
        truth0 = self.truth
        self.wait_for(lambda: self.truth is not truth0, 5, "the simulator's true camera after the bump")
        mm, deg = self.mount_error()
        self.assertGreater(deg, 1.5, "the bump did not move the true camera")
        self.wait_for(lambda: any(e.event == "note" and e.reason.startswith("drift monitor")
                                  for e in self.events[n_events:]), 15, "the drift monitor's alarm")
        self.assertTrue(auto(True).success, "auto mode again after the alarm")
        within = rospy.get_param("~detect_within", 15.0)
        self.wait_for(lambda: any(not c.ok for c in self.checks[n_checks:]), within + 60, "a failed check after the bump")
        failed = next(c for c in self.checks[n_checks:] if not c.ok)
        detected = failed.header.stamp.to_sec() - t_bump
        rospy.loginfo("test: the bump (%.2f deg off) was caught %.1f s after it (%s): %s", deg, detected, failed.trigger,
                      failed.reason)
        self.assertLess(detected, within + 25.0, f"caught only {detected:.1f} s after the bump ({failed.trigger})")
        self.assertEqual(failed.verdict, "handeye", failed.reason)
        self.wait_for(lambda: any(c.ok and c.trigger == "after recalibration" for c in self.checks[n_checks:]), 900,
                      "the recalibration and its passing check")
        passed = next(c for c in self.checks[n_checks:] if c.ok and c.trigger == "after recalibration")
        t_fail, t_ok = failed.header.stamp.to_sec(), passed.header.stamp.to_sec()
        sent = [e for e in self.events if e.event == "attempt" and t_fail <= e.header.stamp.to_sec() < t_ok]
        self.assertEqual([e.track_id for e in sent], [], "picks were sent on the bad calibration")
        mm, deg = self.mount_error()
        rospy.loginfo("test: after the recalibration the mount is %.3f mm / %.4f deg off the truth", mm, deg)
        self.assertLess(mm, 1.0, f"the recalibrated mount is {mm:.2f} mm off the truth")
        self.assertLess(deg, 0.1, f"the recalibrated mount is {deg:.3f} degrees off the truth")
        n = len(set(self.binned))
        self.wait_for(lambda: len(set(self.binned)) > n, 200, "picking resumed after the recalibration")
        self.assertEqual(self.status.mode, "auto")


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_calibration_health", TestCalibrationHealth)
