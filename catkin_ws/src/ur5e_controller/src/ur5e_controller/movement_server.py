"""The movement action server (the original's, with MoveIt replaced by ur5e_motion).

Action `movement` (ur5e_station_msgs/Movement): move the TCP to a point and pick or place there.
  pick:  plan (joint-space approach above the point, straight descent to the grasp pose around
         the lip); fail fast if it takes longer than max_duration; execute through the arm's
         FollowJointTrajectory action; at close_gripper_time minus the gripper's closing time
         (measured from the gripper at start-up, then kept in step with every close and release
         the fingers make: closing_time.py) send the close through GripperCommand
         (close_gripper_time 0: close on arrival); then lift and go home. success: the gripper
         holds something (stalled on it, gap above hold_min_gap).
  pick, strategy "follow" (velocity vx, vy, vz of the lip at x, y, z at sim time point_time):
         intercept the bottle (the joint-space approach ends above it moving at its velocity;
         follow.mode match: wait ahead of it and accelerate), descend, close and lift while moving
         with it, decelerate (ur5e_motion.follow), then home; one stamped trajectory through the
         same FollowJointTrajectory action, timed to the bottle, grasping at point_time if the
         arm can be there by then and that plan works (else as soon as it can). The fingers come at
         follow.approach_gap (fully open if null) and the close is sent so that the pads touch
         the lip follow.contact_delay after the TCP reaches the grasp pose (the stroke left at the
         gripper's measured speed; fully open: sent at the grasp pose); the lift starts then
         plus follow.hold_margin. max_duration bounds the time to the grasp.
  place: plan to the point, execute, open (to release_gap), lift, home.
Feedback progress: 1 planned, 2 executing, 3 target reached, 4 gripper closed/opened, 5 moving home.
Invalid goals are rejected with a reason (also a close_gripper_time or point_time more than
~max_wait, 60 s, ahead: the arm would wait for ever); a new goal preempts the running one; cancel
stops the arm smoothly (the arm controller's own cancel) and ends the goal preempted. A cancel
stamped ahead of the clock counts as stamped now (see _ActionServer). joint_states with NaN or
mismatched lengths are ignored.

Params: ~learn_closing_time (default true), ~learn_from_release (default true); the closing time
in use is published as ~gripper_closing_time. ~home_joints: the observation pose (6 joint
positions, rad, as a yaml list; empty: motion.yaml's home_joints), where go home and every pick
and place end.
Topic ~follow_update (ur5e_station_msgs/MovementGoal, as a follow goal's fields): a corrected lip
for the follow being executed; before its descent it is replanned from the moving arm
(plan_follow from the commanded state at a trajectory sample send_lead ahead) and the new
trajectory, stamped there, takes over (the arm controller's trajectory replacement).
Also: service ~go_home (std_srvs/Trigger). Uses: joint_states, TF, the arm's and gripper's actions,
robot_description (collision model). Camera-free and ground-truth-free: it only moves the arm.
"""
from __future__ import annotations

import dataclasses
import math
import threading
import time
from typing import Optional

import actionlib
import numpy as np
import rospkg
import rospy
import tf2_ros
from actionlib import SimpleGoalState
from actionlib_msgs.msg import GoalID, GoalStatus
from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryGoal,
    GripperCommand,
    GripperCommandAction,
    GripperCommandGoal,
)
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger, TriggerResponse
from ur5e_station_msgs.msg import MovementAction, MovementFeedback, MovementGoal, MovementResult

from ur5e_motion.collision import CollisionChecker
from ur5e_motion.config import CollisionConfig, MotionConfig, PlanningLimits, default_paths
from ur5e_motion.errors import MotionError
from ur5e_motion.follow import FollowConfig, plan_follow
from ur5e_motion.kinematics import JOINT_NAMES, UR5eKinematics
from ur5e_motion.observation import parse_home_joints
from ur5e_motion.planner import MotionPlanner
from ur5e_motion.ros import conversions as cv
from ur5e_motion.ros.action_client import SimpleActionClient
from ur5e_motion.trajectory import PlanningError

from .closing_time import ClosingTimeLearner, stroke_speed


class Aborted(Exception):
    """Ends a goal with success=false and this reason."""


class Preempted(Exception):
    """The goal was cancelled or replaced."""


class _ActionServer(actionlib.ActionServer):
    """actionlib's ActionServer, except that a cancel request stamped ahead of the clock counts as
    stamped now: actionlib keeps the newest cancel stamp it has seen and cancels on arrival every
    later goal stamped before it, so one request stamped far ahead (garbage, a wrong clock) would
    refuse every goal for the rest of the run."""

    def internal_cancel_callback(self, goal_id):
        now = rospy.Time.now()
        if goal_id.stamp > now:
            rospy.logwarn_throttle(5.0, "movement: a cancel request is stamped %.3f s ahead of the clock: taken as now",
                                   (goal_id.stamp - now).to_sec())
            goal_id = GoalID(stamp=now, id=goal_id.id)
        super().internal_cancel_callback(goal_id)


