"""The controller node (the original's ur5e_controller_node): camera-only picking; the ROS adapter
around controller.py (perception, pick goals) and cycle.py (the pick cycle's state machine).

Per camera frame (the detector's stream object_detect/detections, with the image's stamp, shifted
by ~camera_stamp_offset): the camera's calibrated model (camera_info, its distortion_model
honoured or refused) and its pose at the stamp (TF, the calibrated optical frame) -> the lips on
the lip plane in the robot's base frame -> tracks -> the belt's velocity -> predictions;
published: ~tracks, ~belt_velocity, ~annotated_image (detections, IDs, the target's predicted
pick point; the camera's images are subscribed to only while it has a subscriber or a calibration
check needs a frame), ~markers (rviz), ~status.

Choosing: ~pick_track (service, by track ID; the panel uses it), rviz's "Publish Point"
(clicked_point: the nearest track within 6 cm), or ~auto (std_srvs/SetBool; parameter mode:
auto|manual): random reachable bottles, one after another. One bottle at a time: predict for the
horizon from the planner's estimate, send the pick (movement action) with a contact-centred
close_gripper_time (strategy wait, the original's) or the lip's predicted position and velocity at
the follow plan's grasp time (strategy follow), then the place. Every attempt goes to ~pick_events.
~stop (std_srvs/Trigger) cancels the running goal and turns auto mode off; ~go_home (Trigger)
sends the arm to the observation pose. Nothing moves without an operator's intent (cycle.py),
except that a bottle the gripper holds when the controller starts goes into the bin first.

The robot's state as the UR driver publishes it (robot_program_running, safety_mode,
speed_scaling_factor): a protective stop or a stopped program turns auto mode off and stops the
cycle until the operator resumes; timed picks wait while the speed scaling is below 100 %. The
gripper's state (holding) comes from the movement server's ~gripper_state, never from joints.

Observation pose: motion.yaml's home_joints, or the parameter ~home_joints (6 joint positions,
yaml; give the movement server the same).

Reads no ground truth: it subscribes to the detector, the camera's camera_info, joint_states,
TF, clicked_point, the robot's state, the gripper's state and the movement action only. Input
that cannot be right is dropped with a throttled warning: detections whose u and v differ in
length, more than ~max_detections (200), of another image size, stamped 0 or ahead of the clock,
or outside the image; joint_states with NaN or mismatched lengths; points in unknown frames.
"""
from __future__ import annotations

import dataclasses
import math
import os
import threading
import time
from collections import OrderedDict, deque
from typing import Optional

import actionlib
import cv2
import numpy as np
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus, GoalStatusArray
from cv_bridge import CvBridge, CvBridgeError
from geometry_msgs.msg import Point, PointStamped, Vector3
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Bool, ColorRGBA, Float64
from std_srvs.srv import SetBool, SetBoolResponse, Trigger, TriggerResponse
from ur5e_station_msgs.msg import (
    BeltVelocity,
    CalibrationCheck,
    ControllerStatus,
    GripperState,
    LipDetections,
    MovementAction,
    MovementGoal,
    PickEvent,
    TrackedBottle,
    TrackedBottleArray,
)
from ur5e_station_msgs.srv import MoveToJoints, PickTrack, PickTrackResponse
from visualization_msgs.msg import Marker, MarkerArray

from ur5e_calibration.check_ros import CalibrationChecker
from ur5e_motion.config import MotionConfig, PlanningLimits, default_paths
from ur5e_motion.follow import FollowConfig
from ur5e_motion.kinematics import JOINT_NAMES, UR5eKinematics
from ur5e_motion.observation import parse_home_joints
from ur5e_motion.planner import MotionPlanner
from ur5e_motion.ros import conversions as cv
from ur5e_motion.ros.action_client import SimpleActionClient
from ur5e_motion.ros.params import PrivateParams

from .adapt import PassLedger, StrategyChooser, plan_view
from .controller import HORIZON_MARGIN, FollowCorrection, NoGoal, Perception, PickPlanner, at_pose, auto_goal
from .cycle import PickCycle, Situation, State, Step
from .drift import DriftConfig, DriftMonitor
from .movement import RobotState
from .picklog import PickLog
from .tracking import CameraModel
from .tracking import config as tcfg


