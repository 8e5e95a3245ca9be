#!/usr/bin/env python3
"""rostest (fuzz.test): random and malformed input to every topic, service and action the station
offers; every node stays up (same pid: a crash that roslaunch respawns counts) and answers with
an error where it has an answer channel; afterwards the station still works.

What is fuzzed is found from the master, not listed here: every topic a station node subscribes
to (but /clock, /rosout and /tf*), every service a station node offers (but the logger
services), and every action server (a topic pair .../goal + .../cancel). Messages are made from
the message classes themselves (genpy __slots__ / _slot_types, recursively): floats from {nan,
inf, -inf, 1e308, -0.0, random}, integers over their type's range, strings empty, random, very
long or unknown frame ids, arrays empty, random and huge (1e5..1e6 numbers), header stamps 0, far
past, now and far future; plus targeted malformed cases per type (images whose encoding, step or
data length lie, camera_info with a zero or NaN K, joint_states with mismatched lengths, lip
detections with mismatched u/v, clicked points in unknown frames, cancels stamped in the future,
requests and goals with NaN, out-of-range and stale values). The RNG is seeded: a run is
repeatable. Parameters: ~seed, ~messages (per topic), ~rate (Hz), ~calls (per service),
~goals (per action), ~belt_speed (set again before the checks afterwards).

Fails on: a node gone or with a new pid, an exception escaping a callback or service handler
(rospy's "bad callback" / "Error processing request" on /rosout), a service call without an
answer within 60 s, a refusal without a reason, a targeted bad request accepted or valid goal
failing, a goal that does not end or that the server cancels unasked; then on any of the checks
afterwards (clock, joint_states, images, controller status and tracks, a place goal, GetPoses).

Known limits, not ours to change: robot_state_publisher publishes TF at a joint_states message's
stamp and afterwards ignores older ones, so joint_states that carry the arm's joint names are
sent at the current stamp only (a far-future one would stop the arm's TF for the rest of the
run); and it aborts (std::runtime_error "Time is out of dual 32-bit range", exit -6) on a
stamp at the end of ROS time (2^32 - 1 s), so joint_states go out at most 1e6 s ahead. Python
actionlib clients take a status array from any publisher: a fuzzed status without
their goal marks it lost, which can end a running motion (aborted, with a reason). Nothing
subscribes to camera_info while the station runs (the controller reads it once at start), so
its cases only go out if something does.
"""
import io
import math
import random
import threading
import time
import unittest
import xmlrpc.client

import actionlib
import genpy
import numpy as np
import rosgraph
import roslib.message
import rospy
import rosservice
import rostest
import yaml
from actionlib_msgs.msg import GoalID, GoalStatus
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger
from ur5e_station_msgs.msg import ControllerStatus, LipDetections, MovementAction, MovementGoal, TrackedBottleArray
from ur5e_station_msgs.srv import GetPoses, SetBeltSpeed, SetSpeedSliderFraction
from ur_dashboard_msgs.msg import RobotMode, SafetyMode

from model_spawner.bottle import BottleSpec, bottle_urdf
from ur5e_motion.config import default_paths
from ur5e_motion.ros.action_client import SimpleActionClient

NAME = "/test_fuzz"
EXCLUDED_TOPICS = ("/clock", "/rosout", "/rosout_agg")
LOGGER_SERVICES = ("/get_loggers", "/set_logger_level")
FRAMES = ("world", "base", "base_link", "tool0", "camera_optical_frame", "conveyor_link")
BAD_FRAMES = ("no_such_frame", "/world", "", " ", "world\x00", "base/../world", "x" * 300, "\u30dc\u30c8\u30eb")
ENCODINGS = ("rgb8", "bgr8", "mono8", "mono16", "rgba8", "bgra8", "8UC3", "16UC1", "32FC1", "64FC3", "8SC1",
             "bayer_rggb8", "yuv422", "garbage", "", "RGB8", "8UC9")
ARM_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
              "wrist_3_joint"]
FINGERS = ["left_finger_joint", "right_finger_joint"]
INT_RANGES = {"int8": (-2 ** 7, 2 ** 7 - 1), "byte": (-2 ** 7, 2 ** 7 - 1), "uint8": (0, 2 ** 8 - 1),
              "char": (0, 2 ** 8 - 1), "int16": (-2 ** 15, 2 ** 15 - 1), "uint16": (0, 2 ** 16 - 1),
              "int32": (-2 ** 31, 2 ** 31 - 1), "uint32": (0, 2 ** 32 - 1), "int64": (-2 ** 63, 2 ** 63 - 1),
              "uint64": (0, 2 ** 64 - 1)}
ESCAPED = ("bad callback", "Error processing request", "Traceback")  # rospy's words for an escaped exception
SPECIAL = (math.nan, math.inf, -math.inf, 1e308, -1e308, -0.0, 0.0, 5e-324)
SPECIAL32 = (math.nan, math.inf, -math.inf, 3e38, -3e38, -0.0, 0.0, 1e-45)
HUGE = (100_000, 300_000, 1_000_000)
REFUSE, SUCCEED = "refuse", "succeed"   # what a targeted request or goal must get
# robotiq_2f_gripper_action_server (the real-driver profile's gripper): a goal out of its bounds is
# accepted and never run nor finished (the fingers stay); a cancel ends it
HANG = "hang"
QUIET = ("idle", "stopped")  # the controller's states in which nothing moves
# what the UR driver publishes latched, on change: a fuzzed message stays until the next change
DRIVER_STATE_TOPICS = [("ur_hardware_interface/robot_program_running", Bool),
                       ("ur_hardware_interface/robot_mode", RobotMode),
                       ("ur_hardware_interface/safety_mode", SafetyMode)]


# ==================================================================== helpers
def summarize(v, budget=400) -> str:
    """A short description of a message or value (arrays by length, long strings cut)."""
    s = _summ(v, 0)
    return s if len(s) <= budget else s[:budget] + "..."


def _summ(v, depth):
    if isinstance(v, genpy.Message):
        if depth > 3:
            return type(v).__name__ + "(...)"
        return f"{type(v).__name__}(" + ", ".join(f"{n}={_summ(getattr(v, n), depth + 1)}" for n in v.__slots__) + ")"
    if isinstance(v, (bytes, bytearray)):
        return f"bytes[{len(v)}]"
    if isinstance(v, (list, tuple)):
        if len(v) > 4:
            return f"[{len(v)} x {_summ(v[0], depth + 1)}, ...]"
        return "[" + ", ".join(_summ(x, depth + 1) for x in v) + "]"
    if isinstance(v, str):
        return repr(v if len(v) <= 24 else v[:16] + f"...({len(v)} chars)")
    if isinstance(v, (genpy.Time, genpy.Duration)):
        return f"{v.secs}.{v.nsecs:09d}"
    if isinstance(v, float):
        return f"{v:.4g}"
    return repr(v)


def node_pid(master, node):
    uri = master.lookupNode(node)
    code, msg, pid = xmlrpc.client.ServerProxy(uri).getPid(NAME)
    if code != 1:
        raise RuntimeError(msg)
    return int(pid)


