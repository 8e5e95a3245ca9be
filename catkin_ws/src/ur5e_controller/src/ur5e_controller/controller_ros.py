"""The controller node (the original's ur5e_controller_node): camera-only picking.

Per camera frame (the detector's stream object_detect/detections, with the image's stamp):
the camera's calibrated model (camera_info) and its pose at the stamp (TF, the calibrated optical
frame) -> the lips on the lip plane in the robot's base frame -> tracks -> the belt's velocity ->
predictions; published: ~tracks, ~belt_velocity, ~annotated_image (detections, IDs, the target's
predicted pick point), ~markers (rviz), ~status.

Choosing: ~pick_track (service, by track ID; the panel uses it), rviz's "Publish Point"
(clicked_point: the nearest track within 6 cm), or ~auto (std_srvs/SetBool; parameter mode:
auto|manual): random reachable bottles, one after another. One bottle at a time: predict for the
horizon from the planner's estimate, send the pick (movement action) with a contact-centred
close_gripper_time (strategy wait, the original's) or the lip's predicted position and velocity at
the follow plan's grasp time (strategy follow), then the place. Every attempt goes to ~pick_events.

Observation pose: motion.yaml's home_joints, or the parameter ~home_joints (6 joint positions,
yaml; give the movement server the same); at start the arm is sent there if it is elsewhere.

Reads no ground truth: it subscribes to the detector, the camera's camera_info, joint_states,
TF, clicked_point and the movement action only. Input that cannot be right is dropped with a
throttled warning: detections whose u and v differ in length, more than ~max_detections (200),
of another image size, stamped 0 or ahead of the clock, or outside the image; joint_states with
NaN or mismatched lengths; points in unknown frames.
"""
from __future__ import annotations

import dataclasses
import math
import os
import threading
import time
from collections import OrderedDict
from typing import Optional

import actionlib
import cv2
import numpy as np
import rospy
import tf2_ros
from cv_bridge import CvBridge, CvBridgeError
from geometry_msgs.msg import Point, PointStamped, Vector3
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import ColorRGBA
from std_srvs.srv import SetBool, SetBoolResponse, Trigger
from ur5e_station_msgs.msg import (
    BeltVelocity,
    ControllerStatus,
    LipDetections,
    MovementAction,
    MovementGoal,
    PickEvent,
    TrackedBottle,
    TrackedBottleArray,
)
from ur5e_station_msgs.srv import PickTrack, PickTrackResponse
from visualization_msgs.msg import Marker, MarkerArray

from ur5e_motion.config import MotionConfig, PlanningLimits, default_paths
from ur5e_motion.follow import FollowConfig
from ur5e_motion.kinematics import JOINT_NAMES, UR5eKinematics
from ur5e_motion.observation import parse_home_joints
from ur5e_motion.planner import MotionPlanner
from ur5e_motion.ros import conversions as cv
from ur5e_motion.ros.action_client import SimpleActionClient

from .controller import FollowCorrection, NoGoal, Perception, PickPlanner, at_pose, auto_goal
from .picklog import PickLog
from .tracking import CameraModel
from .tracking import config as tcfg


