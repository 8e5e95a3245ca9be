"""ROS adapter of the lip detector: object_detect_node.

Service ~get_poses (ur5e_station_msgs/GetPoses): an image in, the lips' pixel centres out as a
geometry_msgs/PoseArray (position.x, .y = u, v; position.z = score; header = the image's), as the
original's detection service; success/message say what was wrong with a bad image.
Topic ~detections (ur5e_station_msgs/LipDetections): with ~stream, every frame of ~image_topic,
stamped with the image's stamp (streaming use; stale frames are dropped, not queued), with the
wall clock when the image arrived and when the lips were sent (the stages' latencies).

Parameters: backend (onnx | ultralytics), weights (path; default the package's models/),
refiner (default | none | a path: the second stage, backends.py), second_look (8: secondary cells the
refiner also crops per frame, refine.py; 0: none), threads (1), score_threshold
(0.3), image_topic (ur5e/camera/image_raw), stream (true).
"""
from __future__ import annotations

import threading
import time

import rospy
from cv_bridge import CvBridge
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion
from sensor_msgs.msg import Image
from ur5e_station_msgs.msg import LipDetections
from ur5e_station_msgs.srv import GetPoses, GetPosesResponse

from .backends import DetectorError, make_detector
from .image_conv import ImageError, image_to_rgb
from .refine import SECOND_LOOK_MAX


class DetectionNode:
    def __init__(self):
        g = lambda n, d: rospy.get_param("~" + n, d)  # noqa: E731
        self.backend = g("backend", "onnx")
        weights = g("weights", "") or None
        self.detector = make_detector(self.backend, weights, int(g("threads", 1)), float(g("score_threshold", 0.3)),
                                      refiner=str(g("refiner", "default")), second_look=g("second_look", SECOND_LOOK_MAX))
        self.bridge = CvBridge()
        self._lock = threading.Lock()  # one frame at a time through the network
        self.pub = rospy.Publisher("~detections", LipDetections, queue_size=5)
        rospy.Service("~get_poses", GetPoses, self._srv)
        if g("stream", True):
            rospy.Subscriber(g("image_topic", "ur5e/camera/image_raw"), Image, self._on_image, queue_size=1,
                             buff_size=2 ** 24)
        rospy.loginfo("object_detect: %s backend ready (%s)", self.backend,
                      "with the refiner" if self.detector.refiner else "one stage")

    def _detect(self, msg):
        rgb = image_to_rgb(msg, self.bridge)
        with self._lock:
            dets = self.detector.detect(rgb)
            latency = self.detector.last_latency
        return rgb, dets, latency

    def _srv(self, req):
        res = GetPosesResponse()
        res.pixel_points = PoseArray(header=req.image.header)
        try:
            _, dets, _ = self._detect(req.image)
        except (ImageError, DetectorError) as e:
            rospy.logwarn("object_detect: bad image in get_poses: %s", e)
            res.success, res.message = False, str(e)
            return res
        for (u, v), s in zip(dets.centres, dets.scores):
            res.pixel_points.poses.append(Pose(Point(float(u), float(v), float(s)), Quaternion(0, 0, 0, 1)))
        res.success, res.message = True, f"{len(dets)} lips"
        return res

    def _on_image(self, msg):
        received = time.time()  # wall clock: the stages' latencies (LipDetections.received)
        try:
            rgb, dets, latency = self._detect(msg)
        except (ImageError, DetectorError) as e:
            rospy.logwarn_throttle(5.0, "object_detect: skipping a frame: %s", e)
            return
        out = LipDetections(header=msg.header, image_width=rgb.shape[1], image_height=rgb.shape[0], latency=latency,
                            received=received)
        out.u, out.v = dets.centres[:, 0].tolist(), dets.centres[:, 1].tolist()
        out.width = (dets.boxes[:, 2] - dets.boxes[:, 0]).tolist()
        out.height = (dets.boxes[:, 3] - dets.boxes[:, 1]).tolist()
        out.score = dets.scores.tolist()
        out.sent = time.time()
        self.pub.publish(out)
