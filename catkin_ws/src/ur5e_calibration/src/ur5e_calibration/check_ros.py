"""The calibration health check and the recalibration on the station (ROS adapter of health.py);
the controller node owns one and runs it between picks (cycle.py's CHECK and RECALIBRATE steps).

check(): the arm goes to `views` check poses above the ChArUco board (the movement server's
~move_to_joints: collision-checked, refused while the robot is stopped), the camera's frame
after each arrival gives the board's pose (the calibrated intrinsics of camera_info), TF at the
frame's stamp the flange's; health.check compares them with the mount in use (TF flange ->
camera) and the board's reference (the mount file's board_in_base, or where its report's views
put it); then the arm goes home.

recalibrate(verdict): runs the calibration routine (ur5e_calibration calibrate_node: the
intrinsic one first when the lens changed, then the hand-eye) into a new file; when it succeeds,
the old file is kept as a backup (<file>.bak-<UTC time>), the new one installed, the camera's
TF publisher told to reload (camera_mount_publisher/reload) and, for new intrinsics, the camera
driver given them (its set_camera_info, as camera_info_manager offers). No node restarts.
"""
from __future__ import annotations

import datetime
import os
import shutil
import subprocess
import time
from typing import Callable, Optional

import numpy as np
import rospy
import tf2_ros
from cv_bridge import CvBridge
from sensor_msgs.msg import CameraInfo
from sensor_msgs.srv import SetCameraInfo
from std_srvs.srv import Trigger
from ur5e_station_msgs.srv import MoveToJoints

from ur5e_motion.ros.conversions import transform_matrix
from ur5e_motion.share import share

from . import boards as B
from . import handeye as HE
from . import health as H
from .viewpoints import board_viewpoints


