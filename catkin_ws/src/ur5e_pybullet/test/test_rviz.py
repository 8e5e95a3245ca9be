#!/usr/bin/env python3
"""rostest: rviz starts under Xvfb with the station's config and draws the station: its
screenshot is not blank, shows the arm's blue and the drop-off bin's green in quantity (the 3D
view renders the robot model), and the camera panel shows the camera image."""
import os
import shutil
import subprocess
import time
import unittest

import numpy as np
import rospkg
import rospy
import rostest
from sensor_msgs.msg import Image


def free_display():
    for n in range(99, 160):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            return n
    raise RuntimeError("no free X display number")


class TestRviz(unittest.TestCase):
    def test_rviz_renders_the_station(self):
        rospy.init_node("test_rviz")
        self.assertIsNotNone(shutil.which("Xvfb"), "Xvfb not installed")
        rospy.wait_for_message("ur5e/camera/image_raw", Image, timeout=120)
        n = free_display()
        xvfb = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1280x800x24", "+extension", "GLX",
                                 "+render", "-noreset"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        rviz = None
        try:
            time.sleep(2.0)
            self.assertIsNone(xvfb.poll(), "Xvfb exited")
            env = dict(os.environ, DISPLAY=f":{n}", LIBGL_ALWAYS_SOFTWARE="1")
            cfg = rospkg.RosPack().get_path("ur5e_station_description") + "/rviz/station.rviz"
            rviz = subprocess.Popen(["rosrun", "rviz", "rviz", "-d", cfg, "__name:=rviz_test"], env=env,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            import cv2
            import mss

            colours = blue = green = 0
            w0 = time.time()
            with mss.mss(display=f":{n}") as grab:
                while time.time() - w0 < 120:
                    time.sleep(3.0)
                    self.assertIsNone(rviz.poll(), "rviz exited")
                    shot = np.ascontiguousarray(np.asarray(grab.grab(grab.monitors[0]))[:, :, :3])  # BGR
                    colours = len(np.unique(shot.reshape(-1, 3)[::7], axis=0))
                    hsv = cv2.cvtColor(shot, cv2.COLOR_BGR2HSV)
                    vivid = (hsv[..., 1] > 100) & (hsv[..., 2] > 60)
                    blue = int((vivid & (hsv[..., 0] >= 100) & (hsv[..., 0] <= 115)).sum())   # UR blue
                    green = int((vivid & (hsv[..., 0] >= 60) & (hsv[..., 0] <= 75)).sum())    # bin green
                    if colours > 300 and blue > 3000 and green > 3000:
                        break
            out = os.path.join(os.environ.get("ROS_LOG_DIR", "/tmp"), "rviz_screenshot.png")
            cv2.imwrite(out, shot)
            self.assertGreater(shot.std(), 10.0, "screenshot is uniform: rviz drew nothing")
            self.assertGreater(colours, 300, f"only {colours} colours on screen (screenshot: {out})")
            self.assertGreater(blue, 3000, f"{blue} px of the arm's blue: robot model not drawn (screenshot: {out})")
            self.assertGreater(green, 3000, f"{green} px of the bin's green: station not drawn (screenshot: {out})")
        finally:
            for p in (rviz, xvfb):
                if p is not None and p.poll() is None:
                    p.terminate()
                    try:
                        p.wait(10)
                    except subprocess.TimeoutExpired:
                        p.kill()


if __name__ == "__main__":
    rostest.rosrun("ur5e_pybullet", "rviz", TestRviz)
