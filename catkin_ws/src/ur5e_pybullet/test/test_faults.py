#!/usr/bin/env python3
"""rostest of the simulator's faults (faults.test), each measured from the outside as a user of
the station would: image stamps and arrival times, joint_states, pixels, sim/ground_truth; bad
sim/inject_fault requests refused with a reason while the simulator keeps running."""
import math
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from control_msgs.msg import GripperCommand, GripperCommandAction, GripperCommandGoal
from geometry_msgs.msg import Point, Pose, Quaternion
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import ColorRGBA
from ur5e_station_msgs.msg import BottleState, BottleStateArray
from ur5e_station_msgs.srv import DeleteBottle, InjectFault, SpawnBottle, SpawnBottleRequest

from model_spawner.bottle import BottleSpec, bottle_urdf

# test-time only: the simulator package does not depend on the controller; this client keeps
# an answer that comes before send_goal returns (actionlib's drops it, see action_client.py)
from ur5e_motion.ros.action_client import SimpleActionClient

SCHEDULED_DROPOUT = (20.0, 0.6)   # test/faults_schedule.yaml


class Recorder:
    """Keeps (receive sim time, message or what `keep` makes of it) of a topic."""

    def __init__(self, topic, cls, keep=lambda m: m, **kw):
        self.items, self.keep = [], keep
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, cls, self._cb, queue_size=200, **kw)

    def _cb(self, m):
        item = (rospy.get_time(), self.keep(m))
        with self.lock:
            self.items.append(item)

    def since(self, t):
        with self.lock:
            return [x for x in self.items if x[0] >= t]

    def last(self):
        with self.lock:
            return self.items[-1][1] if self.items else None


def wait_until(t_sim, timeout_wall=180.0):
    w0 = time.time()
    while rospy.get_time() < t_sim:
        if time.time() - w0 > timeout_wall:
            raise AssertionError(f"sim time did not reach {t_sim:.2f} s within {timeout_wall} s wall "
                                 f"(now {rospy.get_time():.2f} s)")
        time.sleep(0.005)


def wait_sim(seconds):
    wait_until(rospy.get_time() + seconds)


def wait_for(pred, timeout_sim, what, timeout_wall=180.0):
    t_end, w0 = rospy.get_time() + timeout_sim, time.time()
    while not pred():
        if rospy.get_time() > t_end or time.time() - w0 > timeout_wall:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.005)


def _image_summary(m):
    """(stamp, mean brightness) of an image: the test keeps no pixels."""
    return m.header.stamp.to_sec(), float(np.frombuffer(m.data, np.uint8).mean())


