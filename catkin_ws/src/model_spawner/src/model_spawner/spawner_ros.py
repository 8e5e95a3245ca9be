"""ROS adapter of the bottle spawner (simulator side: it reads the simulator's ground truth).

Parameters (private): spacing, spacing_jitter, lateral_jitter (m), colors ('random', a colour
name or a list), seed, spawn_s (m along the path; default 0.08 m after the start), max_bottles
(0: unlimited), rate (Hz, sim time), bottle (dict of model_spawner.bottle.BottleSpec fields),
belt/shape, belt/length, belt/radius (the same values the simulator and xacro get), layout_file
(the station layout, for the belt's width).
Uses: sim/ground_truth, sim/spawn_bottle, TF world -> conveyor_link.
"""
from __future__ import annotations

import math
import threading

import rospkg
import rospy
import tf2_ros
import yaml
from geometry_msgs.msg import Point, Pose, Quaternion
from std_msgs.msg import ColorRGBA
from ur5e_station_msgs.msg import BottleState, BottleStateArray
from ur5e_station_msgs.srv import SpawnBottle, SpawnBottleRequest

from conveyor_belt_description.path import BeltPath

from .bottle import BottleSpec, bottle_urdf
from .spawner import SpawnConfig, SpawnPlanner, TruthGate


class SpawnerNode:
    def __init__(self):
        g = lambda n, d: rospy.get_param("~" + n, d)  # noqa: E731
        self.cfg = SpawnConfig(spacing=float(g("spacing", 0.10)), spacing_jitter=float(g("spacing_jitter", 0.0)),
                               lateral_jitter=float(g("lateral_jitter", 0.02)), colors=g("colors", "random"),
                               seed=int(g("seed", 1)), spawn_s=g("spawn_s", None),
                               max_bottles=int(g("max_bottles", 0)))
        self.spec = BottleSpec.from_dict(g("bottle", {}))
        self.urdf = bottle_urdf(self.spec)
        self.rate = float(g("rate", 20.0))
        self.max_truth_age = float(g("max_truth_age", 5.0))  # s: older ground truth is not used
        self.world_frame = g("world_frame", "world")
        self.conveyor_frame = g("conveyor_frame", g("prefix", "") + "conveyor_link")
        tf_buf = tf2_ros.Buffer()
        self._tf = tf2_ros.TransformListener(tf_buf)
        tfm = tf_buf.lookup_transform(self.world_frame, self.conveyor_frame, rospy.Time(0), rospy.Duration(30.0))
        tr, rq = tfm.transform.translation, tfm.transform.rotation
        yaw = math.atan2(2 * (rq.w * rq.z + rq.x * rq.y), 1 - 2 * (rq.y * rq.y + rq.z * rq.z))
        layout_file = g("layout_file", rospkg.RosPack().get_path("ur5e_station_description") + "/config/layout.yaml")
        with open(layout_file) as f:
            width = yaml.safe_load(f)["conveyor"]["width"]
        self.path = BeltPath(g("belt/shape", "straight"), float(g("belt/length", 2.0)), float(g("belt/width", width)),
                             float(g("belt/radius", 0.6)), [tr.x, tr.y, tr.z], yaw)
        self.planner = SpawnPlanner(self.cfg, self.path)
        self._lock = threading.Lock()
        self._positions = None
        self._gate = TruthGate(self.max_truth_age)  # truth newer than the last spawn, current
        rospy.Subscriber("sim/ground_truth", BottleStateArray, self._on_truth, queue_size=1)
        rospy.wait_for_service("sim/spawn_bottle", timeout=60.0)
        self._spawn = rospy.ServiceProxy("sim/spawn_bottle", SpawnBottle)
        rospy.loginfo("spawner: bottles every >= %.3f m (+%.3f), lateral +-%.3f m, colours %s, seed %d",
                      self.cfg.spacing, self.cfg.spacing_jitter, self.cfg.lateral_jitter,
                      self.cfg.colors if isinstance(self.cfg.colors, str) else f"{len(self.cfg.colors)} given",
                      self.cfg.seed)

    def _on_truth(self, msg: BottleStateArray):
        with self._lock:
            use, why = self._gate.check(msg.header.stamp.to_sec(), rospy.get_time())
        if not use:
            if why:  # not the simulator's current picture (a spawn would be misplaced)
                rospy.logwarn_throttle(5.0, "spawner: ignored %s", why)
            return
        if why:
            rospy.logwarn("spawner: %s", why)
        live = (BottleState.ON_BELT, BottleState.FREE, BottleState.FALLEN)
        pos = [((b.pose.position.x, b.pose.position.y, b.pose.position.z), (b.twist.linear.x, b.twist.linear.y))
               for b in msg.bottles if not b.removed and b.state in live
               and math.isfinite(b.pose.position.x) and math.isfinite(b.pose.position.y)
               and self.path.on_footprint((b.pose.position.x, b.pose.position.y, 0.0), margin=0.05)]
        with self._lock:
            self._positions = (msg.header.stamp.to_sec(), pos)

    def spin(self):
        r = rospy.Rate(self.rate)
        while not rospy.is_shutdown():
            with self._lock:
                seen, self._positions = self._positions, None
            s_new = None
            if seen is not None:
                # placed relative to the bottles as the ground truth saw them, at its stamp; the
                # simulator carries the new one on by the belt from then (SpawnBottle.stamp), so
                # the gap holds however late this loop or the service call runs
                s_new = self.planner.due([p for p, _v in seen[1]])
            if s_new is not None:
                p, q, rgba = self.planner.make(s_new)
                req = SpawnBottleRequest(name=f"bottle_{self.planner.count}", model_xml=self.urdf,
                                         pose=Pose(Point(*p), Quaternion(*q)), color=ColorRGBA(*rgba),
                                         match_belt_velocity=True, stamp=rospy.Time.from_sec(seen[0]),
                                         lip_diameter=self.spec.lip_diameter, height=self.spec.height)
                try:
                    res = self._spawn(req)
                    with self._lock:
                        self._gate.spawned(rospy.get_time())
                        self._positions = None
                    if not res.success:
                        rospy.logwarn("spawner: simulator refused a bottle: %s", res.message)
                except rospy.ServiceException as e:
                    rospy.logwarn("spawner: spawn call failed (%s); retrying", e)
            try:
                r.sleep()
            except rospy.ROSTimeMovedBackwardsException:
                pass
