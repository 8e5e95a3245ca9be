"""The acquisition node (the original's): saves frames of any image topic into the data set layout
the training CLI reads, on a service call or a key press, so images from a real camera can be
collected, labelled by hand (YOLO txt, e.g. with any YOLO labelling tool) and trained on.

Service ~capture (std_srvs/Trigger): save the latest frame. With a terminal, Enter saves too.
Parameters: image_topic, dataset (root directory), split (train | val | test).
Each frame: <dataset>/images/<split>/capture_<stamp>.jpg and an empty labels/<split>/....txt to
fill in; data.yaml is written if missing.
"""
from __future__ import annotations

import os
import sys
import threading

import cv2
import rospy
from cv_bridge import CvBridge
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger, TriggerResponse

from .image_conv import ImageError, image_to_rgb
from .labels import write_data_yaml


class CaptureNode:
    def __init__(self):
        g = lambda n, d: rospy.get_param("~" + n, d)  # noqa: E731
        self.root = os.path.abspath(os.path.expanduser(g("dataset", "~/lip_dataset")))
        self.split = g("split", "train")
        if self.split not in ("train", "val", "test"):
            raise ValueError(f"split must be train, val or test, got {self.split!r}")
        for sub in ("images", "labels"):
            os.makedirs(os.path.join(self.root, sub, self.split), exist_ok=True)
        if not os.path.exists(os.path.join(self.root, "data.yaml")):
            write_data_yaml(self.root)
        self.bridge = CvBridge()
        self._lock = threading.Lock()
        self._last = None
        topic = g("image_topic", "ur5e/camera/image_raw")
        rospy.Subscriber(topic, Image, self._on_image, queue_size=1, buff_size=2 ** 24)
        rospy.Service("~capture", Trigger, lambda _r: self.save())
        rospy.loginfo("capture: saving frames of %s into %s (%s) on ~capture%s", topic, self.root, self.split,
                      " or Enter" if sys.stdin.isatty() else "")
        if sys.stdin.isatty():
            threading.Thread(target=self._keys, daemon=True).start()

    def _on_image(self, msg):
        with self._lock:
            self._last = msg

    def _keys(self):
        for _ in sys.stdin:
            r = self.save()
            print(r.message, flush=True)

    def save(self) -> TriggerResponse:
        with self._lock:
            msg = self._last
        if msg is None:
            return TriggerResponse(success=False, message="no frame received yet")
        try:
            rgb = image_to_rgb(msg, self.bridge)
        except ImageError as e:
            return TriggerResponse(success=False, message=str(e))
        name = f"capture_{msg.header.stamp.secs:010d}_{msg.header.stamp.nsecs:09d}"
        path = os.path.join(self.root, "images", self.split, name + ".jpg")
        cv2.imwrite(path, rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 95])
        open(os.path.join(self.root, "labels", self.split, name + ".txt"), "a").close()
        return TriggerResponse(success=True, message=f"saved {path}")