class CalibrationChecker:
    """Args:
        params: the node's PrivateParams (keys under calibration_*).
        tf: the node's tf2 buffer; frame_after(stamp, timeout): the first camera Image at or after
            a sim time (or None); camera_info(): the newest CameraInfo; kin_tool0: the arm's
            kinematics without a tool (tool0 in base); limits: planning limits; home_joints.
    """

    def __init__(self, params, tf: tf2_ros.Buffer, frame_after: Callable, camera_info: Callable, kin_tool0, limits,
                 home_joints, camera_frame: str, base_frame: str = "base", flange_frame: str = "tool0"):
        p = params
        self.tf, self.frame_after, self.camera_info = tf, frame_after, camera_info
        self.kin, self.limits, self.home = kin_tool0, limits, np.asarray(home_joints, float)
        self.camera_frame, self.base, self.flange = camera_frame, base_frame, flange_frame
        self.mount_file = os.path.expanduser(p("camera_mount_file", share("ur5e_station_description", "calibration",
                                                                           "camera_mount.yaml"), str))
        self.intrinsics_file = os.path.expanduser(p("camera_intrinsics_file", share(
            "ur5e_station_description", "calibration", "wrist_camera.yaml"), str))
        self.thresholds = H.Thresholds(p("check_max_mm", 1.0, float), p("check_max_deg", 0.25, float),
                                       p("check_max_reproj_px", 1.0, float), p("check_min_views", 2, int))
        self.n_views = p("check_views", 3, int)
        self.settle = p("check_settle", 0.4, float)  # s of sim time at a pose before its frame counts
        self.recal_views = p("recalibration_views", 20, int)
        self.board = B.load(p("boards_file", "", str))["_charuco"]
        self.set_camera_info_service = p("set_camera_info_service", "ur5e/camera/set_camera_info", str)
        self.reload_service = p("camera_mount_reload_service", "camera_mount_publisher/reload", str)
        self.move = rospy.ServiceProxy(p("move_to_joints_service", "movement/move_to_joints", str), MoveToJoints)
        self.go_home = rospy.ServiceProxy(p("go_home_service", "movement/go_home", str), Trigger)
        self.T_world_board = None    # the board in the description (to aim the check poses)
        self.T_base_board = None     # the board's reference (where the calibration found it)
        self.last: Optional[H.HealthResult] = None
        self.bridge = CvBridge()

    # ---------------------------------------------------------------- the reference
    def _T(self, a: str, b: str, stamp=rospy.Time(0), timeout: float = 2.0) -> np.ndarray:
        return transform_matrix(self.tf.lookup_transform(a, b, stamp, rospy.Duration(timeout)))

    def reference(self, K: np.ndarray, D: np.ndarray):
        """(T_flange_cam in use, T_base_board): the mount from TF (what every node uses), the
        board from the mount file (or its report's views, or, last, the description's board)."""
        X = self._T(self.flange, self.camera_frame)
        if self.T_base_board is None:
            _, Bb = H.load_mount(self.mount_file)
            if Bb is None:
                npz = os.path.splitext(self.mount_file)[0] + "_report_data.npz"
                try:
                    Bb = H.board_from_report(npz, K, D, X)
                    rospy.loginfo("calibration check: the board's reference from %s", npz)
                except (OSError, ValueError) as e:
                    Bb = self._T(self.base, "charuco_board")
                    rospy.logwarn("calibration check: no board reference in %s (%s): the description's board is used",
                                  self.mount_file, e)
            self.T_base_board = Bb
        return X, self.T_base_board

    def poses(self, X: np.ndarray, seed_q) -> list:
        """Check poses: the camera 0.30-0.34 m from the board, tilted up to 20 degrees, as joints."""
        if self.T_world_board is None:
            self.T_world_board = self._T("world", "charuco_board", timeout=10.0)
        T_base_world = self._T(self.base, "world")
        size = (self.board.squares_x * self.board.square, self.board.squares_y * self.board.square)
        out, q = [], np.asarray(seed_q, float)
        for T_cam in board_viewpoints(self.T_world_board, size, 3 * self.n_views, seed=11, distance=(0.30, 0.34),
                                      max_tilt_deg=20.0, aim_offset=0.15):
            try:
                q = self.kin.ik_best(T_base_world @ T_cam @ np.linalg.inv(X), q, self.limits)
            except Exception:  # noqa: BLE001  (unreachable: the next candidate)
                continue
            out.append(q)
            if len(out) >= self.n_views:
                break
        return out

    # ---------------------------------------------------------------- the check
    def check(self, q_now) -> H.HealthResult:
        """Run the check (the arm moves); the result, also kept as `last`."""
        info: CameraInfo = self.camera_info()
        K, D = np.asarray(info.K, float).reshape(3, 3), np.asarray(info.D, float)
        X, Bb = self.reference(K, D)
        views = []
        try:
            for i, q in enumerate(self.poses(X, q_now)):
                r = self.move(joints=list(map(float, q)), name=f"calibration check view {i}")
                if not r.success:
                    rospy.logwarn("calibration check: view %d not reached: %s", i, r.message)
                    continue
                img = self.frame_after(rospy.get_time() + self.settle, 20.0)
                if img is None:
                    continue
                gray = self.bridge.imgmsg_to_cv2(img, "mono8")
                got = HE.board_pose(gray, self.board.board(), K, D)
                T_bf = self._T(self.base, self.flange, img.header.stamp, 1.0)
                views.append(H.CheckView(f"view_{i}", T_bf, got[0] if got else None, got[1] if got else np.nan,
                                         got[2] if got else 0))
        finally:
            try:
                self.go_home()
            except rospy.ServiceException as e:
                rospy.logwarn("calibration check: go home failed: %s", e)
        self.last = H.check(views, X, Bb, self.thresholds)
        return self.last

    # ---------------------------------------------------------------- recalibration
    def recalibrate(self, verdict: str) -> tuple:
        """(ok, message): the routine(s) run, the result installed and published."""
        modes = ["intrinsics", "handeye"] if verdict == "intrinsics" else ["handeye"]
        for mode in modes:
            target = self.intrinsics_file if mode == "intrinsics" else self.mount_file
            tmp = target + ".new"
            cmd = ["rosrun", "ur5e_calibration", "calibrate_node", "__name:=recalibration", f"_mode:={mode}",
                   f"_output:={tmp}", f"_views:={self.recal_views}", f"_min_views:={min(12, self.recal_views)}",
                   f"_intrinsics_file:={self.intrinsics_file}", f"_report:={os.path.splitext(tmp)[0]}_report.yaml",
                   f"_camera_frame_out:={self.camera_frame}"]
            rospy.loginfo("calibration: recalibrating (%s): %s", mode, " ".join(cmd))
            w0 = time.time()
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0 or not os.path.exists(tmp):
                tail = (r.stdout + r.stderr).strip().splitlines()[-3:]
                return False, f"the {mode} calibration failed (kept the old one): {' | '.join(tail)}"
            self._install(tmp, target)
            if mode == "intrinsics":
                why = self._send_camera_info(target)
                if why:
                    return False, why
            rospy.loginfo("calibration: %s recalibrated in %.0f s (wall)", mode, time.time() - w0)
        try:
            r = rospy.ServiceProxy(self.reload_service, Trigger)()
            if not r.success:
                return False, f"the camera's TF publisher did not reload the new mount: {r.message}"
        except (rospy.ServiceException, rospy.ROSException) as e:
            return False, f"the camera's TF publisher cannot be told ({self.reload_service}): {e}"
        self.T_base_board = None   # the new file's reference
        return True, f"recalibrated ({', '.join(modes)}); the old calibration kept beside it"

    @staticmethod
    def _install(tmp: str, target: str):
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        if os.path.exists(target):
            shutil.copy2(target, f"{target}.bak-{stamp}")
        os.replace(tmp, target)
        for suffix in ("_report.yaml", "_report_data.npz"):
            src = os.path.splitext(tmp)[0] + suffix
            if os.path.exists(src):
                dst = os.path.splitext(target)[0] + suffix
                if os.path.exists(dst):
                    shutil.copy2(dst, f"{dst}.bak-{stamp}")
                os.replace(src, dst)

    def _send_camera_info(self, path: str) -> Optional[str]:
        from .intrinsics import camera_info_from_yaml

        try:
            info = camera_info_from_yaml(path)
            r = rospy.ServiceProxy(self.set_camera_info_service, SetCameraInfo)(camera_info=info)
        except (rospy.ServiceException, rospy.ROSException, OSError, ValueError) as e:
            return f"the camera driver did not take the new intrinsics ({self.set_camera_info_service}): {e}"
        return None if r.success else f"the camera driver refused the new intrinsics: {r.status_message}"