class ControllerNode:
    def __init__(self):
        p = PrivateParams("controller")
        self.frame = p("tracking_frame", "base", str)
        self.world = p("world_frame", "world", str)
        self.mode = p("mode", "manual", str)
        if self.mode not in ("auto", "manual"):
            raise RuntimeError(f"~mode must be auto or manual, got {self.mode!r}")
        self.rng = np.random.default_rng(p("seed", 0, int))
        paths = default_paths()
        self.mcfg = MotionConfig.from_yaml(p("motion_config", paths["motion"], str), paths["gripper"])
        kin_file = p("kinematics", paths["kinematics"], str)
        self.tf = tf2_ros.Buffer(rospy.Duration(30))
        self._tfl = tf2_ros.TransformListener(self.tf)
        if self.world:
            T_world_base = cv.transform_matrix(self.tf.lookup_transform(self.world, self.frame, rospy.Time(0),
                                                                        rospy.Duration(30)))
        else:  # a cell without a world frame: poses given in the tracking frame
            T_world_base = np.eye(4)
        kin = UR5eKinematics.from_yaml(kin_file, tool=self.mcfg.tool_transform())
        limits = PlanningLimits.from_yaml(paths["planning_limits"], paths["hardware_limits"])
        # another observation pose (the movement server gets the same): frames are used only there
        home_param = p("home_joints", "auto")
        self.view_auto = isinstance(home_param, str) and home_param.strip() == "auto"
        home = parse_home_joints(home_param, limits)
        if home is not None:
            self.mcfg = dataclasses.replace(self.mcfg, home_joints=home)
        scale = p("velocity_scaling", 0.0, float)  # as the movement server's: the estimates must match its plans
        if scale:
            self.mcfg = dataclasses.replace(self.mcfg, velocity_scaling=scale,
                                            acceleration_scaling=min(self.mcfg.acceleration_scaling, scale))
        self.planner = MotionPlanner(kin, limits, self.mcfg, T_world_base, checker=None)  # estimates only
        info_topic = p("camera_info_topic", "ur5e/camera/camera_info", str)
        self.info = rospy.wait_for_message(info_topic, CameraInfo, timeout=60)
        self._info_latest = self.info
        self.camera_frame = p("camera_frame", "", str) or self.info.header.frame_id
        try:
            camera = CameraModel.from_camera_info(self.info.width, self.info.height, self.info.K, self.info.D,
                                                  self.info.distortion_model)
        except ValueError as e:
            raise RuntimeError(f"the camera's camera_info ({info_topic}) cannot be used: {e}") from e
        self.stamp_offset = p("camera_stamp_offset", 0.0, float)  # s added to every frame's stamp (exposure vs stamp)
        self.tcfg = tcfg.load(p("tracking_config", "", str) or None)  # tracking.yaml (it has nulls: no rosparam)
        prediction = p("prediction", "", str)  # overrides tracking.yaml's prediction.method (auto: from the belt's shape)
        if prediction:
            self.tcfg.setdefault("prediction", {})["method"] = prediction
            tcfg.make_predictor(self.tcfg)  # an unknown method fails here, at start, with the known ones
        self.perception = Perception(camera, self.tcfg, self.frame)
        # the camera's pose at the observation pose (home), where frames are used
        self.kin_tool0 = kin_tool0 = UR5eKinematics.from_yaml(kin_file)
        self.flange_frame = p("flange_frame", "tool0", str)
        self._camera_pose_at_home()
        wait = rospy.Duration(60)
        movement = p("movement_action", "movement", str)
        self.move = SimpleActionClient(movement, MovementAction)
        # the movement server's goals as its status array lists them: one this controller did not
        # send still running (a restart mid-pick) is waited for (the pick cycle)
        self._movement_status, self._own_goals = (None, 0.0), deque(maxlen=20)
        rospy.Subscriber(movement + "/status", GoalStatusArray,
                         lambda m: setattr(self, "_movement_status", (m, time.time())), queue_size=2)
        if not self.move.wait_for_server(wait):
            raise RuntimeError(f"no movement action server at {movement!r}")
        home_srv = p("go_home_service", "movement/go_home", str)
        rospy.wait_for_service(home_srv, 60)
        self._go_home = rospy.ServiceProxy(home_srv, Trigger)
        self._set_home = rospy.ServiceProxy(p("set_home_service", "movement/set_home", str), MoveToJoints)
        self._closing_param = p("closing_time_param", "/movement/gripper_closing_time", str)
        closing = rospy.get_param(self._closing_param, None)
        if closing is None:
            raise RuntimeError("the movement server has not published the gripper's closing time "
                               f"({self._closing_param})")
        self.strategy_param = p("strategy", "auto", str)
        if self.strategy_param not in ("wait", "follow", "auto"):
            raise RuntimeError(f"~strategy must be wait, follow or auto, got {self.strategy_param!r}")
        stroke, lip_d = p("stroke", 0.085, float), p("lip_diameter", 0.020, float)
        # auto: wait or follow from the measured belt speed and the measured closing time (adapt.py)
        self.chooser = StrategyChooser(stroke, p("finger_width", 0.020, float), lip_d, p("strategy_up", 1.3, float),
                                       p("strategy_down", 1.1, float))
        self.strategy = self.chooser.strategy if self.strategy_param == "auto" else self.strategy_param
        self.strategy_reason = "" if self.strategy_param == "auto" else f"{self.strategy} (set by the operator)"
        self.picker = PickPlanner(self.planner, float(closing), stroke, lip_d,
                                  margin=p("horizon_margin", HORIZON_MARGIN, float), fixed_horizon=p("horizon", 0.0, float),
                                  strategy=self.strategy, follow_cfg=FollowConfig.from_yaml(paths["motion"]))
        # the observation pose for the measured belt (home_joints auto; adapt.plan_view)
        self.q_default_home = np.asarray(self.mcfg.home_joints, float)
        self.limits = limits
        self.view_max_tilt = p("view_max_tilt_deg", 25.0, float)
        self.view_min_window = p("view_min_window", 0.1, float)
        self.view_replan = p("view_replan_fraction", 0.2, float)  # re-plan when the speed changes by this share
        self.view_plan = None            # the last adapt.ViewPlan
        self.view_text = "" if self.view_auto else "observation pose set by the operator (home_joints)"
        self._view_due = None            # a ViewPlan to move to (auto mode)
        self._stamps = deque(maxlen=31)  # the stamps of the frames used: the camera's rate
        self.min_hits = self.min_hits_param = p("min_hits", 6, int)  # detections of a track before auto mode picks it
        self.place = (self.mcfg.place_frame, self.mcfg.place_xyz)
        # auto mode picks a bottle only once the camera has seen it again since the last pick
        self.min_fresh_hits = p("min_fresh_hits", 3, int)
        # a follow corrected in flight from the frames taken while the arm moves to the bottle
        self.follow_correction = p("follow_correction", False, bool)
        self._correction: Optional[FollowCorrection] = None
        self._correction_goal: Optional[MovementGoal] = None
        self.max_detections = p("max_detections", 200, int)  # lips in one frame; more is not a camera frame
        self.bridge = CvBridge()
        self._lock = threading.RLock()  # re-entrant: helpers such as joints() lock too
        self._images: "OrderedDict[float, Image]" = OrderedDict()
        self._js: Optional[JointState] = None
        self._gripper: Optional[GripperState] = None
        self._request: Optional[int] = None
        self._busy = False
        self._done = set()
        self.cycle = PickCycle()
        self.target, self.progress, self.message = 0, 0, ""
        self.attempts = self.successes = 0
        self._target_goal = None
        self.ledger = PassLedger(p("quiet_period", 30.0, float))  # why each bottle passed (adapt.py)
        self.passed_text = ""
        self._busy_spans = []            # [start, end] sim times the arm was picking (end None: now)
        # the robot, as the UR driver reports it (movement.RobotState)
        self.robot = RobotState(required=p("require_robot_state", True, bool))
        self._robot_lock = threading.Lock()
        # the calibration's health check, recalibration on demand, and the drift monitor between checks
        self.checker = CalibrationChecker(p, self.tf, self.frame_after, lambda: self._info_latest, kin_tool0, limits,
                                          self.mcfg.home_joints, self.camera_frame, self.frame, self.flange_frame)
        self.drift = DriftMonitor(DriftConfig(p("drift_step_mm", 4.0, float), heading_deg=p("drift_heading_deg", 1.0, float),
                                              lateral_mm=p("drift_lateral_mm", 8.0, float)))
        self.drift_on = p("drift_monitor", True, bool)
        self.check_every_s = p("check_every_s", 0.0, float)       # sim s between periodic checks in auto mode (0: none)
        self.check_every_picks = p("check_every_picks", 0, int)   # picks between periodic checks (0: none)
        self.recalibrate_on_failure = p("recalibrate_on_failure", False, bool)
        self.resume_after_recalibration = p("resume_after_recalibration", False, bool)
        self._check_due: Optional[str] = "start" if p("check_at_start", False, bool) else None
        self._recalibrate_due = False
        self._recal_verdict = "handeye"
        self._resume_auto_after_check = False
        self._check_done = threading.Event()
        self._last_check_time, self._picks_since_check = rospy.get_time(), 0
        self.checks = self.recalibrations = 0
        self.calibration_text = ""
        self.pub_check = rospy.Publisher("~calibration_check", CalibrationCheck, queue_size=5, latch=True)
        # every attempt and every bottle that passed, on disk as it happens (survives a crash)
        self.log = PickLog(os.path.expanduser(p("pick_log", "~/.ros/ur5e_station/pick_log.csv", str)))
        self._log_error = None  # the first row says it if the log cannot be written (_log)
        self._movement_restarted = False  # the movement server restarted: place what it holds first (_turn)
        self._drift_shown = None          # the drift monitor's words last put on ~status
        self._log("start", rospy.get_time(), reason=f"controller started ({self.mode} mode, strategy {self.strategy})")
        self.pub_tracks = rospy.Publisher("~tracks", TrackedBottleArray, queue_size=5)
        self.pub_belt = rospy.Publisher("~belt_velocity", BeltVelocity, queue_size=5)
        self.pub_img = rospy.Publisher("~annotated_image", Image, queue_size=2)
        self.pub_markers = rospy.Publisher("~markers", MarkerArray, queue_size=2)
        self.pub_status = rospy.Publisher("~status", ControllerStatus, queue_size=5, latch=True)
        self.pub_follow_update = rospy.Publisher(p("follow_update_topic", "movement/follow_update", str), MovementGoal,
                                                 queue_size=2)
        self.pub_events = rospy.Publisher("~pick_events", PickEvent, queue_size=50)
        rospy.Subscriber("joint_states", JointState, self._on_js, queue_size=2)
        rospy.Subscriber(p("gripper_state_topic", "movement/gripper_state", str), GripperState,
                         self._on_gripper, queue_size=5)
        rospy.Subscriber(p("program_running_topic", "ur_hardware_interface/robot_program_running", str), Bool,
                         lambda m: self._on_robot(program_running=m.data), queue_size=5)
        rospy.Subscriber(p("speed_scaling_topic", "speed_scaling_factor", str), Float64,
                         lambda m: self._on_robot(speed_scaling=m.data), queue_size=5)
        try:
            from ur_dashboard_msgs.msg import SafetyMode
            rospy.Subscriber(p("safety_mode_topic", "ur_hardware_interface/safety_mode", str), SafetyMode,
                             lambda m: self._on_robot(safety_mode=m.mode), queue_size=5)
        except ImportError:
            rospy.logwarn("controller: no ur_dashboard_msgs: the robot's safety mode is not watched")
        # the camera's images only while something needs them (_update_image_sub): ~annotated_image
        # has a subscriber, or a calibration check waits for a frame (frame_after). The controller
        # picks from the detector's lip detections; an image subscriber costs the camera driver a
        # full frame's serialisation and write (docs/experiments/2026-12-24-station-profile.md)
        self.image_topic = p("image_topic", "ur5e/camera/image_raw", str)
        self._image_sub = None
        self._image_sub_lock = threading.Lock()
        self._image_users = 0
        rospy.Subscriber(p("detections_topic", "object_detect/detections", str), LipDetections, self._on_detections,
                         queue_size=2)
        rospy.Subscriber("clicked_point", PointStamped, self._on_click, queue_size=2)
        rospy.Service("~pick_track", PickTrack, self._srv_pick)
        rospy.Service("~auto", SetBool, self._srv_auto)
        rospy.Service("~stop", Trigger, self._srv_stop)
        rospy.Service("~go_home", Trigger, self._srv_go_home)
        self._home_request = False
        rospy.Subscriber(info_topic, CameraInfo, self._on_info, queue_size=2)
        rospy.Service("~check_calibration", Trigger, self._srv_check)
        rospy.Service("~recalibrate", Trigger, self._srv_recalibrate)
        threading.Thread(target=self._worker, daemon=True, name="picker").start()
        self._publish_status()
        rospy.loginfo("controller: %s mode, strategy %s, tracking in %s, camera frame %s (%s), gripper closing time "
                      "%.3f s", self.mode, self.strategy, self.frame, self.camera_frame, camera.model, closing)

    def _camera_pose_at_home(self):
        """The camera's pose at the observation pose (where frames are used), from the mount in TF."""
        T_tool0_cam = cv.transform_matrix(self.tf.lookup_transform(self.flange_frame, self.camera_frame,
                                                                   rospy.Time(0), rospy.Duration(30)))
        self.T_home_cam = self.kin_tool0.fk(self.mcfg.home_joints) @ T_tool0_cam

    def _on_info(self, m: CameraInfo):
        self._info_latest = m
        if tuple(m.K) != tuple(self.info.K) or tuple(m.D) != tuple(self.info.D):
            try:  # new intrinsics (a recalibration): the camera model and the tracks start again
                camera = CameraModel.from_camera_info(m.width, m.height, m.K, m.D, m.distortion_model)
            except ValueError as e:
                rospy.logwarn_throttle(10, "controller: a new camera_info cannot be used (kept the old): %s", e)
                return
            with self._lock:
                self.info = m
                self.perception = Perception(camera, self.tcfg, self.frame)
            rospy.loginfo("controller: new camera intrinsics (fx %.1f): tracking starts again", m.K[0])

    def frame_after(self, t: float, timeout: float = 20.0):
        """The first camera image stamped at or after sim time t (None after `timeout` s of wall time)."""
        w0 = time.time()
        with self._lock:
            self._image_users += 1
        try:
            self._update_image_sub()
            while time.time() - w0 < timeout and not rospy.is_shutdown():
                with self._lock:
                    for stamp, m in self._images.items():
                        if stamp >= t:
                            return m
                time.sleep(0.01)
            return None
        finally:
            with self._lock:
                self._image_users -= 1

    def _update_image_sub(self):
        """Subscribe to the camera's images while ~annotated_image has a subscriber or a
        frame_after waits; unsubscribe (and drop the frames kept) when neither."""
        with self._image_sub_lock:  # not self._lock: _on_image takes it, and unregister may wait on a callback
            with self._lock:
                want = self._image_users > 0 or self.pub_img.get_num_connections() > 0
            if want and self._image_sub is None:
                self._image_sub = rospy.Subscriber(self.image_topic, Image, self._on_image, queue_size=2,
                                                   buff_size=2 ** 24)
            elif not want and self._image_sub is not None:
                self._image_sub.unregister()
                self._image_sub = None
                with self._lock:
                    self._images.clear()

    @property
    def state(self) -> str:
        return self.cycle.state.value

    # ================================================================ inputs
    def _on_js(self, m):
        if len(m.name) != len(m.position) or not all(map(math.isfinite, m.position)):
            rospy.logwarn_throttle(5, "controller: ignored joint_states with %d names and %d positions (not finite or "
                                   "not one each)", len(m.name), len(m.position))
            return
        if not set(JOINT_NAMES) <= set(m.name):
            return
        with self._lock:
            self._js = m

    def joints(self):
        with self._lock:
            m = self._js
        return cv.joint_positions(m, JOINT_NAMES) if m is not None else self.mcfg.home_joints

    def at_home(self, tol: float = 0.01) -> bool:
        with self._lock:
            m = self._js
        if m is None:
            return False
        return float(np.max(np.abs(cv.joint_positions(m, JOINT_NAMES) - np.asarray(self.mcfg.home_joints)))) <= tol

    def _on_gripper(self, m: GripperState):
        with self._lock:
            prev, self._gripper = self._gripper, m
        if prev is not None and m.server_started != prev.server_started and not m.server_started.is_zero():
            # the movement server restarted (a crash mid-pick, say) and serves goals again: what it
            # may hold goes to the bin before anything else, in auto or manual mode, as after this
            # controller's own start (once this client's goals reach the new server: _turn)
            rospy.logwarn("controller: the movement server restarted (its gripper state says %s)",
                          "it holds something" if m.known and m.holding else
                          "it is empty" if m.known else "it does not know whether it holds something")
            self._movement_restarted = True
            self._event("note", None, True, "", "the movement server restarted")

    def holding(self) -> Optional[bool]:
        """Does the gripper hold something (the movement server's gripper state, from the gripper
        driver's results)? None: not known (no state yet, or the server could not tell)."""
        with self._lock:
            g = self._gripper
        if g is None or not g.known:
            return None
        return bool(g.holding)

    def finger_gap(self) -> Optional[float]:
        with self._lock:
            g = self._gripper
        return float(g.gap) if g is not None and math.isfinite(g.gap) else None

    def _on_robot(self, **kw):
        with self._robot_lock:
            was = self.robot.why_stopped()
            why = self.robot.update(rospy.get_time(), **kw)
            now_why = self.robot.why_stopped()
        if why:
            self._robot_stopped(why)
        elif now_why != was:  # the robot's state changed (a protective stop's safety mode after its program stop)
            self._publish_status()

    def _robot_stopped(self, why: str):
        """The robot stopped (protective stop, program): auto off, the cycle stopped, the running
        goal ends by itself (the movement server aborts it)."""
        rospy.logwarn("controller: %s: auto mode off; nothing moves until the operator resumes", why)
        self.mode = "manual"
        self.cycle.stop(f"robot: {why}", rospy.get_time())
        self.message = self.cycle.stop_reason
        self._event("note", None, False, "robot", why)
        self._publish_status()

    def robot_status(self):
        with self._robot_lock:
            return self.robot.why_stopped(), self.robot.why_not_timed(), self.robot.scaling, self.robot.program_running

    def _on_image(self, m):
        with self._lock:
            self._images[m.header.stamp.to_sec()] = m
            while len(self._images) > 8:
                self._images.popitem(last=False)

    def _on_detections(self, d: LipDetections):
        t0, received = time.perf_counter(), time.time()
        why = None
        stamp = d.header.stamp.to_sec() + self.stamp_offset  # when the frame was exposed (~camera_stamp_offset)
        why = self._bad_detections(d, stamp)
        if why:
            rospy.logwarn_throttle(5, "controller: ignored a detections message: %s", why)
            return
        frame = d.header.frame_id or self.camera_frame
        if frame != self.camera_frame:
            rospy.logwarn_throttle(5, "controller: ignored detections in frame %r: the camera's frame is %r (its "
                                   "camera_info; ~camera_frame)", frame[:80], self.camera_frame)
            return
        try:
            T = cv.transform_matrix(self.tf.lookup_transform(self.frame, frame, rospy.Time.from_sec(stamp),
                                                             rospy.Duration(0.2)))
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
            self._stamps.append(stamp)
            changes = self.perception.belt_changes
            tracks = self.perception.update(stamp, pixels, T)
            gone = [t for t in self.perception.gone if t.id not in self._done]
            if self.drift_on and self.cycle.state not in (State.CHECKING, State.CALIBRATING):
                b = self.perception.belt
                rec = self.perception.camera.reconstruct(pixels, T, self.perception.lip_z)
                pred = self.perception.predictor  # a curved belt: its heading and centre line are not watched
                straight = getattr(pred, "choice", getattr(pred, "name", "")) != "arc"
                seen = [(t.id, t.last_measurement.position) for t in tracks if t.id >= 0 and t.last_seen == stamp]
                why = self.drift.update(stamp, rec.valid_points(), b.velocity if b is not None else None,
                                        self.perception.ready, straight=straight, bottles=seen)
        drift_text = self.drift_text()
        if drift_text != self._drift_shown:
            self._drift_shown = drift_text
            self._publish_status()
        if self.drift_on and why and self._check_due is None:
            rospy.logwarn("controller: drift monitor: %s: %s", why, "checking the calibration" if self.mode == "auto" else
                          "the check (the arm moves to the board) waits for auto mode or ~check_calibration")
            self._check_due = f"drift: {why}"
            self._event("note", None, False, "calibration", f"drift monitor: {why}")
            if self.perception.belt_changes > changes:
                rospy.logwarn("controller: the belt's motion changed while the camera was away (now %.3f m/s from "
                              "%.1f s of fresh tracks): picking waits until the estimate settles",
                              self.perception.belt.speed, self.perception.belt.span)
        for t in gone:
            self._passed(t)
        latency = d.latency + (time.perf_counter() - t0)
        self._publish_tracks(d, T, tracks, latency, received)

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

    def _passed(self, t):
        """A confirmed track left without a pick attempt: why (adapt.PassLedger), to the pick log
        and ~pick_events (event "passed", cause the reason's key)."""
        with self._lock:
            spans = [list(sp) for sp in self._busy_spans]
        r = self.ledger.passed(t.id, t.created, t.last_seen, spans, manual=self.mode != "auto")
        self._event("passed", None, cause=r.key, reason=r.text, track_id=t.id, stamp=t.last_seen,
                    seen=(t.position, t.last_seen))

    def camera_rate(self) -> float:
        """Hz of the frames used (at the observation pose), from their stamps; 0 before 10 frames."""
        with self._lock:
            st = list(self._stamps)
        if len(st) < 10 or st[-1] <= st[0]:
            return 0.0
        dt = np.diff(st)
        return float(1.0 / np.median(dt[dt > 0])) if np.any(dt > 0) else 0.0

    def _log(self, kind, stamp, **fields):
        """A pick log row. A disk that refuses it does not stop the picking: the log keeps the rows
        in memory until it can write them (picklog.py), the error is logged once, and ~status
        carries it (pick_log)."""
        self.log.write(kind, stamp, **fields)
        err = self.log.error
        if err != self._log_error:
            self._log_error = err
            if err:
                rospy.logerr("controller: %s", err)
            else:
                rospy.loginfo("controller: the pick log %s takes rows again (the ones kept in memory written)",
                              self.log.path)

    def request(self, track_id: int):
        with self._lock:
            if self._busy or self._request is not None:
                return False, f"busy with bottle {self.target}"
            if self.perception.track(track_id) is None:
                return False, f"no confirmed track {track_id}"
        why = self.cycle.resume(rospy.get_time(), self.robot_status()[0])
        if why:
            return False, f"cannot pick: {why}"
        with self._lock:
            self._request = track_id
        return True, f"picking bottle {track_id}"

    def _srv_pick(self, req):
        ok, msg = self.request(int(req.track_id))
        return PickTrackResponse(success=ok, message=msg)

    def _srv_auto(self, req):
        if req.data:
            why = self.cycle.resume(rospy.get_time(), self.robot_status()[0])
            if why:
                self.message = f"auto mode not turned on: {why}"
                self._publish_status()
                return SetBoolResponse(success=False, message=self.message)
        self.mode = "auto" if req.data else "manual"
        self._publish_status()
        return SetBoolResponse(success=True, message=f"mode {self.mode}")

    def _srv_stop(self, _req):
        """The operator's Stop: auto mode off, the running goal cancelled (the arm stops smoothly)."""
        self.mode = "manual"
        self.cycle.stop("Stop pressed by the operator", rospy.get_time())
        with self._lock:
            self._request = None
            busy = self._busy
        if busy:
            self.move.cancel_all_goals()
        self.message = self.cycle.stop_reason
        self._event("note", None, False, "operator", "Stop pressed by the operator")
        self._publish_status()
        return TriggerResponse(success=True, message="stopped" + (": the running goal is cancelled" if busy else ""))

    def _srv_go_home(self, _req):
        why = self.cycle.resume(rospy.get_time(), self.robot_status()[0])
        if why:
            return TriggerResponse(success=False, message=why)
        with self._lock:
            if self._busy:
                return TriggerResponse(success=False, message=f"busy with bottle {self.target}")
            self._home_request = True
        return TriggerResponse(success=True, message="going to the observation pose")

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

    def situation(self) -> Situation:
        stopped, timed, _, running = self.robot_status()
        with self._lock:
            g = self._gripper
            request = self._request
        robot_known = running is not None or not self.robot.required
        now = rospy.get_time()
        if self._last_check_time > now + 1.0:  # the clock read the future then: the check would never be due
            rospy.logwarn("controller: the last calibration check is stamped %.1f s ahead of the clock: counting "
                          "from now", self._last_check_time - now)
            self._last_check_time = now
        if self._check_due is None and self.mode == "auto" and self.cycle.state == State.IDLE and (
                (self.check_every_s > 0 and now - self._last_check_time >= self.check_every_s)
                or (self.check_every_picks > 0 and self._picks_since_check >= self.check_every_picks)):
            self._check_due = "periodic"
        return Situation(holding=self.holding(), at_home=self.at_home(), robot_stopped=stopped if robot_known else None,
                         robot_known=robot_known, timed_blocked=timed, auto=self.mode == "auto" or self._home_request,
                         request=request, gripper_known=g is not None, check_due=self._check_due,
                         recalibrate_due=self._recalibrate_due, movement_busy=self.movement_busy())

    def movement_busy(self) -> bool:
        """Does the movement server run a goal this controller did not send (from its status
        array, at most 2 s old: a dead server's last one does not count)?"""
        m, received = self._movement_status
        if m is None or time.time() - received > 2.0:
            return False
        own = set(self._own_goals)
        return any(st.status in (GoalStatus.PENDING, GoalStatus.ACTIVE, GoalStatus.PREEMPTING, GoalStatus.RECALLING)
                   and st.goal_id.id not in own for st in m.status_list)

    def _worker(self):
        next_param, last = 0.0, None
        while not rospy.is_shutdown():
            time.sleep(0.02)
            if time.time() >= next_param:  # the movement server learns the closing time from each close
                next_param = time.time() + 1.0
                self._refresh_closing_time()
                self._update_image_sub()
            try:
                self._turn()
            except Exception as e:  # noqa: BLE001  (one turn's failure must not end the worker)
                rospy.logerr("controller: %s: %s", type(e).__name__, e)
                self.cycle.stop(f"internal error: {e}", rospy.get_time())
                self.mode = "manual"
                time.sleep(1.0)
            if (self.state, self.message, self.log.error) != last:
                last = (self.state, self.message, self.log.error)
                self._publish_status()

    def _turn(self):
        """One turn of the pick cycle: decide (cycle.py), then carry the step out."""
        if self._movement_restarted:
            # a goal sent before this client's goal topic has connected to the new server is lost
            if not self.move.wait_for_server(rospy.Duration(2.0)):
                self.message = "the movement server restarted: waiting for its goal topic to connect"
                return
            self._movement_restarted = False
            self.cycle.restarted()
        s = self.situation()
        d = self.cycle.decide(s, rospy.get_time())
        if d.step == Step.WAIT:
            if self.cycle.state == State.STOPPED and self.mode == "auto":
                self.mode = "manual"
            if self.message != d.reason:
                self.message = d.reason
                if d.reason:
                    rospy.loginfo_throttle(5, "controller: %s", d.reason)
            time.sleep(0.1)
            return
        if d.step == Step.PLACE_HELD:
            rospy.logwarn("controller: %s (gap %s)", d.reason,
                          f"{1000 * self.finger_gap():.1f} mm" if self.finger_gap() is not None else "unknown")
            self.message = d.reason
            self._publish_status()
            res = self._place()
            ok = res is not None and res.success
            cause = "" if ok else (res.cause if res is not None and res.cause else "place")
            when = "at start (a restart during a pick)" if "restart" in d.reason else "after a failed pick"
            self._event("note", None, ok, cause, f"placed a bottle held {when}" if ok else
                        f"could not place the bottle held {when}: {res.reason if res else 'no result'}")
            self.cycle.done(Step.PLACE_HELD, ok, cause, res.reason if res is not None else "no result", rospy.get_time())
            return
        if d.step == Step.CHECK:
            self._run_check()
            return
        if d.step == Step.RECALIBRATE:
            self._run_recalibration()
            return
        if d.step == Step.GO_HOME:
            self.message = d.reason
            self._publish_status()
            try:
                r = self._go_home()
                ok, why = r.success, r.message
            except rospy.ServiceException as e:
                ok, why = False, f"the movement server's go_home failed: {e}"
            with self._lock:
                self._home_request = False
            if not ok:
                rospy.logwarn("controller: go home failed: %s", why)
            self.cycle.done(Step.GO_HOME, ok, "robot" if not ok else "", why, rospy.get_time())
            if self.cycle.state == State.STOPPED:
                self.mode = "manual"
            self.message = "at the observation pose" if ok else self.cycle.stop_reason
            return
        # a pick: the operator's request, or auto mode's choice
        with self._lock:
            self._home_request = False
            tid, self._request = self._request, None
        chosen = None
        now = rospy.get_time()
        if tid is None:
            q = self.joints()
            reasons, passed = [], {}
            if self._adapt(now, q):  # moved to a new observation pose (or tried): look again from there
                self.cycle.done(Step.PICK, True, "", "a new observation pose", rospy.get_time())
                return
            with self._lock:
                chosen = auto_goal(self.perception, self.picker, now, q, self.rng, self._done, reasons=reasons,
                                   min_fresh_hits=self.min_fresh_hits, passed=passed,
                                   ledger=self.ledger, min_hits=self.min_hits)
            tid = chosen[0].id if chosen is not None else None
            passed.pop("attempted", None)
            if chosen is None:
                self.cycle.done(Step.PICK, True, "", "nothing to pick", rospy.get_time())
                summary = self.ledger.summary(rospy.get_time())
                if summary != self.passed_text:
                    if summary and summary.split(";")[1:] != self.passed_text.split(";")[1:]:
                        rospy.logwarn_throttle(30, "controller: %s", summary)
                    self.passed_text = summary
                    self._publish_status()
                if not reasons and passed:
                    rospy.loginfo_throttle(10, "controller: no bottle to choose; tracks passed over: %s" % ", ".join(
                        f"{n} {why}" for why, n in sorted(passed.items())))
                if reasons:  # bottles in view, none pickable: say why
                    rospy.logwarn_throttle(10, "controller: no tracked bottle can be picked now: %s", reasons[-1])
                    self.message = reasons[-1]
                    # each refusal planned a pick (ms) under the perception lock: do not spin on them
                    time.sleep(0.2)
                return
        self.ledger.attempted(rospy.get_time(), tid)
        self.passed_text = ""
        with self._lock:
            self._busy = True
            self._busy_spans = [sp for sp in self._busy_spans if sp[1] is None or sp[1] > rospy.get_time() - 120]
            self._busy_spans.append([rospy.get_time(), None])
        ok, cause, why = False, "internal", ""
        try:
            ok, cause, why = self._pick_and_place(tid, chosen[1] if chosen is not None else None,
                                                  now if chosen is not None else None)
        finally:
            with self._lock:
                self._busy = False
                self._target_goal = None
                self._busy_spans[-1][1] = rospy.get_time()
            self.target, self.progress = 0, 0
            self.cycle.done(Step.PICK, ok or cause not in ("robot",), cause, why, rospy.get_time())
            self._picks_since_check += 1
            if self.cycle.state == State.STOPPED:
                self.mode = "manual"  # a stop turns auto mode off, whoever saw it first
            self._publish_status()

    # ================================================================ the belt it sees
    def _adapt(self, now: float, q) -> bool:
        """Auto mode's setup from the measured belt (adapt.py): the strategy (strategy auto), the
        predictor's choice (prediction auto, logged), the observation pose (home_joints auto).
        True if this turn moved the arm (or tried to) to a new observation pose."""
        with self._lock:
            per = self.perception
            ready, belt = per.ready and per.fresh(now), per.belt
            pred = per.predictor
            tracks = [np.asarray(t.position, float) for t in per.confirmed() if t.last_seen == per.last_stamp]
        if getattr(pred, "changed", False):
            pred.changed = False
            rospy.loginfo("controller: prediction %s: %s", pred.choice, pred.reason)
            self._event("note", None, True, "setup", f"prediction {pred.choice}: {pred.reason}")
            self._publish_status()
        if not ready or belt is None or not belt.valid:
            return False
        speed = float(belt.speed)
        changed = False
        if self.strategy_param == "auto" and self.chooser.update(speed, self.picker.closing_time):
            with self._lock:
                self.picker.set_strategy(self.chooser.strategy)
            self.strategy = self.chooser.strategy
            changed = True
            rospy.loginfo("controller: strategy %s", self.chooser.reason)
            self._event("note", None, True, "setup", f"strategy {self.chooser.reason}")
        if self.strategy_param == "auto":
            self.strategy_reason = self.chooser.reason
        if not self.view_auto or not tracks:
            if changed:
                self._publish_status()
            return False
        T_tool0_cam = np.linalg.inv(self.kin_tool0.fk(self.mcfg.home_joints)) @ self.T_home_cam
        vp = self.view_plan
        if vp is None or changed or abs(speed - vp.speed) > self.view_replan * max(vp.speed, 1e-3):
            rate = self.camera_rate()
            if rate <= 0:
                return False
            p0 = np.mean(tracks, axis=0)
            t0 = time.perf_counter()
            try:
                vp = plan_view(self.picker, self.kin_tool0, self.q_default_home, T_tool0_cam, per.camera, per.lip_z,
                               p0, belt.velocity, rate, min_hits=self.min_hits_param, min_window=self.view_min_window,
                               max_tilt_deg=self.view_max_tilt, limits=self.limits)
            except ValueError as e:
                rospy.logwarn_throttle(30, "controller: no observation pose for this belt: %s", e)
                return False
            self.view_plan = vp
            self.view_text = vp.reason
            self.min_hits = vp.min_hits
            (rospy.loginfo if vp.ok else rospy.logwarn)("controller: observation pose for the measured belt (%.1f s to "
                                                        "plan): %s", time.perf_counter() - t0, vp.reason)
            self._event("note", None, vp.ok, "setup" if vp.ok else "camera", f"observation pose: {vp.reason}")
            if float(np.max(np.abs(vp.joints - np.asarray(self.mcfg.home_joints)))) > 0.005:
                self._view_due = vp
            self._publish_status()
        if self._view_due is None or self.mode != "auto":
            return False
        vp, self._view_due = self._view_due, None
        self.message = f"moving to the observation pose for {vp.speed:.2f} m/s ({vp.tilt_deg:g} deg upstream)"
        self._publish_status()
        try:
            r = self._set_home(joints=list(map(float, vp.joints)), name=f"observation pose for {vp.speed:.2f} m/s")
            ok, why = r.success, r.message
        except rospy.ServiceException as e:
            ok, why = False, f"the movement server's set_home failed: {e}"
        if ok:
            with self._lock:
                self.mcfg = dataclasses.replace(self.mcfg, home_joints=np.asarray(vp.joints, float))
                self.T_home_cam = self.kin_tool0.fk(self.mcfg.home_joints) @ T_tool0_cam
                self.checker.home = np.asarray(vp.joints, float)
            rospy.loginfo("controller: at the observation pose for %.3f m/s", vp.speed)
            self.message = f"at the observation pose for {vp.speed:.2f} m/s"
        else:
            rospy.logwarn("controller: could not move to the new observation pose (kept the old): %s", why)
            self.message = f"kept the observation pose: {why}"
        self._publish_status()
        return True

    # ================================================================ calibration
    def _run_check(self):
        trigger, self._check_due = self._check_due or "service", None
        self.message = f"checking the calibration ({trigger[:60]})"
        self._publish_status()
        try:
            res = self.checker.check(self.joints())
            ok, reason, verdict = res.ok, res.reason, res.verdict
        except Exception as e:  # noqa: BLE001  (a check that cannot run is a failed one, said so)
            res, ok, verdict = None, False, "error"
            reason = f"the check could not run: {type(e).__name__}: {e}"
        now = rospy.get_time()
        self.checks += 1
        self._last_check_time, self._picks_since_check = now, 0
        m = CalibrationCheck(ok=ok, verdict=verdict, trigger=trigger[:200], reason=reason, checks=self.checks,
                             recalibrations=self.recalibrations)
        if res is not None:
            m.translation_mm, m.rotation_deg, m.reproj_px = res.translation_mm, res.rotation_deg, res.reproj_px
            m.views = len(res.views)
        m.header.stamp = rospy.Time.now()
        self.pub_check.publish(m)
        self.calibration_text = (f"{verdict}: {m.translation_mm:.2f} mm, {m.rotation_deg:.3f} deg, {m.reproj_px:.2f} px"
                                 if res is not None else verdict)
        (rospy.loginfo if ok else rospy.logwarn)("controller: calibration check (%s): %s", trigger, reason)
        self._event("note", None, ok, "" if ok else "calibration", f"calibration check ({trigger}): {reason}")
        was_auto = self.mode == "auto"
        self.cycle.done(Step.CHECK, ok, "calibration", reason, now)
        if ok:
            self.drift.reset()
            if self._resume_auto_after_check:
                self._resume_auto_after_check = False
                self.mode = "auto"
                rospy.loginfo("controller: the calibration passes again: auto mode resumes")
        else:
            self.mode = "manual"
            if self.recalibrate_on_failure and verdict in ("handeye", "intrinsics"):
                self._recalibrate_due, self._recal_verdict = True, verdict
                self._resume_auto_after_check = self.resume_after_recalibration and (was_auto or
                                                                                   self._resume_auto_after_check)
        self.message = reason
        self._check_done.set()

    def _run_recalibration(self):
        self._recalibrate_due = False
        self.message = "recalibrating the camera (the arm moves through the calibration views)"
        self._publish_status()
        try:
            ok, msg = self.checker.recalibrate(self._recal_verdict)
        except Exception as e:  # noqa: BLE001
            ok, msg = False, f"the recalibration could not run: {type(e).__name__}: {e}"
        now = rospy.get_time()
        if ok:
            self.recalibrations += 1
            try:  # the new mount (republished by camera_mount_publisher): the camera's pose at home again
                time.sleep(0.5)
                self._camera_pose_at_home()
            except tf2_ros.TransformException as e:
                ok, msg = False, f"recalibrated, but the new mount is not in TF: {e}"
            with self._lock:  # tracks made through the old calibration do not continue
                self.perception = Perception(self.perception.camera, self.tcfg, self.frame)
            self.drift.reset()
            self._check_due = "after recalibration"
        (rospy.loginfo if ok else rospy.logwarn)("controller: recalibration: %s", msg)
        self._event("note", None, ok, "" if ok else "calibration", f"recalibration: {msg}")
        self.cycle.done(Step.RECALIBRATE, ok, "calibration", msg, now)
        self.message = msg
        if not ok:
            self._check_done.set()

    def _srv_check(self, _req):
        if self.robot_status()[0]:
            return TriggerResponse(success=False, message=f"robot: {self.robot_status()[0]}")
        self._check_done.clear()
        self._check_due = "service"
        if not self._check_done.wait(600):
            return TriggerResponse(success=False, message="the check did not run within 600 s")
        last = self.checker.last
        return TriggerResponse(success=bool(last and last.ok), message=last.reason if last else self.message)

    def _srv_recalibrate(self, _req):
        if self.robot_status()[0]:
            return TriggerResponse(success=False, message=f"robot: {self.robot_status()[0]}")
        self._check_done.clear()
        last = self.checker.last
        self._recal_verdict = last.verdict if last is not None and last.verdict == "intrinsics" else "handeye"
        self._recalibrate_due = True
        if not self._check_done.wait(1800):  # the recalibration, then its check
            return TriggerResponse(success=False, message="the recalibration did not end within 1800 s")
        last = self.checker.last
        return TriggerResponse(success=bool(last and last.ok), message=last.reason if last else self.message)

    def _event(self, kind, goal, success=False, cause="", reason="", track_id=None, stamp=None, seen=None, **extra):
        """One pick event to ~pick_events and the pick log: about the current target (or
        `track_id`), stamped now (or `stamp`, sim s); its predicted lip and time from `goal`, or
        from `seen` = (position, time) where there is no goal (a bottle that passed)."""
        tid = self.target if track_id is None else track_id
        e = PickEvent(attempt=self.attempts, track_id=tid, event=kind, success=success, cause=cause, reason=reason)
        e.header.stamp = rospy.Time.now() if stamp is None else rospy.Time.from_sec(stamp)
        e.header.frame_id = self.frame
        row = dict(attempt=self.attempts, track_id=tid, success=success, cause=cause, reason=reason,
                   frame=self.frame, **extra)
        if goal is not None:
            e.predicted = Point(*map(float, goal.lip))
            e.predicted_time, e.horizon, e.close_gripper_time = goal.arrival, goal.horizon, goal.close_gripper_time
            row.update(strategy=goal.strategy, pred_x=float(goal.lip[0]), pred_y=float(goal.lip[1]),
                       pred_z=float(goal.lip[2]), predicted_time=float(goal.arrival), horizon=float(goal.horizon),
                       close_gripper_time=float(goal.close_gripper_time), predictor=goal.method)
        elif seen is not None:
            (x, y, z), when = map(float, seen[0]), float(seen[1])
            e.predicted, e.predicted_time = Point(x, y, z), when
            row.update(pred_x=x, pred_y=y, pred_z=z, predicted_time=when)
        self._log(kind, e.header.stamp.to_sec(), **row)  # logged first: a published event is a kept row
        self.pub_events.publish(e)

    @staticmethod
    def _reached(res) -> float:
        """The pick's sim time at the grasp pose (the movement result's target_reached_time; nan
        where it never got there)."""
        t = res.target_reached_time if res is not None else 0.0
        return t if t > 0 else math.nan

    @staticmethod
    def _cause(res) -> str:
        """What stopped a movement goal: the server's cause (movement.py), else read from its reason."""
        if res is None:
            return "grasp"
        if res.cause:
            return {"invalid": "reach"}.get(res.cause, res.cause)
        reason = res.reason
        return "timing" if ("max_duration" in reason or "too soon" in reason or "after the gripper" in reason) else \
            "reach" if ("reach" in reason or "collides" in reason) else "grasp"

    def _pick_and_place(self, tid: int, goal=None, now: Optional[float] = None):
        """Pick track `tid` (with `goal` made at sim time `now` already, in auto mode) and place it.
        Returns (ok, cause, reason)."""
        self.target, self.progress, self.message = tid, 0, ""
        with self._lock:
            self._done.add(tid)
            if goal is None:
                now, q = rospy.get_time(), self.joints()
                track = self.perception.track(tid)
                if track is None:
                    return False, "prediction", f"track {tid} is gone"
                try:
                    goal = self.picker.goal(self.perception, track, now, q)
                except NoGoal as e:
                    self.attempts += 1
                    self._event("result", None, False, e.cause, str(e))
                    self.message = str(e)
                    return False, e.cause, str(e)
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
            cause = self._cause(res)
            if self.holding():  # whatever the pick says, a held bottle goes into the bin, never back on the belt
                rospy.logwarn("controller: the pick of bottle %d failed (%s) but the gripper holds something: "
                              "placing it", tid, reason)
                if self.robot_status()[0] is None:
                    self._place()
            self._event("result", goal, False, cause, reason, target_reached=self._reached(res))
            self.message = self.cycle.stop_reason if self.cycle.state == State.STOPPED else reason
            return False, cause, reason
        reached = self._reached(res)
        self.cycle.placing(rospy.get_time())
        self._publish_status()
        res = self._place()
        ok = res is not None and res.success
        if ok:
            self.successes += 1
        cause = "" if ok else (res.cause if res is not None and res.cause == "robot" else "place")
        self._event("result", goal, ok, cause, "" if ok else (res.reason if res else "no result"), target_reached=reached)
        self.message = self.cycle.stop_reason if self.cycle.state == State.STOPPED else "placed" if ok else "place failed"
        return ok, cause, "" if ok else (res.reason if res else "no result")

    def _place(self):
        frame, xyz = self.place
        return self._send(MovementGoal(frame_id=frame, x=xyz[0], y=xyz[1], z=xyz[2], pick=False, max_duration=10.0))

    def _send(self, goal, timeout: float = 120.0):
        """Send a movement goal and wait for its result (a sim-time deadline and a wall one)."""
        def fb(f):
            self.progress = f.progress
            self._publish_status()

        self.move.send_goal(goal, feedback_cb=fb)
        self._own_goals.append(self.move.gh.comm_state_machine.action_goal.goal_id.id)
        w0, t0 = time.time(), rospy.get_time()
        while not rospy.is_shutdown():
            # done with its result received (get_state() turns terminal before the result arrives)
            if self.move.simple_state == actionlib.SimpleGoalState.DONE:
                break
            if time.time() - w0 > 10 * timeout or rospy.get_time() - t0 > timeout:
                self.move.cancel_goal()
                return None
            time.sleep(0.01)
        return self.move.get_result()

    # ================================================================ outputs
    def _publish_status(self):
        stopped, timed, scaling, running = self.robot_status()
        s = ControllerStatus(mode=self.mode, state=self.state, target_id=self.target, progress=int(self.progress),
                             message=self.message, attempts=self.attempts, successes=self.successes,
                             strategy=self.strategy, robot_ok=stopped is None, robot=stopped or timed or "running",
                             speed_scaling=scaling, holding=bool(self.holding()),
                             calibration=getattr(self, "calibration_text", ""), setup=self.setup_text(),
                             passed=getattr(self, "passed_text", ""), pick_log=self.log.error or "",
                             drift=self.drift_text())
        s.header.stamp = rospy.Time.now()
        self.pub_status.publish(s)

    def drift_text(self) -> str:
        """What the drift monitor between checks watches (~status.drift; the panel)."""
        if not getattr(self, "drift_on", False):
            return "off (~drift_monitor false)"
        return self.drift.describe()

    def setup_text(self) -> str:
        """What the controller chose from the belt it sees, and why (~status.setup; the panel)."""
        parts = []
        if getattr(self, "strategy_reason", ""):
            parts.append(f"strategy {self.strategy_reason}")
        pred = getattr(getattr(self, "perception", None), "predictor", None)
        if pred is not None:
            parts.append(f"prediction {pred.choice}: {pred.reason}" if hasattr(pred, "choice") else
                         f"prediction {pred.name} (tracking.yaml)")
        if getattr(self, "view_text", ""):
            parts.append(self.view_text)
        return "; ".join(parts)

    def _publish_tracks(self, d: LipDetections, T_base_cam, tracks, latency, received: float = 0.0):
        cam = self.perception.camera
        # the stages' wall clocks: the detector's (0 where it did not measure them) and ours
        msg = TrackedBottleArray(header=d.header, perception_latency=latency, image_received=d.received,
                                 detections_sent=d.sent, detections_received=received)
        msg.header.frame_id = self.frame
        shown = []
        for t in tracks:
            if t.id < 0:
                continue
            off = self.perception.off_plane(t) is not None
            uv = (math.nan, math.nan)
            if t.last_seen == d.header.stamp.to_sec():
                px, front = cam.project(t.position[None], T_base_cam)
                if front[0]:
                    uv = (float(px[0, 0]), float(px[0, 1]))
                    shown.append((t.id, uv, off))
            v = t.velocity
            msg.bottles.append(TrackedBottle(id=t.id, confirmed=t.confirmed, position=Point(*map(float, t.position)),
                                             velocity=Vector3(*[float(x) if np.isfinite(x) else 0.0 for x in v]),
                                             last_seen=t.last_seen, u=float(uv[0]), v=float(uv[1]), hits=t.hits,
                                             off_plane=off))
        msg.sent = time.time()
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
        for tid, (u, v), off in shown:
            colour = (255, 60, 60) if tid == self.target else (150, 150, 150) if off else (60, 255, 60)
            cv2.putText(img, f"{tid} fallen?" if off else str(tid), (int(u) + 7, int(v) - 7), cv2.FONT_HERSHEY_SIMPLEX,
                        0.5, colour, 1, cv2.LINE_AA)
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
            m.color = (ColorRGBA(1.0, 0.3, 0.3, 0.9) if b.id == self.target else ColorRGBA(0.6, 0.6, 0.6, 0.8)
                       if b.off_plane else ColorRGBA(0.3, 1.0, 0.3, 0.8))
            arr.markers.append(m)
            t = Marker(type=Marker.TEXT_VIEW_FACING, action=Marker.ADD, ns="track_ids", id=b.id,
                       text=f"{b.id} fallen?" if b.off_plane else str(b.id))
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