class TestFaults(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_faults")
        cls.images = Recorder("ur5e/camera/image_raw", Image, _image_summary, buff_size=2 ** 24)
        cls.infos = Recorder("ur5e/camera/camera_info", CameraInfo, lambda m: m.header.stamp.to_sec())
        rospy.wait_for_message("clock", Clock, timeout=120)
        cls.js = Recorder("joint_states", JointState)
        cls.gt = Recorder("sim/ground_truth", BottleStateArray)
        rospy.wait_for_service("sim/inject_fault", 60)
        cls.inject_srv = rospy.ServiceProxy("sim/inject_fault", InjectFault)
        cls.spawn = rospy.ServiceProxy("sim/spawn_bottle", SpawnBottle)
        cls.delete = rospy.ServiceProxy("sim/delete_bottle", DeleteBottle)
        cls.grip = SimpleActionClient("gripper_controller/gripper_cmd", GripperCommandAction)
        assert cls.grip.wait_for_server(rospy.Duration(60)), "no GripperCommand server"
        cls.base_latency = float(rospy.get_param("/ur5e_sim/camera/latency"))
        cls.rate = float(rospy.get_param("/ur5e_sim/camera/rate"))
        wait_for(lambda: cls.images.last() is not None, 30, "camera frames")

    def inject(self, kind, start, duration, params=""):
        res = self.inject_srv(kind=kind, start=start, duration=duration, params_yaml=params)
        self.assertTrue(res.success, f"inject_fault {kind} {params} refused: {res.message}")
        return res

    def image_stamps(self, t_from):
        return np.array([s for _, (s, _) in self.images.since(t_from)])

    # ------------------------------------------------------------------ tests
    def test_00_the_schedule_file_loaded_at_start_drops_its_frames(self):
        t0, dur = SCHEDULED_DROPOUT
        first = self.images.items[0][1][0]
        self.assertLess(first, t0 - 1.0, f"the test's first frame is stamped {first:.2f} s: too late to see the "
                                         f"scheduled dropout at {t0} s (the machine is too slow for this test)")
        wait_until(t0 + dur + 1.0)
        stamps = self.image_stamps(0.0)
        infos = np.array([s for _, s in self.infos.since(0.0)])
        inside = stamps[(stamps >= t0 - 1e-6) & (stamps < t0 + dur - 1e-6)]
        self.assertEqual(len(inside), 0, f"frames stamped inside the scheduled dropout: {inside}")
        self.assertFalse(np.any((infos >= t0 - 1e-6) & (infos < t0 + dur - 1e-6)), "camera_info inside the dropout")
        self.assertTrue(np.any((stamps > t0 - 0.5) & (stamps < t0)), "frames right before the dropout")
        self.assertTrue(np.any((stamps >= t0 + dur) & (stamps < t0 + dur + 0.5)), "frames right after it")

    def test_01_bad_requests_are_refused_with_a_reason_and_the_sim_keeps_running(self):
        now = rospy.get_time()
        cases = [
            ("camera_smoke", now + 1, 1.0, "", "unknown fault kind"),
            ("camera_dropout", math.nan, 1.0, "", "finite"),
            ("camera_dropout", now + 1, -1.0, "", "duration"),
            ("camera_dropout", now + 1, math.inf, "", "finite"),
            ("gripper_slow", now + 1, 1.0, "{factor: [2", "not valid yaml"),
            ("gripper_slow", now + 1, 1.0, "[2.0]", "mapping"),
            ("gripper_slow", now + 1, 1.0, "{speed: 2.0}", "unknown parameter"),
            ("gripper_slow", now + 1, 1.0, "{factor: .nan}", "out of range"),
            ("nudge", now + 1, 0.0, "{dy: 0.02}", "exactly one of 'id'"),
            ("kill_detector", now + 1, 0.0, "", "scenario runner"),
            # the robot's faults exist in the driver:=real profile only (this test runs legacy)
            ("protective_stop", now + 1, 0.0, "", "driver:=real"),
            ("speed_slider", now + 1, 0.0, "{fraction: 0.5}", "driver:=real"),
        ]
        for kind, start, duration, params, words in cases:
            res = self.inject_srv(kind=kind, start=start, duration=duration, params_yaml=params)
            self.assertFalse(res.success, f"{kind} start={start} duration={duration} {params!r} was accepted")
            self.assertIn(words, res.message, f"{kind} {params!r}: the reason does not say why: {res.message!r}")
        t0 = rospy.get_time()
        wait_sim(0.5)
        self.assertGreater(len(self.image_stamps(t0)), 0.5 * self.rate * 0.5, "the camera stopped after bad requests")
        ok = self.inject("camera_latency", rospy.get_time() + 1000.0, 1.0, "{latency: 0.0}")
        self.assertIn("camera_latency", ok.message)

    def test_02_no_frames_are_published_during_a_dropout(self):
        start, dur = rospy.get_time() + 0.5, 1.0
        self.inject("camera_dropout", start, dur)
        wait_until(start + dur + 0.7)
        stamps = self.image_stamps(start - 0.7)
        infos = np.array([s for _, s in self.infos.since(start - 0.7)])
        inside = stamps[(stamps >= start - 1e-6) & (stamps < start + dur - 1e-6)]
        self.assertEqual(len(inside), 0, f"{len(inside)} frames stamped inside the dropout [{start:.3f}, "
                                         f"{start + dur:.3f}): {inside}")
        self.assertFalse(np.any((infos >= start - 1e-6) & (infos < start + dur - 1e-6)), "camera_info during the dropout")
        gaps = np.diff(stamps)
        self.assertAlmostEqual(gaps.max(), dur, delta=1.5 / self.rate, msg=f"the gap is {gaps.max():.3f} s, the dropout {dur} s")
        self.assertEqual(int(np.sum(gaps > 1.5 / self.rate)), 1, f"one gap only: {gaps}")

    def test_03_latency_delays_frames_keeping_capture_stamps_and_order(self):
        extra, jitter = 0.25, 0.03
        start, dur = rospy.get_time() + 0.5, 3.0
        self.inject("camera_latency", start, dur, f"{{latency: {extra}, jitter: {jitter}, distribution: uniform}}")
        wait_until(start + dur + 1.0)
        items = self.images.since(start - 1.0)
        recv = np.array([r for r, _ in items])
        stamps = np.array([s for _, (s, _) in items])
        lat = recv - stamps
        self.assertTrue(np.all(np.diff(stamps) > 0), "frames out of order")
        # a latency fault delays, it drops nothing; the image publisher's queue (2, as camera drivers
        # keep it) may drop one under CI's load, which is transport, not the fault (one that
        # flushed its queue at its end would lose the 0.25 s it holds: 3 or 4 frames)
        lost = int(np.sum(np.maximum(np.round(np.diff(stamps) * self.rate) - 1, 0)))
        self.assertLessEqual(lost, 1, f"{lost} frames lost of {len(stamps) + lost} (gaps up to "
                             f"{np.diff(stamps).max():.3f} s): a latency fault delays, it drops nothing")
        late = lat[(stamps >= start + 0.01) & (stamps < start + dur - 0.01)]
        before = lat[stamps < start - 0.01]
        self.assertGreater(len(late), 0.8 * dur * self.rate, "too few delayed frames")
        expected = self.base_latency + extra
        # the receive time is the test's last /clock (125 Hz) when its callback runs: a few ms
        # early at most, and later by however long delivery takes; on a loaded machine that
        # delay (in sim time: the sim may run faster than real time) is in both the frames
        # before the fault and the delayed ones, so the fault's own delay is their difference
        # (the test's own clock may lag too, under load: single frames can look early or late;
        # the checks are on the median and on percentiles)
        delivery = max(0.0, float(np.median(before)) - self.base_latency)
        self.assertGreater(float(np.median(before)), self.base_latency - 0.015, "the camera's own latency before the fault")
        self.assertAlmostEqual(float(np.median(late) - np.median(before)), extra, delta=0.02,
                               msg=f"median latency {np.median(late):.3f} s in the fault, {np.median(before):.3f} s "
                                   f"before it: expected {extra:.3f} s more")
        p10 = float(np.percentile(late, 10))
        self.assertGreater(p10, expected - jitter - 0.015 - max(0.0, self.base_latency - float(np.percentile(before, 10))),
                           f"frames came early: 10th percentile {p10:.3f} s")
        p90 = float(np.percentile(late, 90))
        self.assertLess(p90, expected + jitter + 0.03 + delivery + max(0.0, float(np.percentile(before, 90)) -
                                                                       float(np.median(before))),
                        f"frames came late: 90th percentile {p90:.3f} s")
        self.assertGreater(late.max() - late.min(), jitter, f"no jitter visible: {late.min():.3f}..{late.max():.3f}")

    def _gap(self, m):
        return m.position[m.name.index("left_finger_joint")] + m.position[m.name.index("right_finger_joint")]

    def _full_close_duration(self):
        """Open, then close on nothing; the full stroke's time from joint_states stamps."""
        self.grip.send_goal_and_wait(GripperCommandGoal(command=GripperCommand(0.085, 0.0)), rospy.Duration(60))
        t0 = rospy.get_time()
        self.grip.send_goal(GripperCommandGoal(command=GripperCommand(0.0, 0.0)))
        self.assertTrue(self.grip.wait_for_result(rospy.Duration(60)), "the close did not finish")
        res = self.grip.get_result()
        self.assertTrue(res.reached_goal and not res.stalled, f"close on nothing: {res}")
        wait_sim(0.2)
        msgs = [m for _, m in self.js.since(t0)]
        gap = np.array([self._gap(m) for m in msgs])
        t = np.array([m.header.stamp.to_sec() for m in msgs])
        moving = np.nonzero((gap < 0.085 - 0.0005) & (gap > 0.0005))[0]
        self.assertGreater(len(moving), 10, "no finger motion in joint_states")
        return t[moving[-1] + 1] - t[moving[0] - 1]

    def test_04_a_slow_gripper_takes_factor_times_its_closing_time(self):
        closing = float(rospy.get_param("/ur5e_sim/gripper/closing_time"))
        factor = 2.0
        self.inject("gripper_slow", rospy.get_time(), 3 * factor * closing + 2.0, f"{{factor: {factor}}}")
        d = self._full_close_duration()
        self.assertAlmostEqual(d, factor * closing, delta=0.1 * closing,
                               msg=f"full close took {d:.3f} s; {factor} x {closing} s expected")
        self.grip.send_goal_and_wait(GripperCommandGoal(command=GripperCommand(0.085, 0.0)), rospy.Duration(60))

    def test_05_the_image_darkens_with_the_lighting_and_recovers(self):
        start, dur = rospy.get_time() + 0.5, 1.5
        self.inject("lighting", start, dur, "{ambient: 0.15, diffuse: 0.15}")
        wait_until(start + dur + 0.8)
        frames = [v for _, v in self.images.since(start - 0.8)]
        before = [b for s, b in frames if s < start - 0.01]
        during = [b for s, b in frames if start + 0.01 <= s < start + dur - 0.01]
        after = [b for s, b in frames if s >= start + dur + 0.01]
        self.assertTrue(before and during and after, f"frames before/during/after: {len(before)}/{len(during)}/{len(after)}")
        b0, b1, b2 = np.mean(before), np.mean(during), np.mean(after)
        self.assertLess(b1, 0.8 * b0, f"mean brightness {b0:.1f} -> {b1:.1f}: the lighting fault did not darken the image")
        self.assertLess(max(during), min(before), "every frame under the fault is darker")
        self.assertAlmostEqual(b2, b0, delta=0.02 * b0, msg=f"brightness {b2:.1f} after the fault, {b0:.1f} before")

    def _spawn(self, xyz, name):
        req = SpawnBottleRequest(name=name, model_xml=bottle_urdf(BottleSpec()),
                                 pose=Pose(Point(*xyz), Quaternion(0, 0, 0, 1)), color=ColorRGBA(0.9, 0.3, 0.1, 1),
                                 match_belt_velocity=True, lip_diameter=0.02, height=BottleSpec().height)
        res = self.spawn(req)
        self.assertTrue(res.success, res.message)
        wait_for(lambda: self._bottle(res.id) is not None, 5, f"{name} in the ground truth")
        return res.id

    def _bottle(self, bid, msg=None):
        m = msg if msg is not None else self.gt.last()
        for b in (m.bottles if m else []):
            if b.id == bid:
                return b
        return None

    def test_06_a_nudged_bottle_moves_sideways_by_physics(self):
        a = self._spawn((-0.55, 0.50, 0.7505), "nudge_a")
        b = self._spawn((-0.40, 0.50, 0.7505), "nudge_b")
        wait_sim(0.5)
        start, push = rospy.get_time() + 0.3, 0.5
        self.inject("nudge", start, push, f"{{id: {a}, dy: 0.04}}")
        x_b = self._bottle(b).pose.position.x + 0.1 * (start - rospy.get_time())
        self.inject("nudge", start, push, f"{{x: {x_b:.4f}, dy: -0.03}}")
        wait_until(start + push + 0.7)
        track = [(m.header.stamp.to_sec(), self._bottle(a, m), self._bottle(b, m)) for _, m in self.gt.since(start - 0.6)]
        t = np.array([s for s, _, _ in track])
        ya = np.array([p.pose.position.y for _, p, _ in track])
        yb = np.array([p.pose.position.y for _, _, p in track])
        xa = np.array([p.pose.position.x for _, p, _ in track])
        pre = t < start - 0.01
        for name, y, dy in (("a (by id)", ya, 0.04), ("b (nearest x)", yb, -0.03)):
            self.assertLess(np.ptp(y[pre]), 0.001, f"bottle {name} moved sideways before the push")
            moved = y[-1] - y[pre].mean()
            self.assertAlmostEqual(moved, dy, delta=0.008, msg=f"bottle {name} moved {moved:+.4f} m, pushed {dy:+.3f} m")
            steps = np.abs(np.diff(y))
            self.assertLess(steps.max(), 0.5 * abs(dy), f"bottle {name} jumped {steps.max():.4f} m between two samples")
            mid = (np.abs(y - y[pre].mean()) > 0.1 * abs(dy)) & (np.abs(y - y[-1]) > 0.1 * abs(dy))
            self.assertGreaterEqual(int(mid.sum()), 5, f"bottle {name}: the move is not gradual ({mid.sum()} samples)")
        v = np.polyfit(t[-10:], xa[-10:], 1)[0]
        self.assertAlmostEqual(v, float(rospy.get_param("/ur5e_sim/belt/speed")), delta=0.01,
                               msg="the nudged bottle is still carried by the belt")
        last = self.gt.last()
        for bid in (a, b):
            self.assertEqual(self._bottle(bid, last).state, BottleState.ON_BELT, f"bottle {bid} knocked over")
            self.delete(bid)

    def test_07_belt_speed_through_the_service(self):
        base = float(rospy.get_param("/ur5e_sim/belt/speed"))
        start, dur = rospy.get_time() + 0.3, 1.5
        self.inject("belt_speed", start, dur, "{speed: 0.2}")
        wait_until(start + dur + 0.8)
        speeds = [(m.header.stamp.to_sec(), m.belt_speed) for _, m in self.gt.since(start - 0.3)]
        during = [v for s, v in speeds if start + 0.5 <= s < start + dur]
        self.assertTrue(during and all(abs(v - 0.2) < 1e-3 for v in during), f"belt during the fault: {during}")
        self.assertAlmostEqual(speeds[-1][1], base, delta=1e-3, msg="the belt is back at its speed after the fault")
        self.assertTrue(all(abs(v - base) < 1e-3 for s, v in speeds if s < start - 0.01), "changed before the start")


if __name__ == "__main__":
    rostest.rosrun("ur5e_pybullet", "faults", TestFaults)
