"""Message <-> numpy conversions for the simulation bridge (all in one place)."""
from __future__ import annotations

import numpy as np
import rospy
from geometry_msgs.msg import Point, Pose, Quaternion, Twist, Vector3
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import ColorRGBA

from .camera import CameraIntrinsics
from .trajectory import Waypoint


def stamp(t: float) -> rospy.Time:
    return rospy.Time.from_sec(t)


def rgb_to_image_msg(img: np.ndarray, t: float, frame_id: str) -> Image:
    """uint8 (h, w, 3) RGB -> sensor_msgs/Image rgb8 (no cv_bridge needed on this hot path)."""
    msg = Image()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(img.shape[0]), int(img.shape[1])
    msg.encoding = "rgb8"
    msg.is_bigendian = 0
    msg.step = msg.width * 3
    msg.data = img.tobytes()
    return msg


def camera_info_msg(intr: CameraIntrinsics, t: float, frame_id: str) -> CameraInfo:
    """CameraInfo of a calibration (what the camera claims, not the simulator's truth)."""
    m = CameraInfo()
    m.header.stamp = stamp(t)
    m.header.frame_id = frame_id
    m.width, m.height = intr.width, intr.height
    m.distortion_model = "plumb_bob"
    m.D = intr.D.tolist()
    m.K = intr.K.reshape(-1).tolist()
    m.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    m.P = [intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return m


def pose_msg(position, quat_xyzw) -> Pose:
    return Pose(Point(*map(float, position)), Quaternion(*map(float, quat_xyzw)))


def pose_to_arrays(p: Pose):
    return (np.array([p.position.x, p.position.y, p.position.z]),
            np.array([p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]))


def twist_msg(lin, ang) -> Twist:
    return Twist(Vector3(*map(float, lin)), Vector3(*map(float, ang)))


def color_msg(rgba) -> ColorRGBA:
    return ColorRGBA(*map(float, rgba))


def trajectory_waypoints(traj_msg, order):
    """JointTrajectory -> list of Waypoint with joints in `order` (index map from the msg).

    `order[i]` is the message column of controller joint i."""
    pts = []
    for p in traj_msg.points:
        def pick(arr):
            if len(arr) == 0:
                return None
            a = np.asarray(arr, float)
            if a.shape[0] != len(traj_msg.joint_names):
                return a  # wrong size: validate_points reports it
            return a[order]
        pts.append(Waypoint(p.time_from_start.to_sec(), pick(p.positions), pick(p.velocities),
                            pick(p.accelerations)))
    return pts
