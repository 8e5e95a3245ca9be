#!/usr/bin/env python3
"""rostest: the operator panel (panel_node) under a virtual display. The test clicks (xdotool, a
real X pointer event) on a tracked bottle where the panel shows it; the controller must take that
bottle as its target and send a pick for it."""
import math
import os
import shutil
import subprocess
import time
import unittest

import rospy
import rostest
from ur5e_station_msgs.msg import ControllerStatus, PickEvent, TrackedBottleArray


def free_display() -> int:
    for n in range(90, 200):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            return n
    raise RuntimeError("no free X display number")


class TestPanelClick(unittest.TestCase):
    def test_click_on_a_bottle_picks_it(self):
        rospy.init_node("test_panel_click")
        for tool in ("Xvfb", "xdotool"):
            self.assertIsNotNone(shutil.which(tool), f"{tool} not installed")
        st = {"status": None, "tracks": None, "events": []}
        rospy.Subscriber("controller/status", ControllerStatus, lambda m: st.__setitem__("status", m), queue_size=5)
        rospy.Subscriber("controller/tracks", TrackedBottleArray, lambda m: st.__setitem__("tracks", m), queue_size=2)
        rospy.Subscriber("controller/pick_events", PickEvent, lambda m: st["events"].append(m), queue_size=50)
        n = free_display()
        xvfb = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1280x900x24", "-noreset"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        env = dict(os.environ, DISPLAY=f":{n}")
        panel = None
        try:
            time.sleep(2.0)
            self.assertIsNone(xvfb.poll(), "Xvfb exited")
            panel = subprocess.Popen(["rosrun", "ur5e_controller", "panel_node", "__name:=panel_test"], env=env)
            w0 = time.time()
            while (st["status"] is None or st["tracks"] is None) and time.time() - w0 < 300:
                time.sleep(0.2)
            self.assertIsNotNone(st["status"], "no controller status")
            self.assertEqual(st["status"].mode, "manual")
            win = ""
            while not win and time.time() - w0 < 320:
                r = subprocess.run(["xdotool", "search", "--name", "Station panel"], env=env, capture_output=True, text=True)
                win = r.stdout.split()[0] if r.stdout.split() else ""
                time.sleep(0.5)
            self.assertTrue(win, "the panel's window did not appear")
            r = subprocess.run(["xdotool", "getwindowgeometry", win], env=env, capture_output=True, text=True)
            x0, y0 = [int(v) for v in r.stdout.split("Position:")[1].split("(")[0].strip().split(",")]
            time.sleep(3.0)  # the panel has the image and the tracks by now
            target = None
            while target is None and time.time() - w0 < 420:
                m = st["tracks"]
                cands = [b for b in m.bottles if b.confirmed and b.hits >= 5 and math.isfinite(b.u)
                         and 200 <= b.u <= 440 and 100 <= b.v <= 380]  # near the image centre: reachable
                if cands:
                    target = min(cands, key=lambda b: abs(b.u - 320))
                else:
                    time.sleep(0.1)
            self.assertIsNotNone(target, "no tracked bottle near the image centre to click on")
            subprocess.run(["xdotool", "mousemove", "--sync", str(x0 + int(round(target.u))), str(y0 + int(round(target.v))),
                            "click", "1"], env=env, check=True)
            t_click = time.time()
            while time.time() - t_click < 30:
                s = st["status"]
                if any(e.track_id == target.id for e in st["events"]) or (s.target_id == target.id and s.state != "idle"):
                    break
                time.sleep(0.1)
            s = st["status"]
            events = [(e.event, e.track_id, e.success, e.reason[:60]) for e in st["events"]]
            self.assertTrue(any(e.track_id == target.id for e in st["events"]) or s.target_id == target.id,
                            f"clicked bottle {target.id} at ({target.u:.0f}, {target.v:.0f}); the controller's status: "
                            f"{s.state} target {s.target_id} '{s.message}'; pick events: {events}")
            self.assertTrue(all(e.track_id == target.id for e in st["events"]),
                            f"the controller picked something else than the clicked bottle {target.id}: {events}")
            self.assertIsNone(panel.poll(), "the panel exited")
        finally:
            if panel is not None and panel.poll() is None:
                panel.terminate()
                panel.wait(10)
            xvfb.terminate()
            xvfb.wait(10)


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_panel_click", TestPanelClick)
