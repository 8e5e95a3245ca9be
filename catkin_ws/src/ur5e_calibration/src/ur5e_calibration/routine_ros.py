"""The calibration routines as a ROS node: move the arm through viewpoints of a board, capture,
solve, check, write (or keep the last good calibration and say why).

~mode intrinsics: the checkerboard; result: camera_calibration_parsers yaml (~output).
~mode handeye:    the ChArUco board, with the intrinsics of ~intrinsics_file (default: the
                  intrinsic calibration's output); result: the flange -> camera_optical transform
                  (~output), published by station.launch as the camera's TF.
Every view's outcome (found or skipped, and why) and residual is printed and written to ~report.
The arm moves through ur5e_motion's planner (collision-checked) and the arm's
FollowJointTrajectory action; the viewpoints are aimed using the nominal camera mount (the URDF's,
the prior) and the board's place in the station's description.
"""
from __future__ import annotations

import os
import threading
import time
from typing import List

import cv2
import numpy as np
import rospkg
import rospy
import tf2_ros
import yaml
from actionlib_msgs.msg import GoalStatus
from control_msgs.msg import FollowJointTrajectoryAction, FollowJointTrajectoryGoal
from cv_bridge import CvBridge
from sensor_msgs.msg import CameraInfo, Image, JointState

from ur5e_motion.collision import CollisionChecker
from ur5e_motion.config import CollisionConfig, MotionConfig, PlanningLimits, default_paths
from ur5e_motion.kinematics import JOINT_NAMES, UR5eKinematics
from ur5e_motion.planner import MotionPlanner
from ur5e_motion.ros.action_client import SimpleActionClient
from ur5e_motion.ros.conversions import joint_positions, trajectory_msg, transform_matrix
from ur5e_motion.share import share
from ur5e_motion.trajectory import PlanningError

from . import boards as B
from . import handeye as HE
from . import intrinsics as IN
from .errors import CalibrationError
from .viewpoints import board_viewpoints

# the station's calibration lives with its description (station.launch reads it from there)
DEFAULT_INTRINSICS = share("ur5e_station_description", "calibration", "wrist_camera.yaml")
DEFAULT_MOUNT = share("ur5e_station_description", "calibration", "camera_mount.yaml")