class MovementServer:
    def __init__(self):
        g = lambda n, d: rospy.get_param("~" + n, d)  # noqa: E731
        paths = default_paths()
        self.cfg = MotionConfig.from_yaml(g("motion_config", paths["motion"]), g("gripper_config", paths["gripper"]))
        self.limits = PlanningLimits.from_yaml(g("planning_limits", paths["planning_limits"]),
                                               g("joint_limits", paths["hardware_limits"]))
        home = parse_home_joints(g("home_joints", ""), self.limits)  # another observation pose
        if home is not None:
            self.cfg = dataclasses.replace(self.cfg, home_joints=home)
        self.kin = UR5eKinematics.from_yaml(g("kinematics", paths["kinematics"]), tool=self.cfg.tool_transform())
        self.prefix = g("prefix", "")
        self.joint_names = [self.prefix + n for n in JOINT_NAMES]
        self.finger_joints = [self.prefix + n for n in g("finger_joints", ["left_finger_joint", "right_finger_joint"])]
        self.plan_frame = self.prefix + self.cfg.planning_frame
        self.poll = 0.002  # s (wall) between looks at the clock while executing

        self.tf = tf2_ros.Buffer()
        self._tfl = tf2_ros.TransformListener(self.tf)
        T_world_plan = cv.transform_matrix(self.tf.lookup_transform(
            g("world_frame", "world"), self.plan_frame, rospy.Time(0), rospy.Duration(30.0)))
        checker = None
        if g("check_collisions", True):
            urdf = rospy.get_param(g("robot_description_param", "/robot_description"))
            checker = CollisionChecker(urdf, CollisionConfig.from_yaml(g("collision_config", paths["collision"])),
                                       rospkg.RosPack().get_path, self.prefix, self.cfg.collision_margin)
        self.planner = MotionPlanner(self.kin, self.limits, self.cfg, T_world_plan, checker)
        self.follow_cfg = FollowConfig.from_yaml(g("motion_config", paths["motion"]))
        self.send_lead = float(g("send_lead", 0.05))  # s: a timed trajectory starts this long after it is sent
        self.lip_diameter = float(g("lip_diameter", 0.020))  # m: a follow holds until the pads touch it (+ margin)
        self.max_wait = float(g("max_wait", 60.0))  # s: a goal's close_gripper_time / point_time at most this far ahead

        self._js_lock = threading.Lock()
        self._js: Optional[JointState] = None
        self._js_log = None  # list while measuring the gripper
        rospy.Subscriber("joint_states", JointState, self._on_js, queue_size=50)
        # a follow's correction in flight (the controller's, from the wrist camera): the lip's point,
        # point_time and velocity as in the goal; taken over from the moving arm before the descent
        self._update_lock = threading.Lock()
        self._follow_update = None   # (lip, point_time, velocity) in the planning frame
        rospy.Subscriber("~follow_update", MovementGoal, self._on_follow_update, queue_size=2)
        self.arm = SimpleActionClient(g("arm_action", "scaled_pos_joint_traj_controller/follow_joint_trajectory"),
                                                FollowJointTrajectoryAction)
        self.grip = SimpleActionClient(g("gripper_action", "gripper_controller/gripper_cmd"), GripperCommandAction)
        for name, client in (("arm", self.arm), ("gripper", self.grip)):
            if not client.wait_for_server(rospy.Duration(60.0)):
                raise MotionError(f"no {name} action server")
        self._wait_joint_state()
        self._v_ref = None
        self.closing_time = self.measure_closing_time()
        self.closing_time_ref = self.closing_time
        # every later stroke (pick closes, place releases) checks it: closing_time.py says how
        self._learner = (ClosingTimeLearner(self.closing_time, self._v_ref) if self._v_ref
                         and g("learn_closing_time", True) else None)
        self._learn_from_release = bool(g("learn_from_release", True))
        rospy.set_param("~gripper_closing_time", self.closing_time)  # for the controller's timing
        rospy.loginfo("movement: gripper closing time measured: %.3f s", self.closing_time)

        # Lock order: actionlib's server lock (held while it calls _goal_cb and _cancel_cb) before
        # self._lock. Never call a goal handle's methods (they take actionlib's lock) while holding
        # self._lock outside those callbacks: the two threads would wait on each other for ever.
        self._lock = threading.Lock()
        self._pending = None           # accepted goal handle waiting for the executor
        self._active = None            # goal handle being executed
        self._cancelled = set()        # goal ids asked to stop
        self._wake = threading.Event()
        self.server = _ActionServer("movement", MovementAction, self._goal_cb, self._cancel_cb, auto_start=False)
        rospy.Service("~go_home", Trigger, self._srv_home)
        threading.Thread(target=self._executor, daemon=True, name="movement_executor").start()
        self.server.start()
        rospy.loginfo("movement: ready (planning frame %s, home %s)", self.plan_frame, np.round(self.cfg.home_joints, 3).tolist())

    # ================================================================ state
    def _on_js(self, msg):
        if len(msg.name) != len(msg.position) or not all(map(math.isfinite, msg.position)):
            rospy.logwarn_throttle(5.0, "movement: ignored joint_states with %d names and %d positions (not finite or "
                                   "not one each)", len(msg.name), len(msg.position))
            return
        with self._js_lock:
            self._js = msg
            if self._js_log is not None and len(self._js_log) < 5000:
                self._js_log.append(msg)

    def _wait_joint_state(self, timeout=30.0):
        w0 = time.time()
        while self.joints(required=False) is None:
            if time.time() - w0 > timeout:
                raise MotionError("no joint_states with the arm's joints")
            time.sleep(0.05)

    def joints(self, required=True) -> Optional[np.ndarray]:
        try:
            return self._stamped_joints()[0]
        except Aborted:
            if required:
                raise
            return None

    def settled_joints(self, timeout: float = 2.0, tol: float = 2e-4, span: float = 0.05) -> np.ndarray:
        """The arm's joints once it is at rest: two joint states stamped `span` s of sim time
        apart within `tol` rad (a trajectory starts at the measured position; after an aborted or
        blocked motion the arm is still moving for a moment, and the arm controller refuses a
        start that is not where the arm is). The states are compared by their own stamps: with
        the simulator running fast, two reads `span` s of clock apart can be one message. After
        `timeout` s of sim time, the newest joints."""
        end = rospy.get_time() + timeout
        if self._arm_still():
            return self.joints()
        q_prev, t_prev = self._stamped_joints()
        while rospy.get_time() < end and not rospy.is_shutdown():
            time.sleep(self.poll)
            q, t = self._stamped_joints()
            if t - t_prev < span:
                continue
            if np.max(np.abs(q - q_prev)) <= tol:
                return q
            q_prev, t_prev = q, t
        return self.joints()

    def _stamped_joints(self):
        """(the arm's joints, their message's stamp in s) of the newest joint state."""
        with self._js_lock:
            m = self._js
        try:
            return cv.joint_positions(m, self.joint_names), m.header.stamp.to_sec()
        except (KeyError, AttributeError, TypeError):
            raise Aborted("no joint state of the arm") from None

    def _arm_still(self, vel_tol: float = 0.002) -> bool:
        """Do the newest joint states give every arm joint a velocity below vel_tol rad/s?"""
        with self._js_lock:
            m = self._js
        try:
            if len(m.velocity) != len(m.name):
                return False
            idx = {n: i for i, n in enumerate(m.name)}
            return max(abs(m.velocity[idx[n]]) for n in self.joint_names) < vel_tol
        except (KeyError, AttributeError, TypeError, ValueError):
            return False

    def gap(self) -> Optional[float]:
        with self._js_lock:
            m = self._js
        return cv.finger_gap(m, self.finger_joints)

    # ================================================================ gripper closing time
    def measure_closing_time(self, attempts: int = 2) -> float:
        """Time of a full close of the (empty) gripper, from its joint states' stamps."""
        open_gap = self.cfg.gripper_open_gap
        for _ in range(attempts):
            self._grip(open_gap, wait=True)
            self._sleep_sim(0.2)
            with self._js_lock:
                self._js_log = []
            self._grip(0.0, wait=True)
            self._sleep_sim(0.2)
            with self._js_lock:
                log, self._js_log = self._js_log, None
            self._grip(open_gap, wait=True)
            t, gap = self._gap_samples(log)
            if len(t) < 10:
                continue
            moving = np.nonzero((gap < open_gap - 0.0005) & (gap > 0.0005))[0]
            if len(moving) < 3 or moving[0] == 0 or moving[-1] + 1 >= len(t):
                continue
            self._v_ref = self._closing_speed(t, gap)  # the stroke's speed, to see later closes against
            return float(t[moving[-1] + 1] - t[moving[0] - 1])
        raise MotionError("could not measure the gripper's closing time (no full close seen in its joint states)")

    def _gap_samples(self, log):
        """(stamps, gaps) arrays of logged joint_states."""
        samples = [(m.header.stamp.to_sec(), cv.finger_gap(m, self.finger_joints)) for m in log or []]
        samples = [x for x in samples if x[1] is not None]
        return np.array([x[0] for x in samples]), np.array([x[1] for x in samples])

    def _closing_speed(self, t, gap, lo: float = 0.035) -> Optional[float]:
        """The fingers' closing speed (m/s of gap) where they move freely: between `lo` (above the
        widest lip) and nearly open; None with too few samples there."""
        s = stroke_speed(t, gap, lo, self.cfg.gripper_open_gap - 0.005)
        return s[0] if s is not None else None

    def _close_for_pick(self):
        """Send the pick's close and log the fingers' joint states while they move."""
        with self._js_lock:
            self._js_log = []
        self._grip(0.0, self.cfg.grip_effort, wait=False)

    def _learn_closing_time(self, what: str = "pick close", lo: float = 0.035, hi: Optional[float] = None):
        """Every stroke is also a measurement (closing_time.py): if the fingers moved slower or
        faster than at start-up (a worn or slowed gripper), the closing time the closes are timed
        with follows it, and so does ~gripper_closing_time, which the controller reads before each
        pick. `lo`, `hi`: the gap window where the fingers move freely in this stroke."""
        # the stroke's result can come in before the joint states of its last steps (another
        # topic; on a busy machine tens of ms later), or a release's samples stop short of the
        # window's top and say nothing: wait for joint states stamped after the clock's time and
        # showing the fingers still (the clock is a topic too, and can be as late)
        t_done, w0 = rospy.get_time(), time.time()
        while time.time() - w0 < 1.0 and not rospy.is_shutdown():
            with self._js_lock:
                last = list(self._js_log[-2:]) if self._js_log else []
            if not last:
                break
            g = [cv.finger_gap(m, self.finger_joints) for m in last]
            if last[-1].header.stamp.to_sec() >= t_done and (
                    None in g or (len(g) == 2 and abs(g[1] - g[0]) <= 1e-4)):
                break
            time.sleep(self.poll)
        with self._js_lock:
            log, self._js_log = self._js_log, None
        if self._learner is None:
            return
        hi = self.cfg.gripper_open_gap - 0.005 if hi is None else hi
        t, gap = self._gap_samples(log)
        speed = stroke_speed(t, gap, lo, hi)
        if speed is None:  # the learner keeps its time; say why, for a log read after the fact
            inside = int(np.sum((gap > lo) & (gap < hi))) if len(gap) else 0
            rospy.loginfo("movement: the gripper's %s says nothing of its speed: %d joint states logged, %d of them "
                          "between %.0f and %.0f mm, gaps %s", what, len(gap), inside, 1000 * lo, 1000 * hi,
                          f"{1000 * gap.min():.1f}-{1000 * gap.max():.1f} mm" if len(gap) else "none")
        elif speed[1] > self._learner.max_residual:
            rospy.loginfo("movement: the gripper's %s was disturbed (%.1f mm off a steady stroke)", what, 1000 * speed[1])
        why = self._learner.observe(speed)
        if why:
            self.closing_time = self._learner.closing_time
            rospy.logwarn("movement: the gripper's %s was %s", what, why)
            rospy.set_param("~gripper_closing_time", self.closing_time)

    def _grip(self, gap, effort=0.0, wait=True, timeout=10.0):
        self.grip.send_goal(GripperCommandGoal(command=GripperCommand(position=float(gap), max_effort=float(effort))))
        if wait:
            self._wait_client(self.grip, timeout, "gripper")
            return self.grip.get_result()
        return None

    def _wait_client(self, client, timeout_sim, what, gh=None):
        """Until the client's goal is done *with its result received* (get_state() already says
        SUCCEEDED when the status arrives, before the result message: reading get_result() then
        gives None)."""
        end = rospy.get_time() + timeout_sim
        while client.simple_state != SimpleGoalState.DONE:
            if gh is not None:
                self._check_cancel(gh)
            if rospy.get_time() > end:
                raise Aborted(f"{what} did not finish within {timeout_sim:.1f} s")
            time.sleep(self.poll)

    def _sleep_sim(self, seconds):
        end = rospy.get_time() + seconds
        while rospy.get_time() < end and not rospy.is_shutdown():
            time.sleep(self.poll)

    # ================================================================ action
    def _reject(self, gh, reason):
        rospy.logwarn("movement: rejected goal: %s", reason)
        gh.set_rejected(MovementResult(success=False, reason=reason), reason)

    def _goal_cb(self, gh):
        try:
            self._check_goal(gh)
        except Exception as e:  # a goal left pending would never be answered
            rospy.logerr("movement: checking a goal failed: %s", e)
            self._reject(gh, f"internal error checking the goal: {e}")

    def _check_goal(self, gh):
        g = gh.get_goal()
        nums = {"x": g.x, "y": g.y, "z": g.z, "max_duration": g.max_duration}
        follow = g.pick and g.strategy == "follow"
        if g.pick and g.strategy not in ("", "wait", "follow"):
            return self._reject(gh, f"unknown strategy '{g.strategy}' (wait or follow)")
        if g.pick:
            nums["close_gripper_time"] = g.close_gripper_time
        if follow:
            nums.update(vx=g.vx, vy=g.vy, vz=g.vz, point_time=g.point_time)
        bad = [k for k, v in nums.items() if not math.isfinite(v)]
        if bad:
            return self._reject(gh, f"{', '.join(bad)} not finite")
        if follow and math.hypot(g.vx, g.vy) < 1e-3:
            return self._reject(gh, "follow needs a moving bottle (vx, vy near zero): use strategy wait")
        if follow and g.point_time <= 0:
            return self._reject(gh, "follow needs point_time, the sim time at which the lip is at x, y, z")
        ahead = (g.point_time if follow else g.close_gripper_time if g.pick else 0.0) - rospy.get_time()
        if ahead > self.max_wait:
            return self._reject(gh, f"{'point_time' if follow else 'close_gripper_time'} is {ahead:.6g} s from now; "
                                    f"at most {self.max_wait:g} s ahead is accepted")
        if g.max_duration <= 0:
            return self._reject(gh, f"max_duration must be positive, got {g.max_duration}")
        if not g.frame_id:
            return self._reject(gh, "frame_id is empty")
        try:
            self.tf.lookup_transform(self.plan_frame, g.frame_id, rospy.Time(0), rospy.Duration(0.5))
        except (tf2_ros.TransformException, ValueError) as e:  # ValueError: a NUL in the frame id
            return self._reject(gh, f"unknown frame {g.frame_id[:80]!r}: {e}")
        try:  # reachable at all? (closed-form IK: microseconds)
            p = self._point(g)
            seed = self.joints()
            if g.pick:
                grasp = p - self.planner.up * self.cfg.grasp_depth
                self.planner.ik(grasp + self.planner.up * self.cfg.approach_height, seed)
                self.planner.ik(grasp, seed)
            else:
                self.planner.ik(p, seed)
        except (PlanningError, Aborted) as e:
            return self._reject(gh, f"out of reach: {e}")
        if g.pick and not follow and g.close_gripper_time != 0.0:
            now = rospy.get_time()
            if g.close_gripper_time - self.closing_time < now:
                return self._reject(gh, f"close_gripper_time {g.close_gripper_time:.3f} s is too soon: the gripper needs "
                                        f"{self.closing_time:.2f} s to close and it is {now:.3f} s now")
        gh.set_accepted("accepted")
        with self._lock:
            if self._pending is not None:  # replaced before it started
                self._pending.set_canceled(MovementResult(success=False, reason="replaced by a newer goal"), "replaced")
            self._pending = gh
            if self._active is not None:
                self._cancelled.add(self._active.get_goal_id().id)
        self._wake.set()

    def _cancel_cb(self, gh):
        with self._lock:
            if self._pending is not None and self._pending.get_goal_id().id == gh.get_goal_id().id:
                self._pending = None
                gh.set_canceled(MovementResult(success=False, reason="cancelled before it started"), "cancelled")
                return
            self._cancelled.add(gh.get_goal_id().id)

    def _check_cancel(self, gh):
        gid = gh.get_goal_id().id  # takes actionlib's lock: never while holding self._lock (see _goal_cb)
        with self._lock:
            stop = gid in self._cancelled
        if stop:
            raise Preempted()

    def _feedback(self, gh, progress):
        gh.publish_feedback(MovementFeedback(progress=progress))

    def _executor(self):
        while not rospy.is_shutdown():
            self._wake.wait(0.2)
            with self._lock:
                gh, self._pending = self._pending, None
                self._active = gh
                self._wake.clear()
            if gh is None:
                continue
            res = MovementResult()
            try:
                self._execute(gh, res)
                gh.set_succeeded(res, "done") if res.success else gh.set_aborted(res, res.reason)
                if not res.success:
                    rospy.logwarn("movement: %s", res.reason)
            except Preempted:
                self.arm.cancel_all_goals()
                res.success, res.reason = False, "cancelled: arm stopped"
                gh.set_canceled(res, res.reason)
            except (Aborted, PlanningError, MotionError) as e:
                self.arm.cancel_all_goals()
                res.success, res.reason = False, str(e)
                rospy.logwarn("movement: goal failed: %s", e)
                gh.set_aborted(res, res.reason)
            except Exception as e:  # never leave a goal dangling
                self.arm.cancel_all_goals()
                res.success, res.reason = False, f"internal error: {e}"
                rospy.logerr("movement: %s", res.reason)
                gh.set_aborted(res, res.reason)
            finally:
                gid = gh.get_goal_id().id
                with self._lock:
                    self._active = None
                    self._cancelled.discard(gid)

    # ================================================================ execution
    def _point(self, g) -> np.ndarray:
        T = cv.transform_matrix(self.tf.lookup_transform(self.plan_frame, g.frame_id, rospy.Time(0), rospy.Duration(1.0)))
        return (T @ np.array([g.x, g.y, g.z, 1.0]))[:3]

    def _run(self, traj, gh, what, on_tick=None, start: float = 0.0):
        """Execute a planned trajectory through the arm's action (from sim time `start` if given);
        preemptable."""
        self.arm.send_goal(FollowJointTrajectoryGoal(trajectory=cv.trajectory_msg(traj, self.joint_names, start)))
        end = max(rospy.get_time(), start) + traj.duration + 10.0
        while True:
            if self.arm.simple_state == SimpleGoalState.DONE:  # finished, its result received
                st = self.arm.get_state()
                break
            self._check_cancel(gh)
            if on_tick is not None:
                on_tick()
            if rospy.get_time() > end:
                raise Aborted(f"{what}: the arm did not finish in time")
            time.sleep(self.poll)
        if st != GoalStatus.SUCCEEDED:
            r = self.arm.get_result()
            raise Aborted(f"{what}: the arm controller ended the motion ({GoalStatus.to_string(st)}"
                          f"{': ' + r.error_string if r is not None and r.error_string else ''})")

    def _vector(self, g) -> np.ndarray:
        T = cv.transform_matrix(self.tf.lookup_transform(self.plan_frame, g.frame_id, rospy.Time(0), rospy.Duration(1.0)))
        return T[:3, :3] @ np.array([g.vx, g.vy, g.vz])

    def _execute_follow(self, gh, g, res):
        """Grasp while moving with the bottle: one stamped trajectory (approach, descend, hold,
        lift, stop), the close sent so the pads touch the lip just after the TCP reaches the grasp
        pose moving with it (with follow.approach_gap the fingers come at that gap: the close is
        sent while descending; without it, fully open, at the grasp pose)."""
        p, v = self._point(g), self._vector(g)
        q0 = self.joints()
        # the follow holds from the grasp pose until the pads touch the lip, plus its hold_margin
        # (the grip force builds), then lifts
        contact, send = self.follow_cfg.close_timing(self.closing_time, self.cfg.gripper_open_gap, self.lip_diameter)
        lead = self.send_lead
        for _ in range(3):  # the plan starts `lead` from now: planning (tens of ms) must finish before
            start = rospy.get_time() + lead
            # grasping when the controller predicted the lip for, else as soon as it can (the lip
            # extrapolated at its velocity)
            for grasp_time in (g.point_time, None):
                try:
                    plan = plan_follow(self.planner, q0, p, g.point_time, v, start, contact, self.follow_cfg,
                                       max_duration=g.max_duration, grasp_time=grasp_time)
                    break
                except PlanningError as e:
                    if grasp_time is None:
                        raise
                    rospy.loginfo("movement: no follow grasping at the point's time (%s): planning the earliest", e)
            if rospy.get_time() <= start - 0.005:
                break
            lead *= 2.0  # a loaded machine: plan again, further ahead
        else:
            raise Aborted("planning took longer than the send lead three times: the follow timing is lost")
        res.planned_duration = plan.t_grasp - start
        self._feedback(gh, MovementFeedback.PLANNED)
        state = {"sent": False, "reached": False, "plan": plan, "start": start}
        with self._update_lock:
            self._follow_update = None  # one for an earlier pick

        def tick():
            with self._update_lock:
                upd, self._follow_update = self._follow_update, None
            if upd is not None and not state["sent"]:
                new = self._take_over((state["plan"], state["start"]), upd, contact)
                if new is not None:
                    state["plan"], state["start"] = new
            plan = state["plan"]
            now = rospy.get_time()
            if not state["sent"] and now >= plan.t_grasp + send:
                gap = self.gap()
                want = self._approach_gap()
                if gap is not None and gap > want + 0.003:
                    rospy.logwarn("movement: the fingers were at %.1f mm, not %.1f, when the follow's close was sent: "
                                  "the pads touch the lip late", 1000 * gap, 1000 * want)
                self._close_for_pick()
                state["sent"] = True
            if not state["reached"] and now >= plan.t_grasp:
                state["reached"] = True
                res.target_reached_time = now
                self._feedback(gh, MovementFeedback.TARGET_REACHED)

        self._feedback(gh, MovementFeedback.EXECUTING)
        self._run(plan.trajectory, gh, "follow", on_tick=tick, start=start)
        if not state["sent"]:
            raise Aborted("the follow trajectory ended before the close time")
        held, gap = self._finish_close(gh, res, hi=self._approach_gap() - 0.005)
        self._feedback(gh, MovementFeedback.MOVING_HOME)
        # the follow's own lift is low (joint accelerations); up clear of the other bottles, then
        # home; where the follow ended near the edge of the reach the straight lift may not fit:
        # then home directly (it rises on the way)
        try:
            back = self.planner.plan_lift_and_home(self.settled_joints(), gap=gap)
        except PlanningError:
            back = self.planner.plan_home(self.joints(), gap=gap)
        self._run(back, gh, "lift and home")
        res.success = bool(held)
        if not held:
            res.reason = (f"the gripper closed on nothing (gap {1000 * res.gripper_gap:.1f} mm) while following: "
                          "no bottle between the fingers at the close")

    def _approach_gap(self) -> float:
        """The fingers' gap for a follow's approach (follow.approach_gap; fully open without it)."""
        return self.follow_cfg.pads_gap(self.cfg.gripper_open_gap)

    def _on_follow_update(self, g: MovementGoal):
        nums = [g.x, g.y, g.z, g.vx, g.vy, g.vz, g.point_time]
        if g.strategy != "follow" or not all(math.isfinite(v) for v in nums) or g.point_time <= 0:
            rospy.logwarn_throttle(5, "movement: ignored a follow update: strategy follow with finite x, y, z, vx, vy, "
                                      "vz and point_time > 0 needed")
            return
        try:
            u = (self._point(g), float(g.point_time), self._vector(g))
        except (tf2_ros.TransformException, ValueError) as e:
            rospy.logwarn_throttle(5, "movement: ignored a follow update in frame %r: %s", g.frame_id[:80], e)
            return
        with self._update_lock:
            self._follow_update = u

    def _take_over(self, cur, upd, contact):
        """Replan a follow being executed (`cur`: plan, start) for a corrected lip `upd`, from the
        arm's commanded state at the first trajectory sample at least send_lead ahead; the arm
        controller lets the new trajectory take over at its stamp. Returns the new (plan, start),
        or None (too late, not plannable, or planning took too long)."""
        plan, start = cur
        now = rospy.get_time()
        tr = plan.trajectory
        k = int(np.searchsorted(tr.t, now + self.send_lead - start))
        if k >= len(tr.t) or start + tr.t[k] > plan.t_follow_start - 0.1:
            rospy.loginfo("movement: a follow correction came too late (the descent is near): ignored")
            return None
        t_switch = start + float(tr.t[k])
        p, point_time, v = upd
        try:
            new = plan_follow(self.planner, tr.q[k], p, point_time, v, t_switch, contact, self.follow_cfg,
                              grasp_time=point_time, qd_now=tr.qd[k], qdd_now=tr.qdd[k])
        except PlanningError as e:
            rospy.loginfo("movement: no follow from the moving arm for the corrected lip (%s): kept the plan", e)
            return None
        if rospy.get_time() > t_switch - 0.005:
            rospy.logwarn("movement: replanning a follow took too long: the correction is dropped")
            return None
        self.arm.send_goal(FollowJointTrajectoryGoal(trajectory=cv.trajectory_msg(new.trajectory, self.joint_names,
                                                                                  t_switch)))
        rospy.loginfo("movement: follow corrected in flight, taking over at %.3f s (grasp %+.0f ms)", t_switch,
                      1000 * (new.t_grasp - plan.t_grasp))
        return new, t_switch

    def _finish_close(self, gh, res, hi: Optional[float] = None):
        """Wait for the pick's close; record it in `res`; learn the closing time from it (`hi`:
        the top of the free stroke's window, as _learn_closing_time's). Returns (held, gap)."""
        try:
            self._wait_client(self.grip, self.closing_time * 3 + 2.0, "gripper close", gh)
        finally:
            self._learn_closing_time(hi=hi)
        r = self.grip.get_result()
        res.gripper_done_time = rospy.get_time()
        res.gripper_gap = r.position if r is not None else float("nan")
        self._feedback(gh, MovementFeedback.GRIPPER_DONE)
        held = r is not None and r.stalled and r.position > self.cfg.hold_min_gap
        return held, (r.position if r is not None else None)

    def _open_for_pick(self, target: Optional[float] = None):
        """Open fully, or to `target` (a follow's approach_gap; the place leaves release_gap): the
        close's timing counts the stroke from there. Sent at the start of the approach; done
        before the close."""
        target = self.cfg.gripper_open_gap if target is None else target
        gap = self.gap()
        if gap is None or abs(gap - target) > 0.001:
            self._grip(target, wait=False)

    def _execute(self, gh, res):
        g = gh.get_goal()
        if g.pick:
            with self._js_lock:
                m = self._js
            if cv.holds_something(m, self.finger_joints, self.cfg.hold_min_gap, self.cfg.hold_max_gap):
                # opening for the pick would drop it wherever the arm is: a held bottle is released
                # over the bin only (a place goal)
                raise Aborted(f"the gripper holds something (gap {1000 * self.gap():.1f} mm): place it first")
            self._open_for_pick(self._approach_gap() if g.strategy == "follow" else None)
        if g.pick and g.strategy == "follow":
            return self._execute_follow(gh, g, res)
        p = self._point(g)
        q0 = self.joints()
        t0 = rospy.get_time()
        if g.pick:
            plan = self.planner.plan_pick(q0, p)
            res.planned_duration = plan.duration
            self._feedback(gh, MovementFeedback.PLANNED)
            if plan.duration > g.max_duration:
                raise Aborted(f"the motion to the point takes {plan.duration:.3f} s, "
                              f"more than max_duration {g.max_duration:.3f} s")
            # close_gripper_time 0: close on arrival (a bottle standing still)
            t_close = g.close_gripper_time - self.closing_time if g.close_gripper_time != 0.0 else t0 + plan.duration
            if t0 + plan.duration > t_close + 1e-3:
                raise Aborted(f"the arm would reach the point at {t0 + plan.duration:.3f} s, after the gripper has to start "
                              f"closing ({t_close:.3f} s)")
            state = {"sent": False}

            def tick():
                if not state["sent"] and rospy.get_time() >= t_close:
                    self._close_for_pick()
                    state["sent"] = True

            self._feedback(gh, MovementFeedback.EXECUTING)
            self._run(plan.trajectory, gh, "approach", on_tick=tick)
            res.target_reached_time = rospy.get_time()
            self._feedback(gh, MovementFeedback.TARGET_REACHED)
            while not state["sent"]:  # wait for the close time at the grasp pose
                self._check_cancel(gh)
                tick()
                time.sleep(self.poll)
            held, gap = self._finish_close(gh, res)
        else:
            gap = self.gap()
            tr = self.planner.plan_place(q0, p, gap=gap)
            res.planned_duration = tr.duration
            self._feedback(gh, MovementFeedback.PLANNED)
            if tr.duration > g.max_duration:
                raise Aborted(f"the motion to the point takes {tr.duration:.3f} s, more than max_duration {g.max_duration:.3f} s")
            self._feedback(gh, MovementFeedback.EXECUTING)
            self._run(tr, gh, "place")
            res.target_reached_time = rospy.get_time()
            self._feedback(gh, MovementFeedback.TARGET_REACHED)
            if self._learn_from_release:
                with self._js_lock:
                    self._js_log = []
            try:
                r = self._grip(self.cfg.release_gap, wait=True)
            finally:
                if self._learn_from_release:
                    # opening from the lip: free of contact from just above the widest lip
                    self._learn_closing_time("release", lo=0.03, hi=self.cfg.release_gap - 0.003)
            res.gripper_done_time = rospy.get_time()
            res.gripper_gap = r.position if r is not None else float("nan")
            self._feedback(gh, MovementFeedback.GRIPPER_DONE)
            held, gap = True, self.cfg.release_gap
        self._feedback(gh, MovementFeedback.MOVING_HOME)
        self._run(self.planner.plan_lift_and_home(self.settled_joints(), gap=gap), gh, "lift and home")
        res.success = bool(held)
        if not held:
            res.reason = (f"the gripper closed on nothing (gap {1000 * res.gripper_gap:.1f} mm): no bottle between the "
                          "fingers at the close")

    def _srv_home(self, _req):
        with self._lock:
            busy = self._active is not None or self._pending is not None
        if busy:
            return TriggerResponse(success=False, message="busy with a movement goal")
        why = "the arm did not reach home"
        for _ in range(2):  # once more if the arm controller refused the start (the arm still moving)
            try:
                tr = self.planner.plan_home(self.settled_joints(), gap=self.gap())
                self.arm.send_goal_and_wait(FollowJointTrajectoryGoal(trajectory=cv.trajectory_msg(tr, self.joint_names)),
                                            rospy.Duration(tr.duration + 10.0))
            except (PlanningError, MotionError, Aborted) as e:
                return TriggerResponse(success=False, message=str(e))
            if self.arm.get_state() == GoalStatus.SUCCEEDED:
                return TriggerResponse(success=True, message="home")
            r = self.arm.get_result()
            why = f"the arm did not reach home ({r.error_string if r is not None and r.error_string else 'no reason'})"
            rospy.logwarn("movement: go home: %s", why)
        return TriggerResponse(success=False, message=why)
