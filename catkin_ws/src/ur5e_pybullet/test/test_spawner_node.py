#!/usr/bin/env python3
"""rostest: the spawner keeps bottles at least `spacing` apart with the configured jitter."""
import time
import unittest

import numpy as np
import rospy
import rostest
from ur5e_station_msgs.msg import BottleEvent, BottleState, BottleStateArray


class TestSpawner(unittest.TestCase):
    def test_bottles_enter_spaced_jittered_and_coloured(self):
        rospy.init_node("test_spawner")
        events = []
        rospy.Subscriber("sim/bottle_events", BottleEvent, events.append, queue_size=500)
        truth = []
        rospy.Subscriber("sim/ground_truth", BottleStateArray, lambda m: truth.append(m), queue_size=10)
        w0 = time.time()
        while len([e for e in events if e.event == "spawned"]) < 12:
            self.assertLess(time.time() - w0, 180, f"only {len(events)} bottle events in 180 s")
            time.sleep(0.05)
        spacing = rospy.get_param("/bottle_spawner/spacing")
        jitter = rospy.get_param("/bottle_spawner/spacing_jitter")
        lateral = rospy.get_param("/bottle_spawner/lateral_jitter")
        last = truth[-1]
        on_belt = sorted([b for b in last.bottles if b.state == BottleState.ON_BELT], key=lambda b: b.pose.position.x)
        self.assertGreater(len(on_belt), 6)
        xs = np.array([b.pose.position.x for b in on_belt])
        gaps = np.diff(xs)
        print("positions along the belt:", np.round(xs, 3).tolist(), "gaps:", np.round(gaps, 3).tolist())
        self.assertGreaterEqual(gaps.min(), spacing - 0.005, f"bottles {gaps.min():.3f} m apart, spacing {spacing}")
        self.assertLessEqual(gaps.max(), spacing + jitter + 0.005)
        ys = np.array([b.pose.position.y for b in on_belt])
        self.assertLessEqual(np.abs(ys - 0.5).max(), lateral + 0.003)
        self.assertGreater(np.std(ys), 0.003, "no lateral jitter")
        colours = {(round(b.color.r, 2), round(b.color.g, 2), round(b.color.b, 2)) for b in on_belt}
        self.assertGreater(len(colours), len(on_belt) // 2, "colours are not random")


if __name__ == "__main__":
    rostest.rosrun("ur5e_pybullet", "spawner", TestSpawner)
