#!/usr/bin/env python3
"""rostest: the intrinsic and hand-eye routines run in the simulator and recover the true camera;
a run that finds too few views keeps the last calibration."""
import os
import subprocess
import tempfile
import unittest

import rospy
import rostest
import tf2_ros

from ur5e_motion.ros.conversions import transform_matrix
from ur5e_station_tools.evaluation import calibration_truth as truth


def run(launch, **args):
    cmd = ["roslaunch", "ur5e_calibration", launch] + [f"{k}:={v}" for k, v in args.items()]
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=500)


class TestCalibration(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_calibration")
        rospy.wait_for_service("sim/spawn_bottle", 120)
        cls.dir = tempfile.mkdtemp(prefix="calib_")
        cls.params = rospy.get_param("/ur5e_sim/camera")
        tf = tf2_ros.Buffer()
        cls._l = tf2_ros.TransformListener(tf)
        cls.T_flange_nominal = transform_matrix(tf.lookup_transform("tool0", "camera_optical_frame", rospy.Time(0),
                                                                    rospy.Duration(30)))

    def test_1_intrinsics_then_hand_eye(self):
        cam = os.path.join(self.dir, "wrist_camera.yaml")
        r = run("calibrate_intrinsics.launch", views=15, min_views=12, output=cam)
        self.assertTrue(os.path.exists(cam), f"no intrinsic calibration written:\n{r.stdout[-3000:]}")
        K, D = truth.read_intrinsics(cam)
        Kt, Dt = truth.true_intrinsics(self.params)
        for i, j, name in ((0, 0, "fx"), (1, 1, "fy"), (0, 2, "cx"), (1, 2, "cy")):
            err = abs(K[i, j] - Kt[i, j]) / Kt[i, j] * 100
            self.assertLess(err, 0.5, f"{name} {K[i, j]:.2f} vs true {Kt[i, j]:.2f} ({err:.3f} %)")
        self.assertAlmostEqual(D[0], Dt[0], delta=0.02, msg=f"k1 {D[0]:.4f} vs true {Dt[0]:.4f}")
        self.assertTrue(os.path.exists(os.path.join(self.dir, "wrist_camera_report.yaml")))
        mount = os.path.join(self.dir, "camera_mount.yaml")
        r = run("calibrate_handeye.launch", views=12, min_views=10, intrinsics_file=cam, output=mount)
        self.assertTrue(os.path.exists(mount), f"no hand-eye calibration written:\n{r.stdout[-3000:]}")
        mm, deg = truth.pose_error(truth.true_mount(self.T_flange_nominal, self.params), truth.read_mount(mount))
        self.assertLess(mm, 2.0, f"hand-eye {mm:.2f} mm off")
        self.assertLess(deg, 0.2, f"hand-eye {deg:.3f} degrees off")
        n_mm, n_deg = truth.pose_error(truth.true_mount(self.T_flange_nominal, self.params), self.T_flange_nominal)
        self.assertLess(mm, n_mm / 2, "no better than the nominal mount")

    def test_2_a_run_with_too_few_views_keeps_the_last_calibration(self):
        cam = os.path.join(self.dir, "kept.yaml")
        with open(cam, "w") as f:
            f.write("# the last good calibration\n")
        r = run("calibrate_intrinsics.launch", views=4, min_views=12, output=cam)
        self.assertIn("calibration FAILED", r.stdout, "a refused calibration must say so")
        with open(cam) as f:
            self.assertEqual(f.read(), "# the last good calibration\n", "the calibration was overwritten")
        self.assertIn("only 4 views", open(os.path.join(self.dir, "kept_report.yaml")).read())


if __name__ == "__main__":
    rostest.rosrun("ur5e_calibration", "test_calibration", TestCalibration)