class ControllerNode:
    def __init__(self):
        g = lambda n, d: rospy.get_param("~" + n, d)  # noqa: E731
        self.frame = g("tracking_frame", "base")
        self.world = g("world_frame", "world")
        self.mode = g("mode", "manual")
        self.rng = np.random.default_rng(int(g("seed", 0)))
        paths = default_paths()
        self.mcfg = MotionConfig.from_yaml(paths["motion"], paths["gripper"])
        self.tf = tf2_ros.Buffer(rospy.Duration(30))
        self._tfl = tf2_ros.TransformListener(self.tf)
        T_world_base = cv.transform_matrix(self.tf.lookup_transform(self.world, self.frame, rospy.Time(0),
                                                                    rospy.Duration(30)))
        kin = UR5eKinematics.from_yaml(paths["kinematics"], tool=self.mcfg.tool_transform())
        limits = PlanningLimits.from_yaml(paths["planning_limits"], paths["hardware_limits"])
        # another observation pose (the movement server gets the same): frames are used only there
        home = parse_home_joints(g("home_joints", ""), limits)
        if home is not None:
            self.mcfg = dataclasses.replace(self.mcfg, home_joints=home)
        self.planner = MotionPlanner(kin, limits, self.mcfg, T_world_base, checker=None)  # estimates only
        self.info = rospy.wait_for_message("ur5e/camera/camera_info", CameraInfo, timeout=60)
        self.camera_frame = self.info.header.frame_id
        camera = CameraModel.from_camera_info(self.info.width, self.info.height, self.info.K, self.info.D)
        self.tcfg = tcfg.load(g("tracking_config", "") or None)  # tracking.yaml (it has nulls: no rosparam)
        self.perception = Perception(camera, self.tcfg, self.frame)
        # the camera's pose at the observation pose (home), where frames are used
        kin_tool0 = UR5eKinematics.from_yaml(paths["kinematics"])
        T_tool0_cam = cv.transform_matrix(self.tf.lookup_transform(g("flange_frame", "tool0"), self.camera_frame,
                                                                   rospy.Time(0), rospy.Duration(30)))
        self.T_home_cam = kin_tool0.fk(self.mcfg.home_joints) @ T_tool0_cam
        wait_ms = rospy.Duration(60)
        self.move = SimpleActionClient(g("movement_action", "movement"), MovementAction)
        if not self.move.wait_for_server(wait_ms):
            raise RuntimeError("no movement action server")
        home_srv = g("go_home_service", "movement/go_home")
        rospy.wait_for_service(home_srv, 60)
        self._go_home = rospy.ServiceProxy(home_srv, Trigger)
        self._closing_param = g("closing_time_param", "/movement/gripper_closing_time")
        closing = rospy.get_param(self._closing_param, None)
        if closing is None:
            raise RuntimeError("the movement server has not published the gripper's measured closing time")
        self.strategy = g("strategy", "wait")
        if self.strategy not in ("wait", "follow"):
            raise RuntimeError(f"~strategy must be wait or follow, got {self.strategy!r}")
        self.picker = PickPlanner(self.planner, float(closing), float(g("stroke", 0.085)), float(g("lip_diameter", 0.020)),
                                  margin=float(g("horizon_margin", 0.35)), fixed_horizon=float(g("horizon", 0.0)),
                                  strategy=self.strategy, follow_cfg=FollowConfig.from_yaml(paths["motion"]))
        self.place = (self.mcfg.place_frame, self.mcfg.place_xyz)
        self.finger_joints = list(g("finger_joints", ["left_finger_joint", "right_finger_joint"]))
        # auto mode picks a bottle only once the camera has seen it again since the last pick
        self.min_fresh_hits = int(g("min_fresh_hits", 3))
        # a follow corrected in flight from the frames taken while the arm moves to the bottle
        self.follow_correction = bool(g("follow_correction", False))
        self._correction: Optional[FollowCorrection] = None
        self._correction_goal: Optional[MovementGoal] = None
        self.max_detections = int(g("max_detections", 200))  # lips in one frame; more is not a camera frame
        self.bridge = CvBridge()
        self._lock = threading.RLock()  # re-entrant: helpers such as joints() lock too
        self._images: "OrderedDict[float, Image]" = OrderedDict()
        self._js: Optional[JointState] = None
        self._request: Optional[int] = None
        self._busy = False
        self._done = set()
        self.state, self.target, self.progress, self.message = "idle", 0, 0, ""
        self.attempts = self.successes = 0
        self._target_goal = None
        self._refused = {}               # track id -> why auto mode could not make its goal
        self._busy_spans = []            # [start, end] sim times the arm was picking (end None: now)
        self._needs_home = False         # a go home failed: the worker tries again
        # every attempt and every bottle that passed, on disk as it happens (survives a crash)
        self.log = PickLog(os.path.expanduser(g("pick_log", "~/.ros/ur5e_station/pick_log.csv")))
        self._log("start", rospy.get_time(), reason=f"controller started ({self.mode} mode, strategy {self.strategy})")
        self.pub_tracks = rospy.Publisher("~tracks", TrackedBottleArray, queue_size=5)
        self.pub_belt = rospy.Publisher("~belt_velocity", BeltVelocity, queue_size=5)
        self.pub_img = rospy.Publisher("~annotated_image", Image, queue_size=2)
        self.pub_markers = rospy.Publisher("~markers", MarkerArray, queue_size=2)
        self.pub_status = rospy.Publisher("~status", ControllerStatus, queue_size=5, latch=True)
        self.pub_follow_update = rospy.Publisher(g("follow_update_topic", "movement/follow_update"), MovementGoal,
                                                 queue_size=2)
        self.pub_events = rospy.Publisher("~pick_events", PickEvent, queue_size=50)
        rospy.Subscriber("joint_states", JointState, self._on_js, queue_size=2)
        rospy.Subscriber("ur5e/camera/image_raw", Image, self._on_image, queue_size=2, buff_size=2 ** 24)
        rospy.Subscriber(g("detections_topic", "object_detect/detections"), LipDetections, self._on_detections,
                         queue_size=2)
        rospy.Subscriber("clicked_point", PointStamped, self._on_click, queue_size=2)
        rospy.Service("~pick_track", PickTrack, self._srv_pick)
        rospy.Service("~auto", SetBool, self._srv_auto)
        threading.Thread(target=self._worker, daemon=True, name="picker").start()
        self._publish_status()
        rospy.loginfo("controller: %s mode, strategy %s, tracking in %s, camera frame %s, gripper closing time %.3f s",
                      self.mode, self.strategy, self.frame, self.camera_frame, closing)

    # ================================================================ inputs
    def _on_js(self, m):
        if len(m.name) != len(m.position) or not all(map(math.isfinite, m.position)):
            rospy.logwarn_throttle(5, "controller: ignored joint_states with %d names and %d positions (not finite or "
                                   "not one each)", len(m.name), len(m.position))
            return
        with self._lock:
            self._js = m

    def joints(self):
        with self._lock:
            m = self._js
        return cv.joint_positions(m, JOINT_NAMES) if m is not None else self.mcfg.home_joints

    def finger_gap(self) -> Optional[float]:
        """The gripper's gap (m) from joint_states, None if it is not there."""
        with self._lock:
            m = self._js
        return cv.finger_gap(m, self.finger_joints)

    def holding(self) -> bool:
        """Does the gripper hold something (fingers at rest on a bottle's lip: between closed and
        the widest lip, grasp.hold_min_gap .. grasp.hold_max_gap)?"""
        with self._lock:
            m = self._js
        return cv.holds_something(m, self.finger_joints, self.mcfg.hold_min_gap, self.mcfg.hold_max_gap)

    def _on_image(self, m):
        with self._lock:
            self._images[m.header.stamp.to_sec()] = m
            while len(self._images) > 8:
                self._images.popitem(last=False)

    def _on_detections(self, d: LipDetections):
        t0 = time.perf_counter()
        stamp = d.header.stamp.to_sec()
        why = self._bad_detections(d, stamp)
        if why:
            rospy.logwarn_throttle(5, "controller: ignored a detections message: %s", why)
            return
        try:
            T = cv.transform_matrix(self.tf.lookup_transform(self.frame, d.header.frame_id or self.camera_frame,
                                                             d.header.stamp, rospy.Duration(0.2)))
        except (tf2_ros.TransformException, ValueError) as e:  # ValueError: a NUL in the frame id
            rospy.logwarn_throttle(5, "controller: no camera pose at a frame's stamp (%s)", e)
            return
        pixels = np.stack([np.asarray(d.u, float), np.asarray(d.v, float)], 1) if len(d.u) else np.zeros((0, 2))
        inside = np.all(np.isfinite(pixels), axis=1) & (pixels[:, 0] > -1) & (pixels[:, 1] > -1) & \
            (pixels[:, 0] < self.info.width) & (pixels[:, 1] < self.info.height)
        if not np.all(inside):
            rospy.logwarn_throttle(5, "controller: dropped %d detections outside the %dx%d image", int((~inside).sum()),
                                   self.info.width, self.info.height)
            pixels = pixels[inside]
        if not at_pose(T, self.T_home_cam):
            self.perception.skipped_off_pose += 1
            self._correct_follow(stamp, pixels, T)  # moving towards a followed bottle: it may still be in view
            return  # the camera looks elsewhere while the arm picks
        with self._lock:
            changes = self.perception.belt_changes
            tracks = self.perception.update(stamp, pixels, T)
            gone = [t for t in self.perception.gone if t.id not in self._done]
            if self.perception.belt_changes > changes:
                rospy.logwarn("controller: the belt's motion changed while the camera was away (now %.3f m/s from "
                              "%.1f s of fresh tracks): picking waits until the estimate settles",
                              self.perception.belt.speed, self.perception.belt.span)
        for t in gone:
            self._log("passed", stamp, track_id=t.id, reason=self._why_passed(t), frame=self.frame,
                      pred_x=float(t.position[0]), pred_y=float(t.position[1]), pred_z=float(t.position[2]),
                      predicted_time=float(t.last_seen))
        latency = d.latency + (time.perf_counter() - t0)
        self._publish_tracks(d, T, tracks, latency)

    def _correct_follow(self, stamp: float, pixels: np.ndarray, T_base_cam: np.ndarray):
        """A follow pick in flight: the frame's lips against where the goal puts the target; a
        correction due goes to the movement server (movement/follow_update) once."""
        c, msg = self._correction, self._correction_goal
        if c is None or c.done or not len(pixels):
            return
        rec = self.perception.camera.reconstruct(pixels, T_base_cam, self.perception.lip_z)
        lip = c.observe(stamp, rec.valid_points())
        if lip is None:
            return
        up = MovementGoal(frame_id=msg.frame_id, x=float(lip[0]), y=float(lip[1]), z=float(lip[2]), pick=True,
                          max_duration=msg.max_duration, strategy="follow", vx=msg.vx, vy=msg.vy, vz=msg.vz,
                          point_time=msg.point_time)
        self.pub_follow_update.publish(up)
        why = f"corrected from the wrist camera by ({1000 * c.correction[0]:.1f}, {1000 * c.correction[1]:.1f}) mm"
        rospy.loginfo("controller: follow of bottle %d %s", c.goal.track_id, why)
        self._event("correction", dataclasses.replace(c.goal, lip=np.asarray(lip, float)), reason=why)

    def _bad_detections(self, d: LipDetections, stamp: float) -> str:
        """Why a detections message cannot be a frame of this camera ('' if it can)."""
        if len(d.u) != len(d.v):
            return f"{len(d.u)} u but {len(d.v)} v"
        if len(d.u) > self.max_detections:
            return f"{len(d.u)} detections (at most {self.max_detections} in a frame)"
        if d.image_width and d.image_height and (d.image_width, d.image_height) != (self.info.width, self.info.height):
            return f"detections in a {d.image_width}x{d.image_height} image, the camera's is {self.info.width}x{self.info.height}"
        now = rospy.get_time()
        if stamp <= 0 or stamp > now + 1.0:  # TF would not have it (and a stamp near 2^32 s aborts tf2)
            return f"stamp {stamp:.3f} s is not a frame's (the clock is at {now:.3f} s)"
        return ""

    def _on_click(self, p: PointStamped):
        try:
            T = cv.transform_matrix(self.tf.lookup_transform(self.frame, p.header.frame_id, rospy.Time(0), rospy.Duration(0.5)))
        except (tf2_ros.TransformException, ValueError) as e:
            rospy.logwarn_throttle(2, "controller: clicked point in unknown frame %s: %s", p.header.frame_id[:80], e)
            return
        q = (T @ np.array([p.point.x, p.point.y, p.point.z, 1.0]))[:3]
        now = rospy.get_time()
        best, dist = None, 0.06
        with self._lock:
            for t in self.perception.confirmed():
                pr = self.perception.predict(t, now)
                if pr.ok and np.linalg.norm(pr.position[:2] - q[:2]) < dist:
                    best, dist = t.id, float(np.linalg.norm(pr.position[:2] - q[:2]))
        if best is None:
            rospy.logwarn_throttle(2, "controller: no tracked bottle within 6 cm of the clicked point")
            return
        ok, msg = self.request(best)
        rospy.loginfo("controller: clicked bottle %d: %s", best, msg)

    def _why_passed(self, t) -> str:
        """Why a confirmed track left without a pick attempt."""
        why = self._refused.pop(t.id, None)
        if why:
            return f"no pick goal could be made: {why}"
        if self.mode != "auto":
            return "not selected (manual mode)"
        t0, t1 = t.created, t.last_seen
        busy = sum(max(0.0, min(t1, e if e is not None else t1) - max(t0, b)) for b, e in self._busy_spans)
        if t1 > t0 and busy >= 0.5 * (t1 - t0):
            return f"the arm was busy with other picks for {busy:.1f} of the {t1 - t0:.1f} s it was tracked"
        return "not chosen (one bottle at a time, at random, among the reachable ones)"

    def _log(self, kind, stamp, **fields):
        try:
            self.log.write(kind, stamp, **fields)
        except OSError as e:  # a full disk must not stop the picking; say it
            rospy.logerr_throttle(10, "controller: cannot write the pick log %s: %s", self.log.path, e)

    def request(self, track_id: int):
        with self._lock:
            if self._busy or self._request is not None:
                return False, f"busy with bottle {self.target}"
            if self.perception.track(track_id) is None:
                return False, f"no confirmed track {track_id}"
            self._request = track_id
        return True, f"picking bottle {track_id}"

    def _srv_pick(self, req):
        ok, msg = self.request(int(req.track_id))
        return PickTrackResponse(success=ok, message=msg)

    def _srv_auto(self, req):
        self.mode = "auto" if req.data else "manual"
        self._publish_status()
        return SetBoolResponse(success=True, message=f"mode {self.mode}")

    # ================================================================ picking
    def _refresh_closing_time(self):
        try:
            T = float(rospy.get_param(self._closing_param))
        except (KeyError, TypeError, ValueError, OSError):
            return
        if math.isfinite(T) and 0.1 < T < 10.0 and abs(T - self.picker.closing_time) > 1e-6:
            rospy.loginfo("controller: the gripper's closing time is now %.3f s (was %.3f)", T, self.picker.closing_time)
            with self._lock:
                self.picker.closing_time = T

    def _place_if_holding(self):
        """At start: a bottle still in the gripper (the controller restarted during a pick or a
        place) goes into the bin before anything else."""
        w0 = time.time()
        while self._js is None and time.time() - w0 < 10.0 and not rospy.is_shutdown():
            time.sleep(0.05)
        if not self.holding():
            return
        rospy.logwarn("controller: the gripper holds something at start (gap %.1f mm): placing it in the bin first",
                      1000 * (self.finger_gap() or 0.0))
        self.state, self.message = "placing", "placing a bottle held at start"
        self._publish_status()
        res = self._place()
        ok = res is not None and res.success
        self._log("note", rospy.get_time(), success=ok, cause="" if ok else "place",
                  reason="placed a bottle held at start" if ok else f"could not place the bottle held at start: "
                                                                  f"{res.reason if res else 'no result'}")
        self.state, self.message = "idle", "placed the bottle held at start" if ok else "place at start failed"
        self._publish_status()

    def _worker(self):
        r_wait = 0.02
        try:
            self._place_if_holding()
        except Exception as e:
            rospy.logerr("controller: placing the bottle held at start failed: %s", e)
        try:  # the camera's frames are used at the observation pose only: start there
            self._ensure_home()
        except Exception as e:
            self._needs_home = True
            rospy.logerr("controller: cannot get the arm to the observation pose at start: %s", e)
        if self.state == "homing" and not self._needs_home:
            self.state, self.message = "idle", "at the observation pose"
            self._publish_status()
        next_param = next_home = 0.0
        while not rospy.is_shutdown():
            time.sleep(r_wait)
            if time.time() >= next_param:  # the movement server learns the closing time from each close
                next_param = time.time() + 1.0
                self._refresh_closing_time()
            if self._needs_home and time.time() >= next_home:
                # a go home failed after a pick: away from home the camera's frames are not used,
                # so nothing would be picked again; keep trying (every 2 s)
                next_home = time.time() + 2.0
                try:
                    self._ensure_home()
                except Exception as e:
                    self._needs_home = True
                    rospy.logerr("controller: cannot get the arm home: %s", e)
                if self._needs_home:
                    continue
                self.state, self.message = "idle", "back home"
                self._publish_status()
            with self._lock:
                tid, self._request = self._request, None
            chosen = None
            if tid is None and self.mode == "auto":
                now, q = rospy.get_time(), self.joints()
                reasons, passed = [], {}
                with self._lock:
                    chosen = auto_goal(self.perception, self.picker, now, q, self.rng, self._done, reasons=reasons,
                                       refused=self._refused, min_fresh_hits=self.min_fresh_hits, passed=passed)
                tid = chosen[0].id if chosen is not None else None
                passed.pop("attempted", None)
                if chosen is None and not reasons and passed:
                    rospy.loginfo_throttle(10, "controller: no bottle to choose; tracks passed over: %s" % ", ".join(
                        f"{n} {why}" for why, n in sorted(passed.items())))
                if chosen is None and reasons:  # bottles in view, none pickable: say why
                    rospy.logwarn_throttle(10, "controller: no tracked bottle can be picked now: %s", reasons[-1])
                    if self.message != reasons[-1]:
                        self.message = reasons[-1]
                        self._publish_status()
                    # each refusal planned a pick (ms) under the perception lock: do not spin on them
                    time.sleep(0.2)
            if tid is None:
                continue
            with self._lock:
                self._busy = True
                self._busy_spans = [sp for sp in self._busy_spans if sp[1] is None or sp[1] > rospy.get_time() - 120]
                self._busy_spans.append([rospy.get_time(), None])
            try:
                self._pick_and_place(tid, chosen[1] if chosen is not None else None,
                                     now if chosen is not None else None)
            except Exception as e:  # keep going whatever happens to one pick
                rospy.logerr("controller: pick of bottle %d failed: %s", tid, e)
            try:
                self._ensure_home()
            except Exception as e:
                self._needs_home = True
                rospy.logerr("controller: cannot get the arm home: %s (trying again in 2 s)", e)
            finally:
                with self._lock:
                    self._busy = False
                    self._target_goal = None
                    self._busy_spans[-1][1] = rospy.get_time()
                self.state, self.target, self.progress = "idle", 0, 0
                self._publish_status()
                next_param = 0.0  # the pick's close and release may have changed it: read it now

    def _ensure_home(self, tol: float = 0.01):
        """After a pick that ended away from home (an aborted motion), send the arm home: the
        camera sees the belt from there, and the next pick plans from there."""
        q = np.asarray(self.joints(), float)
        if np.max(np.abs(q - np.asarray(self.mcfg.home_joints))) <= tol:
            self._needs_home = False
            return
        self.state, self.message = "homing", "returning home"
        self._publish_status()
        res = self._go_home()
        self._needs_home = not res.success
        if not res.success:
            rospy.logwarn("controller: go home failed: %s (trying again in 2 s)", res.message)

    def _event(self, kind, goal, success=False, cause="", reason="", **extra):
        e = PickEvent(attempt=self.attempts, track_id=self.target, event=kind, success=success, cause=cause, reason=reason)
        e.header.stamp = rospy.Time.now()
        e.header.frame_id = self.frame
        if goal is not None:
            e.predicted = Point(*map(float, goal.lip))
            e.predicted_time, e.horizon, e.close_gripper_time = goal.arrival, goal.horizon, goal.close_gripper_time
        self.pub_events.publish(e)
        row = dict(attempt=self.attempts, track_id=self.target, success=success, cause=cause, reason=reason,
                   frame=self.frame, **extra)
        if goal is not None:
            row.update(strategy=goal.strategy, pred_x=float(goal.lip[0]), pred_y=float(goal.lip[1]),
                       pred_z=float(goal.lip[2]), predicted_time=float(goal.arrival), horizon=float(goal.horizon),
                       close_gripper_time=float(goal.close_gripper_time))
        self._log(kind, e.header.stamp.to_sec(), **row)

    def _pick_and_place(self, tid: int, goal=None, now: Optional[float] = None):
        """Pick track `tid` (with `goal` made at sim time `now` already, in auto mode) and place it."""
        self.state, self.target, self.progress, self.message = "picking", tid, 0, ""
        with self._lock:
            self._done.add(tid)
            if goal is None:
                now, q = rospy.get_time(), self.joints()
                track = self.perception.track(tid)
                if track is None:
                    return
                try:
                    goal = self.picker.goal(self.perception, track, now, q)
                except NoGoal as e:
                    self.attempts += 1
                    self._event("result", None, False, e.cause, str(e))
                    self.message = str(e)
                    return
        self.attempts += 1
        self._target_goal = goal
        mg = MovementGoal(frame_id=self.frame, x=goal.lip[0], y=goal.lip[1], z=goal.lip[2], pick=True,
                          max_duration=goal.max_duration - (rospy.get_time() - now),
                          close_gripper_time=goal.close_gripper_time, strategy=goal.strategy)
        if goal.strategy == "follow":
            mg.vx, mg.vy, mg.vz = map(float, goal.velocity)
            mg.point_time = goal.arrival
        with self._lock:  # what the camera had seen of the target when the goal was made
            track = self.perception.track(tid)
            seen = {} if track is None else dict(track_age=float(self.perception.last_stamp - track.last_seen),
                                                 fresh_hits=self.perception.fresh_hits(track))
        self._event("attempt", goal, **seen)
        self._publish_status()
        if goal.strategy == "follow" and self.follow_correction:
            self._correction_goal, self._correction = mg, FollowCorrection(goal)
        try:
            res = self._send(mg)
        finally:
            self._correction = None
        if res is None or not res.success:
            reason = res.reason if res is not None else "no result"
            cause = "timing" if ("max_duration" in reason or "too soon" in reason or "after the gripper" in reason) else \
                "reach" if ("reach" in reason or "collides" in reason) else "grasp"
            if self.holding():  # whatever the pick says, a held bottle goes into the bin, never back on the belt
                rospy.logwarn("controller: the pick of bottle %d failed (%s) but the gripper holds something: "
                              "placing it", tid, reason)
                self._place()
            self._event("result", goal, False, cause, reason)
            self.message = reason
            return
        self.state = "placing"
        self._publish_status()
        res = self._place()
        ok = res is not None and res.success
        if ok:
            self.successes += 1
        self._event("result", goal, ok, "" if ok else "place", "" if ok else (res.reason if res else "no result"))
        self.message = "placed" if ok else "place failed"

    def _place(self):
        frame, xyz = self.place
        return self._send(MovementGoal(frame_id=frame, x=xyz[0], y=xyz[1], z=xyz[2], pick=False, max_duration=10.0))

    def _send(self, goal):
        def fb(f):
            self.progress = f.progress
            self._publish_status()

        self.move.send_goal(goal, feedback_cb=fb)
        w0 = time.time()
        while not rospy.is_shutdown():
            # done with its result received (get_state() turns terminal before the result arrives)
            if self.move.simple_state == actionlib.SimpleGoalState.DONE:
                break
            if time.time() - w0 > 120:
                self.move.cancel_goal()
                return None
            time.sleep(0.01)
        return self.move.get_result()

    # ================================================================ outputs
    def _publish_status(self):
        s = ControllerStatus(mode=self.mode, state=self.state, target_id=self.target, progress=int(self.progress),
                             message=self.message, attempts=self.attempts, successes=self.successes)
        s.header.stamp = rospy.Time.now()
        self.pub_status.publish(s)

    def _publish_tracks(self, d: LipDetections, T_base_cam, tracks, latency):
        cam = self.perception.camera
        msg = TrackedBottleArray(header=d.header, perception_latency=latency)
        msg.header.frame_id = self.frame
        shown = []
        for t in tracks:
            if t.id < 0:
                continue
            uv = (math.nan, math.nan)
            if t.last_seen == d.header.stamp.to_sec():
                px, front = cam.project(t.position[None], T_base_cam)
                if front[0]:
                    uv = (float(px[0, 0]), float(px[0, 1]))
                    shown.append((t.id, uv))
            v = t.velocity
            msg.bottles.append(TrackedBottle(id=t.id, confirmed=t.confirmed, position=Point(*map(float, t.position)),
                                             velocity=Vector3(*[float(x) if np.isfinite(x) else 0.0 for x in v]),
                                             last_seen=t.last_seen, u=float(uv[0]), v=float(uv[1]), hits=t.hits))
        self.pub_tracks.publish(msg)
        b = self.perception.belt
        if b is not None:
            bm = BeltVelocity(header=msg.header, velocity=Vector3(*map(float, np.nan_to_num(b.velocity))),
                              speed=float(np.nan_to_num(b.speed)), speed_std=float(np.nan_to_num(b.speed_std)),
                              tracks_used=int(b.n_tracks), valid=bool(b.valid))
            self.pub_belt.publish(bm)
        if self.pub_img.get_num_connections() > 0:
            self._annotate(d, shown, T_base_cam)
        if self.pub_markers.get_num_connections() > 0:
            self._markers(msg)

    def _annotate(self, d, shown, T_base_cam):
        with self._lock:
            img_msg = self._images.get(d.header.stamp.to_sec())
        if img_msg is None:
            return
        try:
            img = np.ascontiguousarray(self.bridge.imgmsg_to_cv2(img_msg, "rgb8"))
        except (CvBridgeError, TypeError, ValueError) as e:
            rospy.logwarn_throttle(5, "controller: cannot draw on the image at %.3f s: %s", d.header.stamp.to_sec(), e)
            return
        for u, v in zip(d.u, d.v):
            cv2.circle(img, (int(round(u)), int(round(v))), 5, (255, 255, 0), 1)
        for tid, (u, v) in shown:
            colour = (255, 60, 60) if tid == self.target else (60, 255, 60)
            cv2.putText(img, str(tid), (int(u) + 7, int(v) - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv2.LINE_AA)
        goal = self._target_goal
        if goal is not None:
            uv = self.perception.camera.project(goal.lip[None], T_base_cam)[0][0]
            if np.all(np.isfinite(uv)):
                cv2.drawMarker(img, (int(uv[0]), int(uv[1])), (255, 0, 0), cv2.MARKER_CROSS, 18, 2)
        b = self.perception.belt
        text = f"{self.mode} | {self.state}" + (f" {self.target}" if self.target else "")
        if b is not None and b.valid:
            text += f" | belt {b.speed * 100:.1f} cm/s"
        cv2.putText(img, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
        out = self.bridge.cv2_to_imgmsg(img, "rgb8")
        out.header = img_msg.header
        self.pub_img.publish(out)

    def _markers(self, msg):
        arr = MarkerArray()
        clear = Marker(action=Marker.DELETEALL)
        clear.header = msg.header
        arr.markers.append(clear)
        for b in msg.bottles:
            m = Marker(type=Marker.SPHERE, action=Marker.ADD, ns="tracks", id=b.id)
            m.header = msg.header
            m.pose.position, m.pose.orientation.w = b.position, 1.0
            m.scale.x = m.scale.y = m.scale.z = 0.025
            m.color = ColorRGBA(1.0, 0.3, 0.3, 0.9) if b.id == self.target else ColorRGBA(0.3, 1.0, 0.3, 0.8)
            arr.markers.append(m)
            t = Marker(type=Marker.TEXT_VIEW_FACING, action=Marker.ADD, ns="track_ids", id=b.id, text=str(b.id))
            t.header = msg.header
            t.pose.position = Point(b.position.x, b.position.y, b.position.z + 0.04)
            t.pose.orientation.w = 1.0
            t.scale.z = 0.03
            t.color = ColorRGBA(1, 1, 1, 1)
            arr.markers.append(t)
            a = Marker(type=Marker.ARROW, action=Marker.ADD, ns="velocity", id=b.id)
            a.header = msg.header
            a.points = [b.position, Point(b.position.x + b.velocity.x, b.position.y + b.velocity.y, b.position.z)]
            a.scale.x, a.scale.y, a.scale.z = 0.005, 0.01, 0.01
            a.color = ColorRGBA(0.3, 0.6, 1.0, 0.9)
            arr.markers.append(a)
        goal = self._target_goal
        if goal is not None:
            m = Marker(type=Marker.CYLINDER, action=Marker.ADD, ns="pick_point", id=0)
            m.header = msg.header
            m.pose.position = Point(*map(float, goal.lip))
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = 0.02
            m.scale.z = 0.002
            m.color = ColorRGBA(1, 0, 0, 1)
            arr.markers.append(m)
            txt = Marker(type=Marker.TEXT_VIEW_FACING, action=Marker.ADD, ns="pick_time", id=0,
                         text=f"pick {goal.track_id} @ {goal.arrival:.2f} s")
            txt.header = msg.header
            txt.pose.position = Point(goal.lip[0], goal.lip[1], goal.lip[2] + 0.08)
            txt.pose.orientation.w = 1.0
            txt.scale.z = 0.03
            txt.color = ColorRGBA(1, 0.4, 0.4, 1)
            arr.markers.append(txt)
        self.pub_markers.publish(arr)