class CalibrationRoutine:
    def __init__(self):
        g = lambda n, d: rospy.get_param("~" + n, d)  # noqa: E731
        self.mode = g("mode", "intrinsics")
        if self.mode not in ("intrinsics", "handeye"):
            raise CalibrationError(f"~mode must be intrinsics or handeye, got {self.mode!r}")
        self.n_views = int(g("views", 20))
        self.seed = int(g("seed", 0))
        self.min_views = int(g("min_views", min(12, self.n_views)))
        self.output = os.path.expanduser(g("output", DEFAULT_INTRINSICS if self.mode == "intrinsics" else DEFAULT_MOUNT))
        self.report_path = os.path.expanduser(g("report", os.path.splitext(self.output)[0] + "_report.yaml"))
        self.settle = float(g("settle", 0.3))
        self.max_rms = float(g("max_rms", 0.5))
        self.robot_rms_ratio = float(g("robot_rms_ratio", 1.5))  # robot-aided fit accepted up to this x the free RMS
        self.intrinsics_file = os.path.expanduser(g("intrinsics_file", DEFAULT_INTRINSICS))
        self.flange = g("flange_frame", "tool0")
        self.base = g("base_frame", "base")
        self.child = g("camera_frame_out", "camera_optical_frame_calibrated")
        self.nominal_cam = g("nominal_camera_frame", "camera_optical_frame")
        self.boards = B.load(g("boards_file", B.boards_yaml()))
        paths = default_paths()
        self.cfg = MotionConfig.from_yaml(paths["motion"], paths["gripper"])
        self.limits = PlanningLimits.from_yaml(paths["planning_limits"], paths["hardware_limits"])
        self.bridge = CvBridge()
        self.tf = tf2_ros.Buffer(rospy.Duration(120))
        self._tfl = tf2_ros.TransformListener(self.tf)
        T = lambda a, b: transform_matrix(self.tf.lookup_transform(a, b, rospy.Time(0), rospy.Duration(30)))  # noqa: E731
        self.T_world_base = T("world", self.base)
        T_flange_nominal = T(self.flange, self.nominal_cam)
        self.kin_cam = UR5eKinematics.from_yaml(paths["kinematics"], tool=T_flange_nominal)
        urdf = rospy.get_param("/robot_description")
        checker = CollisionChecker(urdf, CollisionConfig.from_yaml(paths["collision"]), rospkg.RosPack().get_path,
                                   margin=self.cfg.collision_margin)
        kin_tcp = UR5eKinematics.from_yaml(paths["kinematics"], tool=self.cfg.tool_transform())
        self.planner = MotionPlanner(kin_tcp, self.limits, self.cfg, self.T_world_base, checker)
        board_link = "checkerboard" if self.mode == "intrinsics" else "charuco_board"
        self.T_world_board = T("world", board_link)
        self._lock = threading.Lock()
        self._js = None
        self._images: List[Image] = []
        rospy.Subscriber("joint_states", JointState, self._on_js, queue_size=5)
        rospy.Subscriber(g("image_topic", "ur5e/camera/image_raw"), Image, self._on_image, queue_size=3, buff_size=2 ** 24)
        self.arm = SimpleActionClient(g("arm_action", "scaled_pos_joint_traj_controller/follow_joint_trajectory"),
                                                FollowJointTrajectoryAction)
        if not self.arm.wait_for_server(rospy.Duration(60)):
            raise CalibrationError("no arm action server")
        self.info = rospy.wait_for_message(g("camera_info_topic", "ur5e/camera/camera_info"), CameraInfo, timeout=60)

    # ---------------------------------------------------------------- plumbing
    def _on_js(self, m):
        with self._lock:
            self._js = m

    def _on_image(self, m):
        with self._lock:
            self._images.append(m)
            del self._images[:-3]

    def joints(self):
        w0 = time.time()
        while True:
            with self._lock:
                m = self._js
            if m is not None:
                return joint_positions(m, JOINT_NAMES)
            if time.time() - w0 > 10:
                raise CalibrationError("no joint_states")
            time.sleep(0.05)

    def move(self, q):
        tr = self.planner.move_joints(self.joints(), q, "view", gap=self.cfg.gripper_open_gap,
                                      velocity_scaling=0.5, acceleration_scaling=0.5)
        self.arm.send_goal(FollowJointTrajectoryGoal(trajectory=trajectory_msg(tr, JOINT_NAMES)))
        if not self.arm.wait_for_result(rospy.Duration(tr.duration + 20)) or self.arm.get_state() != GoalStatus.SUCCEEDED:
            raise PlanningError(f"the arm did not reach the view ({GoalStatus.to_string(self.arm.get_state())})")

    def frame_after(self, t: float, timeout: float = 20.0) -> Image:
        """The first image taken at or after sim time t."""
        w0 = time.time()
        while time.time() - w0 < timeout:
            with self._lock:
                for m in self._images:
                    if m.header.stamp.to_sec() >= t:
                        return m
            time.sleep(0.01)
        raise CalibrationError("no camera frame")

    # ---------------------------------------------------------------- the routine
    def run(self) -> bool:
        cb, ch = self.boards["_checkerboard"], self.boards["_charuco"]
        size = (cb.squares_x * cb.square, cb.squares_y * cb.square) if self.mode == "intrinsics" else \
            (ch.squares_x * ch.square, ch.squares_y * ch.square)
        # twice as many candidates as views: unreachable or colliding ones are skipped, and the
        # routine stops once `views` views have the board
        poses = board_viewpoints(self.T_world_board, size, 2 * self.n_views, self.seed,
                                 distance=(0.32, 0.50), aim_offset=0.6 if self.mode == "intrinsics" else 0.3)
        home = self.joints()
        report = {"mode": self.mode, "views_planned": self.n_views, "views": {}}
        int_views: List[IN.View] = []
        he_views: List[HE.BoardView] = []
        data = {}  # every view's observations, saved beside the report (re-solve offline)
        if self.mode == "handeye":
            K, D = self._intrinsics()
        T_base_world = np.linalg.inv(self.T_world_base)
        for k, T_cam in enumerate(poses):
            if len(int_views) + len(he_views) >= self.n_views:
                break
            name = f"view_{k:02d}"
            try:
                q = self.kin_cam.ik_best(T_base_world @ T_cam, self.joints(), self.limits)
                self.move(q)
            except Exception as e:  # unreachable, colliding, or the arm failed: skip the view
                self._say(report, name, f"skipped: {e}")
                continue
            t_arrive = rospy.get_time()
            img = self.frame_after(t_arrive + self.settle)
            gray = cv2.cvtColor(self.bridge.imgmsg_to_cv2(img, "rgb8"), cv2.COLOR_RGB2GRAY)
            if self.mode == "intrinsics":
                corners = IN.find_corners(gray, cb.pattern)
                if corners is None:
                    self._say(report, name, "skipped: checkerboard not found")
                    continue
                int_views.append(IN.View(name, corners, cb.object_points()))
                T_bf = self._flange(img, report, name, required=False)
                data[name] = {"object_points": cb.object_points(), "image_points": corners,
                              "T_base_flange": T_bf if T_bf is not None else np.full((4, 4), np.nan)}
                self._say(report, name, f"{len(corners)} corners")
            else:
                got = HE.board_observation(gray, ch.board(), K, D)
                if got is None:
                    self._say(report, name, "skipped: ChArUco board not found (fewer than 8 corners)")
                    continue
                T_cb, err, obj, uv = got
                T_bf = self._flange(img, report, name)
                if T_bf is None:
                    continue
                he_views.append(HE.BoardView(name, T_bf, T_cb, err, len(obj), obj, uv))
                data[name] = {"object_points": obj, "image_points": uv, "T_base_flange": T_bf}
                self._say(report, name, f"{len(obj)} corners, board reprojection {err:.3f} px")
        try:
            self.move(home)
        except Exception as e:
            rospy.logwarn("calibration: could not return to the start pose: %s", e)
        try:
            if self.mode == "intrinsics":
                res = IN.calibrate(int_views, (self.info.width, self.info.height))
                res = self._robot_aided(res, int_views, data, report)
                for n_, e in zip(res.names, res.per_view_rms):
                    report["views"][n_] += f"; residual {e:.3f} px"
                report["result"] = res.summary()
                self._print_result(report["result"])
                IN.check(res, int_views, self.min_views, self.max_rms)
                IN.write_camera_yaml(self.output, res)
            else:
                res = HE.solve(he_views, K, D)
                for n_, pv in res.per_view.items():
                    report["views"][n_] += f"; board off by {pv['board_offset_mm']:.2f} mm, {pv['board_rot_deg']:.3f} deg"
                report["result"] = {"method": res.method, "spread_mm": res.spread_mm, "spread_deg": res.spread_deg,
                                    "methods": res.per_method, "T_flange_camera": res.T_flange_cam.tolist()}
                self._print_result(report["result"])
                HE.check(res, he_views, self.min_views)
                HE.write_mount_yaml(self.output, res, self.flange, self.child)
            report["written"] = self.output
            rospy.loginfo("calibration: wrote %s", self.output)
            ok = True
        except CalibrationError as e:
            report["error"] = str(e)
            report["written"] = None
            rospy.logerr("calibration FAILED, the last good calibration (%s) is kept: %s", self.output, e)
            ok = False
        IN.atomic_yaml(self.report_path, report)
        rospy.loginfo("calibration: report in %s", self.report_path)
        if data:
            self._save_data(data)
        return ok

    def _robot_aided(self, res, views, data, report):
        """The robot-aided refinement of the intrinsics (IN.refine_with_flange_poses) where every
        view has its flange pose; kept if it fits about as well as the free-pose solution (a
        worse fit means the board moved or the flange poses do not belong to the images)."""
        T_bf = [data[v.name]["T_base_flange"] for v in views]
        if not all(np.all(np.isfinite(T)) for T in T_bf):
            report["robot_aided"] = "not used: flange poses missing"
            rospy.logwarn("calibration: some views lack a flange pose: intrinsics from calibrateCamera alone")
            return res
        try:
            ref = IN.refine_with_flange_poses(res, views, T_bf)
        except (CalibrationError, cv2.error, np.linalg.LinAlgError, ValueError) as e:
            report["robot_aided"] = f"not used: {e}"
            rospy.logwarn("calibration: robot-aided refinement failed (%s): intrinsics from calibrateCamera alone", e)
            return res
        limit = max(self.robot_rms_ratio * res.rms, res.rms + 0.05)
        report["robot_aided"] = {"rms_px": ref.rms, "free_pose_rms_px": res.rms, "limit_px": limit,
                                 "used": bool(ref.rms <= limit)}
        if ref.rms > limit:
            rospy.logwarn("calibration: the robot-aided fit (RMS %.3f px) is worse than the free-pose fit allows "
                          "(%.3f px): did the board move? Intrinsics from calibrateCamera alone", ref.rms, limit)
            return res
        report["robot_aided"]["views_left_out"] = list(ref.dropped_views)
        for n in ref.dropped_views:
            report["views"][n] += "; left out of the robot-aided fit (its corners do not fit the robot's motion: " \
                                  "indexed a square off, or the board moved)"
            rospy.logwarn("calibration: %s left out of the robot-aided fit: its corners do not fit the robot's motion", n)
        rospy.loginfo("calibration: robot-aided refinement: RMS %.3f px (free poses %.3f px)", ref.rms, res.rms)
        return ref

    def _flange(self, img, report, name, required=True):
        """The flange's pose in the base at the image's stamp (4, 4), or None (said, if required)."""
        try:
            return transform_matrix(self.tf.lookup_transform(self.base, self.flange, img.header.stamp, rospy.Duration(2)))
        except tf2_ros.TransformException as e:
            if required:
                self._say(report, name, f"skipped: no flange pose at the image's stamp ({e})")
            return None

    def _save_data(self, data):
        """<report>_data.npz: per view, the board's object points, their pixels and the flange pose."""
        path = os.path.splitext(self.report_path)[0] + "_data.npz"
        arrays = {f"{n}/{k}": np.asarray(v) for n, d in data.items() for k, v in d.items()}
        tmp = path + ".tmp.npz"
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, path)
        rospy.loginfo("calibration: observations in %s", path)

    def _intrinsics(self):
        if os.path.exists(self.intrinsics_file):
            with open(self.intrinsics_file) as f:
                c = yaml.safe_load(f)
            rospy.loginfo("calibration: hand-eye with the intrinsics of %s", self.intrinsics_file)
            return (np.array(c["camera_matrix"]["data"], float).reshape(3, 3),
                    np.array(c["distortion_coefficients"]["data"], float))
        rospy.logwarn("calibration: %s missing: hand-eye with the camera_info's intrinsics", self.intrinsics_file)
        return np.array(self.info.K).reshape(3, 3), np.array(self.info.D)

    def _say(self, report, name, text):
        report["views"][name] = text
        rospy.loginfo("calibration: %s: %s", name, text)

    def _print_result(self, r):
        rospy.loginfo("calibration result:\n%s", yaml.safe_dump(r, sort_keys=False))
