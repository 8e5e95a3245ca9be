#!/usr/bin/env python3
"""rostest: object_detect finds the bottles' lips in frames of the running station (where the
simulator's ground truth says they are, projected through the camera), streams detections, and
answers bad images with a clear error without going down."""
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from sensor_msgs.msg import CameraInfo, Image
from ur5e_station_msgs.msg import BottleState, BottleStateArray, LipDetections
from ur5e_station_msgs.srv import GetPoses

from ur5e_controller.detection.labels import project
from ur5e_motion.ros.conversions import transform_matrix


class TestDetection(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_detection")
        rospy.wait_for_service("object_detect/get_poses", 120)
        cls.srv = rospy.ServiceProxy("object_detect/get_poses", GetPoses)
        cls.truth = []
        rospy.Subscriber("sim/ground_truth", BottleStateArray, cls.truth.append, queue_size=100)
        cls.stream = []
        rospy.Subscriber("object_detect/detections", LipDetections, cls.stream.append, queue_size=100)
        cls.tf = tf2_ros.Buffer(rospy.Duration(60))
        cls.tfl = tf2_ros.TransformListener(cls.tf)
        cls.info = rospy.wait_for_message("ur5e/camera/camera_info", CameraInfo, timeout=60)

    def expected_pixels(self, stamp):
        """Ground-truth lips at the image's stamp projected through the (true = nominal) camera."""
        m = min(self.truth, key=lambda t: abs((t.header.stamp - stamp).to_sec()))
        dt = (stamp - m.header.stamp).to_sec()
        T = np.linalg.inv(transform_matrix(self.tf.lookup_transform("world", self.info.header.frame_id, stamp,
                                                                    rospy.Duration(5))))
        K, D = np.array(self.info.K).reshape(3, 3), np.array(self.info.D)
        out = []
        for b in m.bottles:
            if b.state != BottleState.ON_BELT or b.removed:
                continue
            p = np.array([b.lip.x + b.twist.linear.x * dt, b.lip.y + b.twist.linear.y * dt, b.lip.z])
            c = (T @ np.r_[p, 1.0])[:3]
            if c[2] > 0.05:
                uv = project(c[None], K, D)[0]
                if 15 <= uv[0] <= self.info.width - 16 and 15 <= uv[1] <= self.info.height - 16:
                    out.append(uv)
        return np.array(out).reshape(-1, 2)

    def test_1_the_service_finds_the_lips_where_the_ground_truth_is(self):
        w0 = time.time()  # wait until the belt has brought bottles into the camera's view
        while True:
            img = rospy.wait_for_message("ur5e/camera/image_raw", Image, timeout=30)
            try:
                if len(self.expected_pixels(img.header.stamp)) >= 2:
                    break
            except tf2_ros.TransformException:  # TF not buffered back to this frame yet
                pass
            self.assertLess(time.time() - w0, 120, "no bottles came into view")
            time.sleep(0.5)
        found = expected = false = 0
        errors = []
        for _ in range(8):
            img = rospy.wait_for_message("ur5e/camera/image_raw", Image, timeout=30)
            res = self.srv(img)
            self.assertTrue(res.success, res.message)
            self.assertEqual(res.pixel_points.header.stamp, img.header.stamp)
            det = np.array([[p.position.x, p.position.y] for p in res.pixel_points.poses]).reshape(-1, 2)
            exp = self.expected_pixels(img.header.stamp)
            expected += len(exp)
            for e in exp:
                d = np.linalg.norm(det - e, axis=1) if len(det) else np.array([np.inf])
                if d.min() < 4.0:
                    found += 1
                    errors.append(d.min())
            for q in det:
                d = np.linalg.norm(exp - q, axis=1) if len(exp) else np.array([np.inf])
                # a lip at the very border may be found though not expected: only count clear extras
                if d.min() >= 4.0 and 20 <= q[0] <= self.info.width - 21 and 20 <= q[1] <= self.info.height - 21:
                    false += 1
            time.sleep(0.3)
        self.assertGreater(expected, 10, "too few bottles in view to judge")
        self.assertGreaterEqual(found / expected, 0.95, f"found {found} of {expected} lips")
        self.assertLessEqual(false, 1, f"{false} detections where no lip is")
        # the reference is the ground truth projected through the *calibrated* camera (camera_info and
        # the calibrated optical frame): its own error (~1 px) adds to the detector's (~1 px on exact
        # labels, scripts/bench detection)
        self.assertLess(np.median(errors), 2.0, f"median centre error {np.median(errors):.2f} px")

    def test_2_frames_are_streamed_with_their_stamps(self):
        self.stream.clear()
        deadline = time.time() + 60.0  # a wall-clock backstop: on a loaded machine 2 s held 5 frames
        while len(self.stream) <= 5 and time.time() < deadline:
            time.sleep(0.05)
        self.assertGreater(len(self.stream), 5, f"{len(self.stream)} streamed detection messages in 60 s")
        d = self.stream[-1]
        self.assertGreater(d.header.stamp.to_sec(), 0)
        self.assertEqual(len(d.u), len(d.score))
        self.assertEqual((d.image_width, d.image_height), (self.info.width, self.info.height))

    def test_3_bad_images_get_a_clear_error_and_the_node_stays_up(self):
        bad = {
            "empty": Image(height=0, width=0, encoding="rgb8"),
            "truncated": Image(height=480, width=640, encoding="rgb8", step=1920, data=b"\x00" * 1000),
            "encoding": Image(height=4, width=4, encoding="no_such_encoding", step=12, data=b"\x00" * 48),
        }
        for what, img in bad.items():
            res = self.srv(img)
            self.assertFalse(res.success, what)
            self.assertTrue(res.message, f"{what}: no reason")
            self.assertEqual(len(res.pixel_points.poses), 0)
        img = rospy.wait_for_message("ur5e/camera/image_raw", Image, timeout=30)
        self.assertTrue(self.srv(img).success, "the service broke after bad images")
        # other encodings of the same frame
        from cv_bridge import CvBridge

        b = CvBridge()
        rgb = b.imgmsg_to_cv2(img, "rgb8")
        n = len(self.srv(img).pixel_points.poses)
        for enc, arr in (("bgr8", rgb[..., ::-1].copy()), ("mono8", rgb.mean(axis=2).astype(np.uint8))):
            m = b.cv2_to_imgmsg(arr, enc)
            res = self.srv(m)
            self.assertTrue(res.success, f"{enc}: {res.message}")
            if enc == "bgr8":
                self.assertEqual(len(res.pixel_points.poses), n)


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_detection", TestDetection)