def wait_for(pred, timeout, poll=0.1):
    t0 = time.time()
    while time.time() - t0 < timeout and not rospy.is_shutdown():
        v = pred()
        if v:
            return v
        time.sleep(poll)
    return pred()


class Fuzzer:
    """Random message contents from genpy's type descriptions (seeded, so runs repeat)."""

    BUDGET = 1_000_000  # numbers in the huge arrays of one message (memory stays sane)

    def __init__(self, seed):
        self.rng = random.Random(seed)
        self.np = np.random.default_rng(seed)
        self._budget = self.BUDGET

    # ---------------------------------------------------------------- scalars
    def float(self, t="float64"):
        r = self.rng.random()
        if r < 0.45:
            return self.rng.choice(SPECIAL32 if t == "float32" else SPECIAL)
        if r < 0.8:
            return self.rng.uniform(-2.0, 2.0)
        return self.rng.uniform(-1e6, 1e6)

    def int(self, t):
        lo, hi = INT_RANGES[t]
        r = self.rng.random()
        if r < 0.4:
            return self.rng.choice([lo, hi, 0, 1, hi - 1] + ([-1] if lo < 0 else []))
        if r < 0.7:
            return self.rng.randint(max(lo, -20), min(hi, 20))
        return self.rng.randint(lo, hi)

    def string(self, field=""):
        r = self.rng.random()
        if "frame" in field and r < 0.6:
            return self.rng.choice(FRAMES + BAD_FRAMES)
        if field == "encoding" and r < 0.7:
            return self.rng.choice(ENCODINGS)
        if r < 0.2:
            return ""
        if r < 0.6:
            return "".join(self.rng.choice("abcdefghijklmnopqrstuvwxyz_/0123456789 ") for _ in range(self.rng.randint(1, 24)))
        if r < 0.7:
            return "x" * self.rng.choice([1000, 100_000])
        if r < 0.8:
            return self.rng.choice(["{factor: .nan}", "[1, 2", "!!python/object/apply:os.system ['true']", "\x00\x01",
                                    "\u30dc\u30c8\u30eb \U0001F37E", "null", "{a: {b: {c: [1, 2, 3]}}}", "' OR 1=1 --"])
        return self.rng.choice(FRAMES + BAD_FRAMES)

    def stamp(self, now=None):
        now = rospy.get_time() if now is None else now
        c = self.rng.choice(["zero", "past", "old", "now", "now", "soon", "future", "max"])
        return {"zero": rospy.Time(0), "past": rospy.Time(1), "old": rospy.Time.from_sec(max(now - 3600.0, 0.0)),
                "now": rospy.Time.from_sec(now), "soon": rospy.Time.from_sec(now + 0.05),
                "future": rospy.Time.from_sec(now + 1e6), "max": rospy.Time(2 ** 32 - 1, 999_999_999)}[c]

    def duration(self):
        c = self.rng.random()
        if c < 0.4:
            return self.rng.choice([rospy.Duration(0), rospy.Duration(-1), rospy.Duration(2 ** 31 - 1, 999_999_999),
                                    rospy.Duration(-2 ** 31), rospy.Duration(0, 1)])
        return rospy.Duration.from_sec(self.rng.uniform(-10.0, 30.0))

    # ---------------------------------------------------------------- composite
    def array_length(self, numeric, depth):
        r = self.rng.random()
        if r < 0.25:
            return 0
        if numeric and r > 0.9 and depth <= 3:
            n = self.rng.choice(HUGE)
            if n <= self._budget:
                self._budget -= n
                return n
        if not numeric and r > 0.9:
            return self.rng.choice([50, 300]) if depth <= 1 else 10
        return self.rng.randint(1, 10)

    def numeric_array(self, base, n):
        if base in ("float64", "float32"):
            a = self.np.uniform(-2.0, 2.0, n) if self.rng.random() < 0.5 else self.np.uniform(-1e6, 1e6, n)
            k = self.np.integers(0, n, max(1, n // 50)) if n else []
            a[k] = self.np.choice(np.array(SPECIAL32 if base == "float32" else SPECIAL), len(k))
            return a.tolist()
        lo, hi = INT_RANGES[base]
        return self.np.integers(lo, hi, n, endpoint=True, dtype=np.uint64 if base == "uint64" else np.int64).tolist()

    def value(self, t, field="", depth=0):
        if t.endswith("]"):
            base, _, size = t[:-1].partition("[")
            numeric = base in INT_RANGES or base in ("float32", "float64")
            n = int(size) if size else self.array_length(numeric, depth)
            if base in ("uint8", "char"):
                return self.np.integers(0, 256, n, dtype=np.uint8).tobytes()
            if numeric:
                return self.numeric_array(base, n)
            return [self.value(base, field, depth + 1) for _ in range(n)]
        if t in ("float64", "float32"):
            return self.float(t)
        if t in INT_RANGES:
            return self.int(t)
        if t == "bool":
            return self.rng.random() < 0.5
        if t == "string":
            return self.string(field)
        if t == "time":
            return self.stamp()
        if t == "duration":
            return self.duration()
        if t == "Header":
            t = "std_msgs/Header"
        return self.message(roslib.message.get_message_class(t), depth + 1)

    def message(self, cls, depth=0):
        if depth == 0:
            self._budget = self.BUDGET
        m = cls()
        for name, t in zip(cls.__slots__, cls._slot_types):
            setattr(m, name, self.value(t, name, depth))
        return m


# ==================================================================== targeted cases, by type
def _img(w, h, enc, step, data, stamp=None, frame="camera_optical_frame"):
    m = Image(width=w, height=h, encoding=enc, step=step, data=data)
    m.header.stamp = stamp if stamp is not None else rospy.Time.now()
    m.header.frame_id = frame
    return m


def image_cases(fz):
    now = rospy.Time.now()
    rgb = fz.np.integers(0, 256, 640 * 480 * 3, dtype=np.uint8).tobytes()
    f32 = np.full(64 * 48, np.nan, np.float32)
    f32[::7] = np.inf
    return [
        ("bgr8 pixels labelled mono16, step of mono8", _img(640, 480, "mono16", 640, rgb[:640 * 480])),
        ("encoding 'garbage'", _img(640, 480, "garbage", 1920, rgb)),
        ("no encoding", _img(640, 480, "", 1920, rgb)),
        ("bgr8 valid", _img(640, 480, "bgr8", 1920, rgb)),
        ("zero size", _img(0, 0, "rgb8", 0, b"")),
        ("zero width, data given", _img(0, 480, "rgb8", 0, rgb)),
        ("truncated data", _img(640, 480, "rgb8", 1920, rgb[:100])),
        ("step smaller than width x channels", _img(1000, 480, "rgb8", 1920, rgb)),
        ("width x height x step far beyond the data", _img(2 ** 32 - 1, 2 ** 32 - 1, "rgb8", 2 ** 32 - 1, rgb[:10])),
        ("float image all NaN/inf", _img(64, 48, "32FC1", 256, f32.tobytes())),
        ("16UC3 odd data length", _img(640, 480, "16UC3", 3840, rgb[:-1])),
        ("yuv422 odd width", _img(641, 480, "yuv422", 1282, rgb[:641 * 2 * 480])),
        ("bayer 1x1", _img(1, 1, "bayer_rggb8", 1, b"\x00")),
        ("8UC9 channels", _img(16, 16, "8UC9", 144, rgb[:144 * 16])),
        ("tiny valid 2x2", _img(2, 2, "rgb8", 6, rgb[:12])),
        ("tall 1 x 1e6 mono8", _img(1, 1_000_000, "mono8", 1, bytes(1_000_000))),
        ("wide 10000 x 100 mono8", _img(10000, 100, "mono8", 10000, bytes(1_000_000))),
        ("valid rgb8 stamped 0", _img(640, 480, "rgb8", 1920, rgb, rospy.Time(0))),
        ("valid rgb8 stamped far future", _img(640, 480, "rgb8", 1920, rgb, now + rospy.Duration(1e6))),
        ("valid rgb8 stamped far past", _img(640, 480, "rgb8", 1920, rgb, rospy.Time(1))),
        ("valid rgb8 in an unknown frame", _img(640, 480, "rgb8", 1920, rgb, frame="no_such_frame")),
    ]


def camera_info_cases(fz):
    out = []
    for label, K in (("zero K", [0.0] * 9), ("NaN K", [math.nan] * 9), ("inf fx", [math.inf, 0, 320, 0, 500, 240, 0, 0, 1])):
        m = CameraInfo(width=640, height=480, distortion_model="plumb_bob", D=[0.0] * 5, K=K)
        m.header.stamp = rospy.Time.now()
        out.append((label, m))
    out.append(("zero size", CameraInfo(width=0, height=0, K=[500, 0, 320, 0, 500, 240, 0, 0, 1])))
    out.append(("D of 3 values, unknown model", CameraInfo(width=640, height=480, distortion_model="x", D=[1, 2, 3],
                                                           K=[500, 0, 320, 0, 500, 240, 0, 0, 1])))
    return out


def joint_state_cases(fz, q_now):
    """With the arm's names only at the current stamp (robot_state_publisher, see the docstring)."""
    now = rospy.Time.now()
    names = ARM_JOINTS + FINGERS
    q = list(q_now) + [0.04, 0.04]

    def js(name, pos, vel=(), eff=(), stamp=now):
        m = JointState(name=list(name), position=list(pos), velocity=list(vel), effort=list(eff))
        m.header.stamp = stamp
        return m

    return [
        ("names 8, positions 6", js(names, q[:6])),
        ("names 8, positions 9", js(names, q + [0.0])),
        ("names 6, positions 0", js(ARM_JOINTS, [])),
        ("names 8, velocities 3", js(names, q, [0.0] * 3)),
        ("NaN positions", js(names, [math.nan] * 8)),
        ("inf positions", js(names, [math.inf] * 8)),
        ("1e308 positions", js(names, [1e308] * 8)),
        ("duplicate names", js(ARM_JOINTS + ARM_JOINTS, q[:6] + q[:6])),
        ("fingers only, NaN", js(FINGERS, [math.nan, math.nan])),
        ("no names, 6 positions", js([], q[:6])),
        ("1e5 unknown names", js([f"j{i}" for i in range(100_000)], [0.0] * 100_000)),
        ("unknown names, stamp far future", js(["no_such_joint"], [0.0], stamp=now + rospy.Duration(1e6))),
        ("unknown names, stamp 0", js(["no_such_joint"], [0.0], stamp=rospy.Time(0))),
    ]


def point_cases(fz):
    from geometry_msgs.msg import PointStamped

    def p(frame, x, y, z, stamp=None):
        m = PointStamped()
        m.header.frame_id, m.header.stamp = frame, stamp if stamp is not None else rospy.Time.now()
        m.point.x, m.point.y, m.point.z = x, y, z
        return m
    return [
        ("unknown frame", p("no_such_frame", 0.0, 0.5, 0.9)),
        ("empty frame", p("", 0.0, 0.5, 0.9)),
        ("frame with a leading slash", p("/world", 0.0, 0.5, 0.9)),
        ("NaN point", p("world", math.nan, math.nan, math.nan)),
        ("inf point", p("world", math.inf, -math.inf, 0.0)),
        ("1e308 point", p("base", 1e308, 1e308, 1e308)),
        ("valid frame, stamp far future", p("world", 0.0, 0.5, 0.9, rospy.Time.now() + rospy.Duration(1e6))),
        ("valid frame, stamp 0", p("world", -0.1, 0.6, 0.9, rospy.Time(0))),
    ]


def detections_cases(fz):
    now = rospy.Time.now()

    def d(u, v, w=640, h=480, stamp=now, frame="", width=None):
        m = LipDetections(image_width=w, image_height=h, u=list(u), v=list(v))
        n = len(m.u)
        m.width = list(width) if width is not None else [20.0] * n
        m.height, m.score = [20.0] * n, [0.9] * n
        m.header.stamp, m.header.frame_id = stamp, frame
        return m
    big = 100_000
    return [
        ("u 3, v 2", d([100, 200, 300], [100, 200])),
        ("u 0, v 5", d([], [1, 2, 3, 4, 5])),
        ("NaN u", d([math.nan, 320], [240, math.nan])),
        ("inf pixels", d([math.inf], [-math.inf])),
        ("1e308 pixels", d([1e308], [1e308])),
        ("pixels outside the image", d([-5000, 1e6, 700], [240, 240, -1])),
        ("1e5 detections in the image", d(fz.np.uniform(0, 640, big), fz.np.uniform(0, 480, big))),
        ("widths longer than u", d([100], [100], width=[1.0] * 1000)),
        ("zero image size", d([10], [10], w=0, h=0)),
        ("stamp 0", d([320], [240], stamp=rospy.Time(0))),
        ("stamp far past", d([320], [240], stamp=rospy.Time(1))),
        ("stamp far future", d([320], [240], stamp=now + rospy.Duration(1e6))),
        ("unknown frame", d([320], [240], frame="no_such_frame")),
        ("frame with a leading slash", d([320], [240], frame="/camera_optical_frame")),
    ]


def ground_truth_cases(fz):
    from ur5e_station_msgs.msg import BottleState, BottleStateArray

    def gt(stamp, bottles):
        m = BottleStateArray(bottles=bottles)
        m.header.stamp, m.header.frame_id = stamp, "world"
        return m

    def b(x, y, z):
        s = BottleState(id=1, name="fuzz", state=BottleState.ON_BELT)
        s.pose.position.x, s.pose.position.y, s.pose.position.z = x, y, z
        s.pose.orientation.w = 1.0
        return s
    now = rospy.Time.now()
    return [
        ("NaN bottle pose", gt(now, [b(math.nan, math.nan, math.nan)])),
        ("1e308 bottle pose", gt(now, [b(1e308, -1e308, 0.0)])),
        ("empty belt stamped far future", gt(now + rospy.Duration(1e6), [])),
        ("empty belt stamped far past", gt(rospy.Time(1), [])),
        ("1e4 bottles", gt(now, [b(0.0, 0.5, 0.8)] * 10_000)),
    ]


def cancel_cases(fz):
    now = rospy.Time.now()
    return [
        ("cancel all, stamped far future", GoalID(stamp=now + rospy.Duration(1e6), id="")),
        ("cancel all, stamped max", GoalID(stamp=rospy.Time(2 ** 32 - 1, 999_999_999), id="")),
        ("unknown id, stamped far future", GoalID(stamp=now + rospy.Duration(1e6), id="no_such_goal")),
        ("unknown id, stamp 0", GoalID(stamp=rospy.Time(0), id="no_such_goal")),
    ]


TOPIC_CASES = {"sensor_msgs/Image": image_cases, "sensor_msgs/CameraInfo": camera_info_cases,
               "geometry_msgs/PointStamped": point_cases, "ur5e_station_msgs/LipDetections": detections_cases,
               "ur5e_station_msgs/BottleStateArray": ground_truth_cases, "actionlib_msgs/GoalID": cancel_cases}


# ==================================================================== the test
class TestFuzz(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node(NAME.strip("/"))
        cls.seed = int(rospy.get_param("~seed", 7))
        cls.n_messages = int(rospy.get_param("~messages", 40))
        cls.rate = float(rospy.get_param("~rate", 25.0))
        cls.n_calls = int(rospy.get_param("~calls", 25))
        cls.n_goals = int(rospy.get_param("~goals", 16))
        cls.fz = Fuzzer(cls.seed)
        cls.master = rosgraph.Master(NAME)
        cls.t_start = time.time()
        cls.counts = {"topics": 0, "messages": 0, "services": 0, "calls": 0, "actions": 0, "goals": 0}
        cls.errors_answered = []
        # an exception escaping a node's callback or service handler: rospy logs it to /rosout
        # (straight from the nodes: rostest starts no rosout node, so there is no /rosout_agg)
        cls.escaped, cls.current, cls.n_logs = [], "start-up", 0
        rospy.Subscriber("/rosout", Log, cls._on_log, queue_size=1000)
        # the station is up when the controller has published its status (it starts last)
        cls.status = None
        cls.status_msgs = []
        rospy.Subscriber("controller/status", ControllerStatus, cls._on_status, queue_size=20)
        cls.sim_js = None
        cls.finger_js = None
        rospy.Subscriber("joint_states", JointState, cls._on_js, queue_size=5)
        # the real profile's fingers are not on joint_states (no Robotiq driver publishes them)
        rospy.Subscriber("sim/gripper_joint_states", JointState, lambda m: setattr(cls, "finger_js", m), queue_size=5)
        # the driver's latched state as the simulator last published it (the fuzz publishes others)
        cls.driver_state, cls.driver_pubs = {}, {}
        for topic, mtype in DRIVER_STATE_TOPICS:
            rospy.Subscriber(topic, mtype, cls._on_driver_state, callback_args=topic, queue_size=5)
            cls.driver_pubs[topic] = rospy.Publisher(topic, mtype, queue_size=1, latch=True)
        assert wait_for(lambda: cls.status is not None, 400), "the controller never published its status"
        rospy.wait_for_service("object_detect/get_poses", 120)
        assert wait_for(lambda: cls.sim_js is not None, 60), "no joint_states from the simulator"
        time.sleep(2.0)  # every node registered its topics
        cls.discover()
        cls.pids = {n: node_pid(cls.master, n) for n in cls.nodes}
        rospy.loginfo("fuzz: nodes %s", cls.pids)
        rospy.loginfo("fuzz: %d topics %s", len(cls.topics), sorted(cls.topics))
        rospy.loginfo("fuzz: %d services %s", len(cls.services), sorted(cls.services))
        rospy.loginfo("fuzz: %d actions %s", len(cls.actions), sorted(cls.actions))

    @classmethod
    def _on_log(cls, m):
        cls.n_logs += m.name != NAME
        if m.level >= Log.ERROR and m.name != NAME and any(k in m.msg for k in ESCAPED):
            cls.escaped.append(f"{m.name}: {m.msg.strip().splitlines()[0][:240]} ... "
                               f"{m.msg.strip().splitlines()[-1][:240]} (while fuzzing {cls.current})")

    def new_escapes(self, since):
        return [f"an exception escaped a callback of {e}" for e in self.escaped[since:]]

    @classmethod
    def _on_status(cls, m):
        if m._connection_header.get("callerid") == "/controller":
            cls.status = m
            cls.status_msgs.append((time.time(), m))

    def finger_gap(self):
        """The fingers' gap (m) from the simulator (the test may read it), None if unknown."""
        for m in (self.finger_js, self.sim_js):
            if m is not None and all(n in m.name for n in FINGERS):
                return sum(m.position[list(m.name).index(n)] for n in FINGERS)
        return None

    @classmethod
    def _on_driver_state(cls, m, topic):
        if m._connection_header.get("callerid") == "/ur5e_sim":
            cls.driver_state[topic] = m

    def restore_robot(self):
        """What an operator does after the fuzz: the robot's program running again, the slider at
        100 %, and the driver's latched state (which the fuzz overwrote) as the simulator has it.
        Returns the problems; none under driver:=legacy, which has none of these."""
        if not self.driver_state:
            return []
        problems = []
        try:
            rospy.ServiceProxy("sim/set_speed_slider", SetSpeedSliderFraction)(speed_slider_fraction=1.0)
        except rospy.ServiceException as e:
            problems.append(f"sim/set_speed_slider(1.0): {e}")
        ns = "ur_hardware_interface/"

        def running():
            s = self.driver_state
            return (getattr(s.get(ns + "safety_mode"), "mode", None) == SafetyMode.NORMAL and
                    getattr(s.get(ns + "robot_program_running"), "data", False))
        t0 = time.time()
        while not running() and time.time() - t0 < 60.0 and not rospy.is_shutdown():
            try:  # the robot refuses to unlock within 5 s of a protective stop: try again
                rospy.ServiceProxy(ns + "dashboard/unlock_protective_stop", Trigger)()
                rospy.ServiceProxy(ns + "dashboard/play", Trigger)()
            except rospy.ServiceException as e:
                problems.append(f"the dashboard after the fuzz: {e}")
                break
            wait_for(running, 2.0)
        if not running():
            problems.append(f"the robot's program is not running 60 s after unlock and play: {self.driver_state}")
        for topic, m in list(self.driver_state.items()):
            self.driver_pubs[topic].publish(m)
        return problems

    @classmethod
    def _on_js(cls, m):
        if m._connection_header.get("callerid") == "/ur5e_sim":
            cls.sim_js = m

    # ---------------------------------------------------------------- discovery
    @classmethod
    def discover(cls):
        pubs, subs, srvs = cls.master.getSystemState()
        types = dict(cls.master.getTopicTypes())
        others = lambda nodes: [n for n in nodes if n not in (NAME, "/rosout")]  # noqa: E731
        cls.nodes = sorted({n for _, ns in pubs + subs + srvs for n in others(ns)})
        cls.topics = {}
        for topic, nodes in subs:
            if topic in EXCLUDED_TOPICS or topic.startswith("/tf") or not others(nodes):
                continue
            cls.topics[topic] = (types[topic], others(nodes))
        cls.services = {}
        for srv, nodes in srvs:
            if srv.endswith(LOGGER_SERVICES) or not others(nodes):
                continue
            cls.services[srv] = (rosservice.get_service_type(srv), others(nodes))
        cls.actions = {}
        for topic, (t, nodes) in cls.topics.items():
            ns = topic[: -len("/goal")]
            if topic.endswith("/goal") and ns + "/cancel" in cls.topics and t.endswith("ActionGoal"):
                cls.actions[ns] = (t[: -len("Goal")], nodes)

    # ---------------------------------------------------------------- liveness
    def check_nodes(self, after):
        """Every node still registered with its pid; records what changed, naming the input."""
        problems = []
        for n, pid in sorted(self.pids.items()):
            try:
                now = node_pid(self.master, n)
            except Exception as e:
                if pid is not None:  # said once
                    problems.append(f"node {n} (pid {pid}) is gone after {after}: {e}")
                self.pids[n] = None
                continue
            if now != pid:
                problems.append(f"node {n} crashed and was respawned (pid {pid} -> {now}) after {after}"
                                if pid is not None else f"node {n} is back (pid {now}) after {after}")
            self.pids[n] = now
        return problems

    # ---------------------------------------------------------------- topics
    def messages_for(self, topic, type_name):
        cls = roslib.message.get_message_class(type_name)
        cases = []
        if type_name == "sensor_msgs/JointState":
            q = [self.sim_js.position[list(self.sim_js.name).index(n)] for n in ARM_JOINTS] if self.sim_js else [0.0] * 6
            cases = joint_state_cases(self.fz, q)
        elif type_name in TOPIC_CASES:
            cases = TOPIC_CASES[type_name](self.fz)
        out = [(f"targeted: {label}", m) for label, m in cases]
        while len(out) < self.n_messages:
            m = self.fz.message(cls)
            if type_name == "sensor_msgs/JointState":  # the arm's names never come from the generator
                m.name = [n for n in m.name if n not in ARM_JOINTS + FINGERS]
                if m.header.stamp.secs == 2 ** 32 - 1:  # robot_state_publisher aborts (see the docstring)
                    m.header.stamp = rospy.Time.from_sec(rospy.get_time() + 1e6)
            out.append((f"random #{len(out)}", m))
        return out[: max(self.n_messages, len(cases))]

    def test_1_topics(self):
        failures = []
        for topic in sorted(self.topics):
            type_name, nodes = self.topics[topic]
            cls = roslib.message.get_message_class(type_name)
            pub = rospy.Publisher(topic, cls, queue_size=200)
            wait_for(lambda p=pub, k=len(nodes): p.get_num_connections() >= k, 5.0)
            sent, last, n_esc = 0, [], len(self.escaped)
            type(self).current = f"topic {topic}"
            t0 = time.time()
            for i, (label, m) in enumerate(self.messages_for(topic, type_name)):
                try:
                    m.serialize(io.BytesIO())  # our generator's fault, not the station's: say so
                except Exception as e:
                    failures.append(f"fuzz generator made an unserializable {type_name} ({label}): {e}")
                    continue
                pub.publish(m)
                sent += 1
                last = (last + [f"{label}: {summarize(m, 200)}"])[-4:]
                time.sleep(max(0.0, t0 + (i + 1) / self.rate - time.time()))
            time.sleep(1.0)
            pub.unregister()
            self.counts["topics"] += 1
            self.counts["messages"] += sent
            problems = self.check_nodes(f"{sent} fuzzed {type_name} messages on {topic} (subscribers {nodes})")
            for p in problems + self.new_escapes(n_esc):
                failures.append(p + "; the last inputs were: " + " | ".join(last))
            rospy.loginfo("fuzz: %s: %d messages (%.1f s)", topic, sent, time.time() - t0)
        if failures:
            self.fail(f"{len(failures)} problems:\n" + "\n".join(failures))

    # ---------------------------------------------------------------- services
    def requests_for(self, srv, srv_cls):
        req_cls = srv_cls._request_class
        cases = []
        t = srv_cls._type
        if t == "ur5e_station_msgs/GetPoses":  # the detector need not refuse all of them: it must answer
            cases = [(label, req_cls(image=m), None) for label, m in image_cases(self.fz)]
        elif t == "ur5e_station_msgs/SpawnBottle":
            cases = spawn_cases(req_cls)
        elif t == "ur5e_station_msgs/SetBeltSpeed":
            cases = [(f"speed {v}", req_cls(speed=v), REFUSE) for v in (math.nan, math.inf, -math.inf, 1e308, 3.0, -2.5)]
        elif t == "ur5e_station_msgs/InjectFault":
            cases = fault_cases(req_cls)
        elif t == "ur5e_station_msgs/DeleteBottle":
            cases = [(f"id {i}", req_cls(id=i), REFUSE) for i in (0, 2 ** 32 - 1, 123456)]
        elif t == "ur5e_station_msgs/PickTrack":
            cases = [(f"track {i}", req_cls(track_id=i), REFUSE) for i in (0, 2 ** 32 - 1, 99999)]
        out = [(f"targeted: {label}", r, expect) for label, r, expect in cases]
        n = self.n_calls if req_cls.__slots__ else 3
        while len(out) < n:
            out.append((f"random #{len(out)}", self.fz.message(req_cls), None))
        return out

    def call(self, srv, srv_cls, req, timeout=60.0):
        out = {}

        def run():
            try:
                out["res"] = rospy.ServiceProxy(srv, srv_cls)(req)
            except Exception as e:  # rospy.ServiceException: the handler raised
                out["err"] = e
        th = threading.Thread(target=run, daemon=True)
        th.start()
        th.join(timeout)
        if th.is_alive():
            return "timeout", None
        return ("ok", out["res"]) if "res" in out else ("error", out["err"])

    def test_2_services(self):
        failures = []
        for srv in sorted(self.services):
            type_name, nodes = self.services[srv]
            srv_cls = roslib.message.get_service_class(type_name)
            calls, last, n_esc = 0, [], len(self.escaped)
            type(self).current = f"service {srv}"
            t0 = time.time()
            for label, req, expect in self.requests_for(srv, srv_cls):
                what = f"{label}: {summarize(req, 200)}"
                kind, res = self.call(srv, srv_cls, req)
                calls += 1
                last = (last + [what])[-4:]
                if kind == "timeout":
                    failures.append(f"service {srv} ({type_name}) gave no answer within 60 s to {what}")
                    break
                if kind == "error":
                    self.errors_answered.append(f"{srv}: {what} -> exception {res}")
                    rospy.logwarn("fuzz: %s raised for %s: %s", srv, what, res)
                elif hasattr(res, "success"):
                    rospy.loginfo("fuzz: %s: %s -> success %s: %s", srv, what[:120], res.success,
                                  getattr(res, "message", "")[:160])
                    if not res.success and not getattr(res, "message", "x"):
                        failures.append(f"service {srv} refused {what} without saying why (empty message)")
                    if expect == REFUSE and res.success:
                        failures.append(f"service {srv} accepted {what}: {getattr(res, 'message', '')}")
            self.counts["services"] += 1
            self.counts["calls"] += calls
            time.sleep(0.5)  # /rosout catches up
            for p in (self.check_nodes(f"{calls} fuzzed {type_name} requests to {srv} (offered by {nodes})")
                      + self.new_escapes(n_esc)):
                failures.append(p + "; the last requests were: " + " | ".join(last))
            rospy.loginfo("fuzz: %s: %d calls (%.1f s)", srv, calls, time.time() - t0)
        if failures:
            self.fail(f"{len(failures)} problems:\n" + "\n".join(failures))

    # ---------------------------------------------------------------- actions
    def goals_for(self, ns, action_type):
        action_cls = roslib.message.get_message_class(action_type)
        goal_cls = type(action_cls().action_goal.goal)
        if action_type == "ur5e_station_msgs/MovementAction":
            cases = movement_cases()
        elif action_type == "control_msgs/FollowJointTrajectoryAction":
            cases = trajectory_cases(goal_cls, [self.sim_js.position[list(self.sim_js.name).index(n)] for n in ARM_JOINTS])
        elif action_type == "control_msgs/GripperCommandAction":
            cases = gripper_cases(goal_cls, real=rospy.get_param("/ur5e_sim/driver", "real") == "real")
        else:
            cases = []
        out = [(f"targeted: {label}", g, expect) for label, g, expect in cases]
        real_gripper = action_type == "control_msgs/GripperCommandAction" and \
            rospy.get_param("/ur5e_sim/driver", "real") == "real"
        while len(out) < max(self.n_goals, len(cases)):
            # random numbers are out of the real gripper's bounds: it takes them and never runs them
            out.append((f"random #{len(out)}", self.fz.message(goal_cls), HANG if real_gripper else None))
        return action_cls, out

    def test_3_actions(self):
        failures = []
        # manual mode and idle first: a controller pick would preempt (and so hide) a goal that hangs
        # the robot running again (the fuzz stopped it through the dashboard and the faults); a
        # controller stopped by the fuzzed controller/stop stays stopped: nothing moves either way
        failures += self.restore_robot()
        rospy.ServiceProxy("controller/auto", SetBool)(data=False)
        if not wait_for(lambda: self.status.mode == "manual" and self.status.state in QUIET, 180.0, 0.5):
            failures.append(f"the controller is not idle or stopped in manual mode 180 s after the service fuzz: "
                            f"{self.status}")
        for ns in sorted(self.actions):
            action_type, nodes = self.actions[ns]
            action_cls, goals = self.goals_for(ns, action_type)
            client = SimpleActionClient(ns, action_cls)
            if not client.wait_for_server(rospy.Duration(30)):
                failures.append(f"action {ns}: no server")
                continue
            # wait_for_server does not wait for the result topic: a result sent before it connects is lost
            wait_for(lambda c=client: c.action_client.result_sub.get_num_connections() > 0, 10.0)
            time.sleep(0.5)
            sent, last, n_esc = 0, [], len(self.escaped)
            type(self).current = f"action {ns}"
            t0 = time.time()
            for label, goal, expect in goals:
                what = f"{label}: {summarize(goal, 240)}"
                last = (last + [what])[-4:]
                sent += 1
                problem = self.run_goal(client, ns, goal, what, expect)
                if problem:
                    failures.append(problem)
            self.counts["actions"] += 1
            self.counts["goals"] += sent
            time.sleep(0.5)
            for p in self.check_nodes(f"{sent} fuzzed goals to the action {ns} (served by {nodes})") + self.new_escapes(n_esc):
                failures.append(p + "; the last goals were: " + " | ".join(last))
            rospy.loginfo("fuzz: action %s: %d goals (%.1f s)", ns, sent, time.time() - t0)
        if failures:
            self.fail(f"{len(failures)} problems:\n" + "\n".join(failures))

    def run_goal(self, client, ns, goal, what, expect=None, timeout=60.0):
        """Send a goal and wait for its end: a refusal must say why; an accepted goal must end;
        nobody but this test cancels it. HANG: the server takes it and runs nothing (the fingers
        stay) until the cancel, which ends it."""
        if expect == HANG:
            gap0 = self.finger_gap()
            client.send_goal(goal)
            if wait_for(lambda: client.simple_state == actionlib.SimpleGoalState.DONE, 3.0, 0.02):
                st = client.get_state()
                if st != GoalStatus.SUCCEEDED:  # a valid random goal may succeed; an invalid one never ends
                    return f"action {ns}: goal {what} ended {GoalStatus.to_string(st)}: the driver takes such goals"
                return None
            moved = abs(self.finger_gap() - gap0) if gap0 is not None and self.finger_gap() is not None else 0.0
            client.cancel_goal()
            if not wait_for(lambda: client.simple_state == actionlib.SimpleGoalState.DONE, 20.0, 0.05):
                return f"action {ns}: goal {what} did not end 20 s after its cancel"
            if moved > 0.002 and not (math.isfinite(goal.command.position) and -0.017 <= goal.command.position <= 0.085
                                      and 30.0 <= goal.command.max_effort <= 100.0):
                return f"action {ns}: goal {what} out of the bounds moved the fingers by {1000 * moved:.1f} mm"
            return None
        client.send_goal(goal)
        done = wait_for(lambda: client.simple_state == actionlib.SimpleGoalState.DONE, timeout, 0.02)
        if not done:
            client.cancel_goal()
            wait_for(lambda: client.simple_state == actionlib.SimpleGoalState.DONE, 20.0, 0.05)
            return (f"action {ns}: goal {what} was {GoalStatus.to_string(client.get_state())} and had not ended "
                    f"{timeout:.0f} s after it was sent" +
                    ("" if client.simple_state == actionlib.SimpleGoalState.DONE else "; nor 20 s after a cancel"))
        st, text, res = client.get_state(), client.get_goal_status_text(), client.get_result()
        reason = text or getattr(res, "reason", "") or getattr(res, "error_string", "")
        if st in (GoalStatus.REJECTED, GoalStatus.ABORTED) and not reason:
            return f"action {ns}: goal {what} ended {GoalStatus.to_string(st)} without a reason"
        if st == GoalStatus.LOST:
            return f"action {ns}: goal {what} was lost (no status from the server)"
        if st in (GoalStatus.RECALLED, GoalStatus.PREEMPTED):
            return f"action {ns}: goal {what} was cancelled by the server though nobody asked: {reason}"
        if expect == REFUSE and st not in (GoalStatus.REJECTED, GoalStatus.ABORTED):
            return f"action {ns}: goal {what} was not refused: it ended {GoalStatus.to_string(st)} ({reason})"
        if expect == SUCCEED and st != GoalStatus.SUCCEEDED:
            return f"action {ns}: the valid goal {what} ended {GoalStatus.to_string(st)}: {reason}"
        rospy.loginfo("fuzz: %s: %s -> %s (%s)", ns, what[:120], GoalStatus.to_string(st), reason[:120])
        return None

    # ---------------------------------------------------------------- the station afterwards
    def test_4_station_still_works(self):
        failures = []
        dur = time.time() - self.t_start
        rospy.loginfo("fuzz: %s, %.0f s of fuzzing; %d service calls answered with an exception; %d log messages "
                      "of the nodes read, %d escaped exceptions", self.counts, dur, len(self.errors_answered),
                      self.n_logs, len(self.escaped))
        for e in self.errors_answered:
            rospy.logwarn("fuzz: answered by an exception (the node stayed up): %s", e)
        failures += self.check_nodes("the whole fuzz")
        failures += self.restore_robot()
        type(self).current, n_esc = "nothing (the checks after the fuzz)", len(self.escaped)
        # /clock advances
        t0 = rospy.get_time()
        time.sleep(3.0)
        if not rospy.get_time() > t0:
            failures.append(f"/clock stopped at {t0:.3f} s")
        # the simulator still publishes joint_states and camera images
        got = {"js": 0, "img": 0}
        frames = []

        def on_js(m):
            if m._connection_header.get("callerid") == "/ur5e_sim" and len(m.name) == len(m.position) >= 6:
                got["js"] += 1

        def on_img(m):
            if m._connection_header.get("callerid") == "/ur5e_sim" and m.width and m.height:
                got["img"] += 1
                frames.append(m)
        s1 = rospy.Subscriber("joint_states", JointState, on_js, queue_size=50)
        s2 = rospy.Subscriber("ur5e/camera/image_raw", Image, on_img, queue_size=2, buff_size=2 ** 24)
        wait_for(lambda: got["js"] >= 10 and got["img"] >= 3, 30.0)
        s1.unregister()
        s2.unregister()
        if got["js"] < 10:
            failures.append(f"the simulator published {got['js']} joint_states in 30 s after the fuzz")
        if got["img"] < 3:
            failures.append(f"the simulator published {got['img']} camera images in 30 s after the fuzz")
        # the belt back to slow; the controller answers and publishes its status; let it finish
        try:
            rospy.ServiceProxy("sim/set_belt_speed", SetBeltSpeed)(speed=float(rospy.get_param("~belt_speed", 0.05)))
        except rospy.ServiceException as e:
            failures.append(f"sim/set_belt_speed after the fuzz: {e}")
        n0 = len(self.status_msgs)
        try:
            r = rospy.ServiceProxy("controller/auto", SetBool)(data=False)
            if not r.success:
                failures.append(f"controller/auto refused manual mode after the fuzz: {r.message}")
        except rospy.ServiceException as e:
            failures.append(f"controller/auto after the fuzz: {e}")
        if not wait_for(lambda: len(self.status_msgs) > n0 and self.status.mode == "manual", 20.0):
            failures.append("the controller published no status after controller/auto (false) following the fuzz")
        if not wait_for(lambda: self.status.state in QUIET, 180.0, 0.5):
            failures.append(f"the controller is not idle or stopped 180 s after the fuzz: {self.status}")
        # the movement server executes a valid goal: the place point, pick=false
        with open(default_paths()["motion"]) as f:
            place = yaml.safe_load(f)["place"]
        client = SimpleActionClient("movement", MovementAction)
        client.wait_for_server(rospy.Duration(30))
        goal = MovementGoal(frame_id=place["frame_id"], x=place["xyz"][0], y=place["xyz"][1], z=place["xyz"][2],
                            pick=False, max_duration=20.0)
        client.send_goal(goal)
        if not client.wait_for_result(rospy.Duration(180)):
            failures.append(f"movement: the valid place goal {summarize(goal)} did not finish in 180 s after the fuzz")
        elif client.get_state() != GoalStatus.SUCCEEDED:
            failures.append(f"movement: the valid place goal {summarize(goal)} ended "
                            f"{GoalStatus.to_string(client.get_state())}: {client.get_goal_status_text()} "
                            f"{getattr(client.get_result(), 'reason', '')}")
        # the detector answers with a real camera frame
        if frames:
            try:
                r = rospy.ServiceProxy("object_detect/get_poses", GetPoses)(image=frames[-1])
                if not r.success:
                    failures.append(f"object_detect/get_poses refused a camera frame after the fuzz: {r.message}")
            except rospy.ServiceException as e:
                failures.append(f"object_detect/get_poses after the fuzz: {e}")
        # the controller tracks again with the arm home
        tracks = []
        s3 = rospy.Subscriber("controller/tracks", TrackedBottleArray, tracks.append, queue_size=5)
        if not wait_for(lambda: len(tracks) >= 3, 60.0):
            failures.append("the controller published no tracks within 60 s of the arm being home after the fuzz")
        s3.unregister()
        failures += self.check_nodes("the checks after the fuzz") + self.new_escapes(n_esc)
        rospy.loginfo("fuzz: done in %.0f s wall", time.time() - self.t_start)
        if failures:
            self.fail(f"{len(failures)} problems:\n" + "\n".join(failures))


# ==================================================================== requests and goals
# targeted cases are (label, request or goal, expectation): REFUSE (success false / the goal
# REJECTED or ABORTED, with a reason), SUCCEED (a valid one: it must work), None (it must answer)
def spawn_cases(req_cls):
    from geometry_msgs.msg import Point, Pose, Quaternion
    from std_msgs.msg import ColorRGBA
    urdf = bottle_urdf(BottleSpec())
    ok_pose = Pose(Point(0.0, 0.55, 0.80), Quaternion(0, 0, 0, 1))

    def r(**kw):
        base = dict(name="", model_xml=urdf, pose=ok_pose, color=ColorRGBA(0, 0, 0, 0), lip_diameter=0.02, height=0.15)
        base.update(kw)
        return req_cls(**base)
    far = Pose(Point(5.0, 5.0, 0.1), Quaternion(0, 0, 0, 1))  # off the belt, out of the way
    return [
        ("empty model", r(model_xml=""), REFUSE),
        ("model not XML", r(model_xml="<robot name='x'><link"), REFUSE),
        ("URDF without lip_top", r(model_xml="<robot name='x'><link name='a'/></robot>"), REFUSE),
        ("1e6-char model", r(model_xml="<" * 1_000_000), REFUSE),
        ("NaN position", r(pose=Pose(Point(math.nan, 0, 0), Quaternion(0, 0, 0, 1))), REFUSE),
        ("1e308 position", r(pose=Pose(Point(1e308, 1e308, 1e308), Quaternion(0, 0, 0, 1))), REFUSE),
        ("position 1e5 m away", r(pose=Pose(Point(1e5, 0, 0), Quaternion(0, 0, 0, 1))), REFUSE),
        ("zero quaternion", r(pose=Pose(Point(0, 0.55, 0.8), Quaternion(0, 0, 0, 0))), REFUSE),
        ("NaN colour", r(color=ColorRGBA(math.nan, math.nan, math.nan, 1.0), pose=far), REFUSE),
        ("NaN lip diameter", r(lip_diameter=math.nan, pose=far), REFUSE),
        ("negative height", r(height=-1.0, pose=far), REFUSE),
        ("match belt velocity from a far past stamp", r(match_belt_velocity=True, stamp=rospy.Time(1), pose=far), None),
        ("match belt velocity from a far future stamp", r(match_belt_velocity=True, stamp=rospy.Time(2 ** 32 - 1),
                                                          pose=far), None),
        ("a huge name", r(name="b" * 100_000, pose=far), None),
    ]


def fault_cases(req_cls):
    def r(kind, start=0.0, duration=1.0, params=""):
        return req_cls(kind=kind, start=start, duration=duration, params_yaml=params)
    return [(label, req, REFUSE) for label, req in (
        ("unknown kind", r("no_such_fault")),
        ("runner's kind", r("kill_detector")),
        ("NaN start", r("camera_dropout", math.nan)),
        ("inf duration", r("camera_dropout", 0.0, math.inf)),
        ("negative duration", r("gripper_slow", 0.0, -1.0, "{factor: 2.0}")),
        ("params not yaml", r("gripper_slow", 0.0, 1.0, "{factor: [")),
        ("params a list", r("gripper_slow", 0.0, 1.0, "[1, 2]")),
        ("NaN factor", r("gripper_slow", 0.0, 1.0, "{factor: .nan}")),
        ("negative factor", r("gripper_slow", 0.0, 1.0, "{factor: -1}")),
        ("lighting with text", r("lighting", 0.0, 1.0, "{ambient: lots}")),
        ("latency 1e308", r("camera_latency", 0.0, 1.0, "{latency: 1.0e+308}")),
        ("nudge 1e308 m", r("nudge", 0.0, 0.5, "{x: 0.0, dy: 1.0e+308}")),
        ("belt speed NaN", r("belt_speed", 0.0, 1.0, "{speed: .nan}")),
        ("unknown parameter", r("camera_dropout", 0.0, 1.0, "{loudness: 3}")),
        ("yaml tag", r("camera_dropout", 0.0, 1.0, "!!python/object/apply:os.system ['true']")),
    )]


def movement_cases():
    now = rospy.get_time()
    place = (0.55, 0.0, 1.05)

    def g(**kw):
        base = dict(frame_id="world", x=place[0], y=place[1], z=place[2], pick=False, max_duration=10.0)
        base.update(kw)
        return MovementGoal(**base)
    return [(label, goal, REFUSE) for label, goal in (
        ("empty frame", g(frame_id="")),
        ("unknown frame", g(frame_id="no_such_frame")),
        ("frame with a leading slash", g(frame_id="/world")),
        ("NaN x", g(x=math.nan)),
        ("inf y", g(y=math.inf)),
        ("1e308 z", g(z=1e308)),
        ("1e300 in the base frame", g(frame_id="base", x=1e300, y=1e300, z=1e300)),
        ("out of reach", g(x=5.0)),
        ("max_duration 0", g(max_duration=0.0)),
        ("max_duration NaN", g(max_duration=math.nan)),
        ("max_duration too short", g(max_duration=1e-3)),
        ("unknown strategy", g(pick=True, strategy="garbage")),
        ("follow without velocity", g(pick=True, strategy="follow", point_time=now + 5.0)),
        ("follow with point_time NaN", g(pick=True, strategy="follow", vx=0.1, point_time=math.nan)),
        ("follow with point_time far future", g(pick=True, strategy="follow", vx=0.1, point_time=1e308)),
        ("pick with close_gripper_time in the past", g(pick=True, close_gripper_time=1.0)),
        ("pick with close_gripper_time far future", g(pick=True, close_gripper_time=now + 1e6)),
        ("pick with close_gripper_time 1e308", g(pick=True, close_gripper_time=1e308)),
        ("pick with max_duration 1e308", g(pick=True, close_gripper_time=1e308, max_duration=1e308)),
    )]


def trajectory_cases(goal_cls, q):
    from control_msgs.msg import JointTolerance
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    def pt(pos, t, vel=()):
        return JointTrajectoryPoint(positions=list(pos), velocities=list(vel), time_from_start=rospy.Duration.from_sec(t))

    def g(points, names=ARM_JOINTS, stamp=rospy.Time(0), **kw):
        tr = JointTrajectory(joint_names=list(names), points=points)
        tr.header.stamp = stamp
        return goal_cls(trajectory=tr, **kw)
    now = rospy.Time.now()
    return [
        ("no points", g([]), REFUSE),
        ("NaN positions", g([pt([math.nan] * 6, 1.0)]), REFUSE),
        ("5 positions", g([pt(q[:5], 1.0)]), REFUSE),
        ("unknown joints", g([pt(q, 1.0)], names=["a", "b", "c", "d", "e", "f"]), REFUSE),
        ("duplicate joints", g([pt(q, 1.0)], names=ARM_JOINTS[:5] + ARM_JOINTS[:1]), REFUSE),
        ("times not increasing", g([pt(q, 2.0), pt(q, 1.0)]), REFUSE),
        ("negative time", g([pt(q, -1.0)]), REFUSE),
        ("outside the joint limits", g([pt([100.0] * 6, 1.0)]), REFUSE),
        ("1e308 velocities", g([pt(q, 1.0, [1e308] * 6)]), REFUSE),
        ("too fast", g([pt([x + 1.0 for x in q], 1e-3)]), REFUSE),
        ("stamped far in the past", g([pt(q, 1.0)], stamp=rospy.Time(1)), REFUSE),
        ("stamped far in the future", g([pt(q, 1.0)], stamp=now + rospy.Duration(1e6)), REFUSE),
        ("lasting 1e6 s", g([pt(q, 1e6)]), REFUSE),
        ("NaN and negative tolerances, the arm held",
         g([pt(q, 0.5)], goal_tolerance=[JointTolerance(name=n, position=math.nan) for n in ARM_JOINTS],
           path_tolerance=[JointTolerance(name=n, position=-1.0) for n in ARM_JOINTS]), SUCCEED),
        ("negative goal_time_tolerance, the arm held", g([pt(q, 0.5)], goal_time_tolerance=rospy.Duration(-100)),
         SUCCEED),
        ("2000 points, the arm held", g([pt(q, 0.001 * (i + 1)) for i in range(2000)]), SUCCEED),
    ]


def gripper_cases(goal_cls, real: bool = True):
    """The legacy profile refuses bad goals; robotiq_2f_gripper_action_server (real) takes them
    and never runs them."""
    from control_msgs.msg import GripperCommand

    def g(p, e):
        return goal_cls(command=GripperCommand(position=p, max_effort=e))
    if real:
        hang = ((math.nan, 50.0), (math.inf, 50.0), (-1.0, 50.0), (1.0, 50.0), (1e308, 50.0), (0.04, math.nan),
                (0.04, -1.0), (0.04, 1e308), (0.085, 0.0))
        ok = ((0.04, 50.0), (0.085, 30.0))
        return ([(f"position {p}, effort {e}", g(p, e), HANG) for p, e in hang]
                + [(f"position {p}, effort {e}", g(p, e), SUCCEED) for p, e in ok])
    bad = ((math.nan, 10.0), (math.inf, 10.0), (-1.0, 10.0), (1.0, 10.0), (1e308, 10.0), (0.04, math.nan))
    ok = ((0.04, -1.0), (0.04, 1e308), (0.085, 0.0))
    return ([(f"position {p}, effort {e}", g(p, e), REFUSE) for p, e in bad]
            + [(f"position {p}, effort {e}", g(p, e), SUCCEED) for p, e in ok])


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_fuzz", TestFuzz)
