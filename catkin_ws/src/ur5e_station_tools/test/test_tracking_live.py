#!/usr/bin/env python3
"""rostest: the controller's tracks from the live simulated camera against the simulator's ground
truth over 30 s of sim time: every bottle in view gets one track ID and keeps it, every
confirmed track is one bottle (one-to-one: no ID switches, no merged or split identities), scored
with py-motmetrics through ur5e_station_tools.evaluation.station_report."""
import collections
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from sensor_msgs.msg import CameraInfo
from ur5e_station_msgs.msg import BottleStateArray, TrackedBottleArray

from ur5e_controller.tracking import CameraModel
from ur5e_motion.ros import conversions as cv
from ur5e_station_tools.evaluation import station_report as sr


class TestTrackingLive(unittest.TestCase):
    def test_tracks_match_the_bottles_one_to_one(self):
        rospy.init_node("test_tracking_live")
        tfb = tf2_ros.Buffer(rospy.Duration(60))
        tf2_ros.TransformListener(tfb)
        T_wb = cv.transform_matrix(tfb.lookup_transform("world", "base", rospy.Time(0), rospy.Duration(120)))
        info = rospy.wait_for_message("ur5e/camera/camera_info", CameraInfo, timeout=120)
        cam = CameraModel.from_camera_info(info.width, info.height, info.K, info.D)
        lock = threading.Lock()
        rec = sr.Recording()

        def on_truth(m):
            with lock:
                rec.truth.append(sr.TruthSample(m.header.stamp.to_sec(), np.array([b.id for b in m.bottles], int),
                                                np.array([[b.lip.x, b.lip.y, b.lip.z] for b in m.bottles]).reshape(-1, 3),
                                                np.array([b.state for b in m.bottles], int)))

        def on_tracks(m):
            stamp = m.header.stamp.to_sec()
            try:
                T = cv.transform_matrix(tfb.lookup_transform("base", info.header.frame_id, m.header.stamp, rospy.Duration(0.5)))
            except tf2_ros.TransformException:
                return
            seen = [b for b in m.bottles if b.confirmed and b.last_seen == stamp]
            pts = np.array([(T_wb @ [b.position.x, b.position.y, b.position.z, 1.0])[:3] for b in seen]).reshape(-1, 3)
            with lock:
                rec.frames.append(sr.Frame(stamp, T_wb @ T, [b.id for b in seen], pts, m.perception_latency))

        rospy.Subscriber("sim/ground_truth", BottleStateArray, on_truth, queue_size=50)
        rospy.wait_for_message("controller/tracks", TrackedBottleArray, timeout=300)
        time.sleep(3.0)  # the first tracks confirm
        rospy.Subscriber("controller/tracks", TrackedBottleArray, on_tracks, queue_size=50)
        t0 = rospy.get_time()
        while rospy.get_time() - t0 < rospy.get_param("~sim_seconds", 30.0) and not rospy.is_shutdown():
            time.sleep(0.2)
        with lock:
            frames = [f for f in rec.frames if f.stamp > t0 + 1.0]
            truth = list(rec.truth)
        self.assertGreater(len(frames), 300, f"only {len(frames)} tracked frames in 30 s (camera at 15 Hz)")
        m = sr.idf1(frames, truth, cam, max_dist=0.015, margin_px=25.0)
        # one-to-one: each bottle's matched track IDs, each track ID's bottles
        ids_of = collections.defaultdict(set)
        bottles_of = collections.defaultdict(set)
        seen_at = collections.defaultdict(list)   # (bottle, track id) -> [(stamp, u, v)]
        for f in frames:
            s = sr.truth_at(truth, f.stamp)
            for tid, p in zip(f.hyp_ids, f.hyp_points):
                d = np.linalg.norm(s.lips - p, axis=1)
                j = int(np.argmin(d))
                if d[j] < 0.015:
                    ids_of[int(s.ids[j])].add(tid)
                    bottles_of[tid].add(int(s.ids[j]))
                    uv, _ = cam.project(p[None, :], f.T_world_cam)
                    seen_at[(int(s.ids[j]), tid)].append((f.stamp, float(uv[0, 0]), float(uv[0, 1])))
        split = {b: sorted(t) for b, t in ids_of.items() if len(t) > 1}
        merged = {t: sorted(b) for t, b in bottles_of.items() if len(b) > 1}
        # where in time and in the image each identity of a split bottle was seen (why it split)
        for b, tids in split.items():
            for tid in tids:
                obs = seen_at[(b, tid)]
                print(f"tracking_live: bottle {b} as track {tid}: {len(obs)} frames, "
                      f"t {obs[0][0] - t0:.2f}-{obs[-1][0] - t0:.2f} s, px ({obs[0][1]:.0f},{obs[0][2]:.0f})"
                      f" -> ({obs[-1][1]:.0f},{obs[-1][2]:.0f})", flush=True)
        # the figures, in the test's log whether it passes or not (margins are visible in CI)
        print(f"tracking_live: frames={len(frames)} bottles={len(ids_of)} split={split} merged={merged} "
              f"idf1={m['idf1']:.4f} switches={m['num_switches']} latency_median="
              f"{np.median([f.latency for f in frames]) if frames else float('nan'):.4f}", flush=True)
        self.assertGreaterEqual(len(ids_of), 10, f"only {len(ids_of)} bottles tracked in 30 s")
        self.assertEqual(split, {}, f"bottles that got more than one track ID: {split}")
        self.assertEqual(merged, {}, f"track IDs given to more than one bottle: {merged}")
        self.assertEqual(m["num_switches"], 0, m)
        # one-to-one is asserted exactly above; IDF1 also counts the frames before a track is
        # confirmed (a few per bottle of the ~45 it is in view at 0.10 m/s) and the image borders,
        # so it stays below 1 without any identity error (0.947 measured in CI, 0.98 offline at 3x)
        self.assertGreaterEqual(m["idf1"], 0.92, m)


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_tracking_live", TestTrackingLive)
