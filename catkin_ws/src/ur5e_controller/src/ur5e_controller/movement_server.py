"""The movement action server (the original's, with MoveIt replaced by ur5e_motion): the ROS
adapter around movement.py's core, speaking the UR driver's and the Robotiq driver's contracts.

Action `movement` (ur5e_station_msgs/Movement): move the TCP to a point and pick or place there.
  pick:  plan (joint-space approach above the point, straight descent to the grasp pose around
         the lip); fail fast if it takes longer than max_duration; execute through the arm's
         FollowJointTrajectory action; at close_gripper_time minus the gripper's closing time send
         the close through GripperCommand (close_gripper_time 0: close on arrival); then lift, and
         go home unless a bottle is held (motion.yaml grasp.home_after_pick false: the place goes
         to the bin from up there). success: the gripper holds something (its result: stalled
         with the pads apart).
  pick, strategy "follow" (velocity vx, vy, vz of the lip at x, y, z at sim time point_time):
         intercept the bottle, descend, close and lift while moving with it, decelerate
         (ur5e_motion.follow), then up (and home, as a wait's pick): one stamped trajectory, timed
         to the bottle.
  place: plan to the point, execute, open (to release_gap; in flight, while the arm decelerates
         onto the point, once the bottle would land within place.release_radius of it), home
         (directly where that is collision-free; place.lift_height).
Feedback progress: 1 planned, 2 executing, 3 target reached, 4 gripper closed/opened, 5 moving home
(or, after a pick that holds a bottle, up to where the place starts).
Result: success, reason and cause (timing, reach, grasp, gripper, robot, preempted, internal).

The gripper is driven as ros-industrial's robotiq_2f_gripper_action_server takes it (gripper.py):
positions within [~gripper_min_gap, ~gripper_max_gap], efforts within [~gripper_min_effort,
~gripper_max_effort] (a goal outside is never sent: the driver would never run it), its result's
position read as ~gripper_position says (register or gap). Its state (gap, holding) and the
strokes' timing come from the action's feedback and results only, never from finger joints; it
is published on ~gripper_state (latched). At start the gripper is never opened: a probing close
(~probe_gripper, the gentlest effort) tells whether something is held. The closing time comes
from ~closing_time (> 0: a first measurement given as a parameter), else the file
~closing_time_file (saved by an earlier measurement, and read back after a respawn), else it is
measured (open, close, open) when nothing is held; every later stroke keeps it in step
(closing_time.py) and the file up to date. The one in use is published as ~gripper_closing_time.

The robot's state as ur_robot_driver publishes it (~program_running_topic, ~safety_mode_topic,
~robot_mode_topic, ~speed_scaling_topic): while the program is not running or the robot is
stopped (protective stop, ...) every goal is refused and a running one ends aborted with the
reason (cause robot); a pick timed to a moving bottle is refused while the speed scaling is
below 100 % (the scaled controller would run it late). ~require_robot_state: refuse goals until
the driver has said the program runs (a real cell); false for a driver that publishes none.

Invalid goals are rejected with a reason; a new goal preempts the running one; cancel stops the
arm smoothly and ends the goal preempted. ~go_home (std_srvs/Trigger) and goals exclude each
other. Every wait has a sim-time deadline and a wall-clock one. Camera-free and
ground-truth-free: it only moves the arm and the gripper.
"""
from __future__ import annotations

import dataclasses
import math
import os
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
    GripperCommandActionFeedback,
    GripperCommandGoal,
)
from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, ColorRGBA, Float64
from std_srvs.srv import Trigger, TriggerResponse
from ur5e_station_msgs.msg import GripperState as GripperStateMsg
from ur5e_station_msgs.msg import MovementAction, MovementFeedback, MovementGoal, MovementResult
from ur5e_station_msgs.srv import MoveToJoints, MoveToJointsResponse
from visualization_msgs.msg import Marker

from ur5e_motion.collision import CollisionChecker
from ur5e_motion.config import CollisionConfig, MotionConfig, PlanningLimits, default_paths
from ur5e_motion.errors import MotionError
from ur5e_motion.follow import FollowConfig, plan_follow
from ur5e_motion.kinematics import JOINT_NAMES, UR5eKinematics
from ur5e_motion.observation import parse_home_joints
from ur5e_motion.planner import MotionPlanner
from ur5e_motion.ros import conversions as cv
from ur5e_motion.ros.action_client import SimpleActionClient
from ur5e_motion.ros.params import PrivateParams
from ur5e_motion.trajectory import PlanningError

from .closing_time import ClosingTimeLearner, full_stroke_time, stroke_speed
from .gripper import GripperContract, GripperError, GripperState
from .movement import (
    Aborted,
    ClosingTimeRecord,
    FollowExecution,
    Goal,
    Preempted,
    RobotState,
    check_goal,
    wait_close_time,
)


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


def _phases_name(tr) -> str:
    """'lift', 'home', 'lift and home': what a trajectory's phases do, for logs and rviz."""
    return " and ".join(dict.fromkeys(name for name, _, _ in tr.phases)) or "move"


def _wall_deadline(sim_span: float) -> float:
    """A wall-clock backstop for a wait of sim_span s of sim time (the clock may stall or jump):
    generous enough for a simulator at a tenth of real time."""
    return time.time() + max(30.0, 10.0 * sim_span)


class MovementServer:
    def __init__(self):
        p = PrivateParams("movement")
        paths = default_paths()
        self.cfg = MotionConfig.from_yaml(p("motion_config", paths["motion"]), p("gripper_config", paths["gripper"]))
        self.limits = PlanningLimits.from_yaml(p("planning_limits", paths["planning_limits"]),
                                               p("joint_limits", paths["hardware_limits"]))
        home = parse_home_joints(p("home_joints", ""), self.limits)  # another observation pose
        if home is not None:
            self.cfg = dataclasses.replace(self.cfg, home_joints=home)
        scale = p("velocity_scaling", 0.0, float)  # a slow first run on a cell (0: motion.yaml's)
        if scale:
            if not 0 < scale <= 1:
                raise MotionError(f"~velocity_scaling must be in (0, 1], got {scale}")
            self.cfg = dataclasses.replace(self.cfg, velocity_scaling=scale, acceleration_scaling=min(
                self.cfg.acceleration_scaling, scale))
        self.kin = UR5eKinematics.from_yaml(p("kinematics", paths["kinematics"]), tool=self.cfg.tool_transform())
        # a dry run (commissioning): plans are made and shown (~planned_path), nothing moves
        self.dry_run = p("dry_run", False, bool)
        self.pub_path = rospy.Publisher("~planned_path", Marker, queue_size=2, latch=True)
        self.prefix = p("prefix", "", str)
        self.joint_names = [self.prefix + n for n in JOINT_NAMES]
        self.plan_frame = self.prefix + self.cfg.planning_frame
        self.poll = 0.002  # s (wall) between looks at the clock while executing

        self.tf = tf2_ros.Buffer()
        self._tfl = tf2_ros.TransformListener(self.tf)
        T_world_plan = cv.transform_matrix(self.tf.lookup_transform(
            p("world_frame", "world"), self.plan_frame, rospy.Time(0), rospy.Duration(30.0)))
        checker = None
        if p("check_collisions", True, bool):
            urdf = rospy.get_param(p("robot_description_param", "/robot_description"))
            checker = CollisionChecker(urdf, CollisionConfig.from_yaml(p("collision_config", paths["collision"])),
                                       rospkg.RosPack().get_path, self.prefix, self.cfg.collision_margin)
        self.planner = MotionPlanner(self.kin, self.limits, self.cfg, T_world_plan, checker)
        self.follow_cfg = FollowConfig.from_yaml(p("motion_config", paths["motion"]))
        self.send_lead = p("send_lead", 0.05, float)  # s: a timed trajectory starts this long after it is sent
        self.lip_diameter = p("lip_diameter", 0.020, float)  # m: a follow holds until the pads touch it
        self.max_wait = p("max_wait", 60.0, float)  # s: a goal's close_gripper_time / point_time at most this far ahead

        # the gripper, as its driver takes commands and reports (gripper.py)
        self.contract = GripperContract(p("gripper_min_gap", -0.017, float), p("gripper_max_gap", 0.085, float),
                                        p("gripper_min_effort", 30.0, float), p("gripper_max_effort", 100.0, float),
                                        p("gripper_position", "register", str))
        self.open_gap = min(self.cfg.gripper_open_gap, self.contract.max_gap)
        self.grip_effort = p("grip_effort", self.cfg.grip_effort, float)
        try:
            self.contract.goal(0.0, self.grip_effort)
            self.contract.goal(self.open_gap, self.contract.gentle_effort)
        except GripperError as e:
            raise MotionError(f"the gripper configuration cannot work with its driver: {e}") from e
        self.gstate = GripperState(self.contract, self.cfg.hold_min_gap, self.cfg.hold_max_gap)
        self._grip_lock = threading.Lock()
        self._grip_goal_id = None   # the gripper goal whose feedback is collected

        # the robot's state, as ur_robot_driver publishes it
        self.robot = RobotState(required=p("require_robot_state", True, bool))
        self._robot_lock = threading.Lock()
        rospy.Subscriber(p("program_running_topic", "ur_hardware_interface/robot_program_running", str), Bool,
                         lambda m: self._on_robot(program_running=m.data), queue_size=5)
        rospy.Subscriber(p("speed_scaling_topic", "speed_scaling_factor", str), Float64,
                         lambda m: self._on_robot(speed_scaling=m.data), queue_size=5)
        try:
            from ur_dashboard_msgs.msg import RobotMode, SafetyMode
            rospy.Subscriber(p("safety_mode_topic", "ur_hardware_interface/safety_mode", str), SafetyMode,
                             lambda m: self._on_robot(safety_mode=m.mode), queue_size=5)
            rospy.Subscriber(p("robot_mode_topic", "ur_hardware_interface/robot_mode", str), RobotMode,
                             lambda m: self._on_robot(robot_mode=m.mode), queue_size=5)
        except ImportError:  # the workspace carries ur_dashboard_msgs; a cell with the real one has it too
            rospy.logwarn("movement: no ur_dashboard_msgs: the robot's safety and robot modes are not watched")

        self._js_lock = threading.Lock()
        self._js: Optional[JointState] = None
        rospy.Subscriber("joint_states", JointState, self._on_js, queue_size=50)
        # a follow's correction in flight (the controller's, from the wrist camera): the lip's point,
        # point_time and velocity as in the goal; taken over from the moving arm before the descent
        self._update_lock = threading.Lock()
        self._follow_update = None   # (lip, point_time, velocity) in the planning frame
        rospy.Subscriber("~follow_update", MovementGoal, self._on_follow_update, queue_size=2)
        self.arm = SimpleActionClient(p("arm_action", "scaled_pos_joint_traj_controller/follow_joint_trajectory", str),
                                      FollowJointTrajectoryAction)
        grip_action = p("gripper_action", "gripper", str)
        self.grip = SimpleActionClient(grip_action, GripperCommandAction)
        rospy.Subscriber(grip_action.rstrip("/") + "/feedback", GripperCommandActionFeedback, self._on_grip_feedback,
                         queue_size=100)
        self.pub_gripper = rospy.Publisher("~gripper_state", GripperStateMsg, queue_size=5, latch=True)
        self.started = rospy.Time(0)   # on ~gripper_state once goals are served: a controller tells a restart by it
        for name, client, action in (("arm", self.arm, p("arm_action", "", str)), ("gripper", self.grip, grip_action)):
            if not client.wait_for_server(rospy.Duration(60.0)):
                raise MotionError(f"no {name} action server at {action!r} (is the driver running? ~{name}_action)")
        self._wait_joint_state()

        # where the measured closing time is kept between restarts; {log_dir} and {run_id}: this
        # launch's log folder (the simulator's gripper may differ from run to run; a cell's does not)
        self.closing_file = os.path.expanduser(p("closing_time_file", "~/.ros/ur5e_station/gripper_closing_time.yaml",
                                                 str).format(log_dir=rospkg.get_log_dir(),
                                                             run_id=rospy.get_param("/run_id", "norun")))
        self._probe = p("probe_gripper", True, bool) and not self.dry_run
        self.closing_time, self.closing_source, v_ref = self._closing_time_at_start(
            p("closing_time", 0.0, float), p("measure_closing_time", True, bool))
        # every later stroke (pick closes, place releases) checks it: closing_time.py says how. A
        # closing time given or nominal has no measured speed: the fingers' one speed over the
        # stroke (Robotiq's, the simulator's) is the stroke over the closing time
        v_ref = v_ref or self.open_gap / self.closing_time
        self._learner = ClosingTimeLearner(self.closing_time, v_ref) if p("learn_closing_time", True, bool) else None
        self._learn_from_release = p("learn_from_release", True, bool)
        rospy.set_param("~gripper_closing_time", self.closing_time)  # for the controller's timing
        self._publish_gripper()
        rospy.loginfo("movement: gripper closing time %.3f s (%s)", self.closing_time, self.closing_source)

        # Lock order: actionlib's server lock (held while it calls _goal_cb and _cancel_cb) before
        # self._lock. Never call a goal handle's methods (they take actionlib's lock) while holding
        # self._lock outside those callbacks: the two threads would wait on each other for ever.
        self._lock = threading.Lock()
        self._pending = None           # accepted goal handle waiting for the executor
        self._active = None            # goal handle being executed
        self._homing = False           # ~go_home is moving the arm
        self._cancelled = set()        # goal ids asked to stop
        self._wake = threading.Event()
        self.server = _ActionServer("movement", MovementAction, self._goal_cb, self._cancel_cb, auto_start=False)
        rospy.Service("~go_home", Trigger, self._srv_home)
        rospy.Service("~move_to_joints", MoveToJoints, self._srv_move_to_joints)
        rospy.Service("~set_home", MoveToJoints, self._srv_set_home)
        threading.Thread(target=self._executor, daemon=True, name="movement_executor").start()
        if not self._arm_still():
            # a trajectory the previous server sent (it crashed mid-motion) may still run for seconds:
            # a goal planned from the moving arm would be refused by the arm controller
            rospy.loginfo("movement: the arm is moving (a trajectory sent before this server started): goals are "
                          "served once it is at rest")
            self.settled_joints(timeout=30.0)
        self.server.start()
        self.started = rospy.Time.now()
        self._publish_gripper()
        rospy.loginfo("movement: ready (planning frame %s, home %s, gripper %s)", self.plan_frame,
                      np.round(self.cfg.home_joints, 3).tolist(),
                      "holding something" if self.gstate.holding else "empty" if self.gstate.holding is False
                      else "state unknown")

    # ================================================================ state
    def _on_js(self, msg):
        if len(msg.name) != len(msg.position) or not all(map(math.isfinite, msg.position)):
            rospy.logwarn_throttle(5.0, "movement: ignored joint_states with %d names and %d positions (not finite or "
                                   "not one each)", len(msg.name), len(msg.position))
            return
        if not set(self.joint_names) <= set(msg.name):
            return  # another publisher's joints (the gripper's, say)
        with self._js_lock:
            self._js = msg

    def _on_robot(self, **kw):
        with self._robot_lock:
            why = self.robot.update(rospy.get_time(), **kw)
        if why:
            rospy.logwarn("movement: %s: the running goal is aborted and new ones are refused", why)

    def robot_stopped(self) -> Optional[str]:
        with self._robot_lock:
            return self.robot.why_stopped()

    def _wait_joint_state(self, timeout=30.0):
        w0 = time.time()
        while self.joints(required=False) is None:
            if time.time() - w0 > timeout:
                raise MotionError(f"no joint_states with the arm's joints {self.joint_names} in {timeout:.0f} s")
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
        start that is not where the arm is). After `timeout` s of sim time (or ten times that of
        wall time), the newest joints."""
        end, wall_end = rospy.get_time() + timeout, time.time() + 10 * timeout
        if self._arm_still():
            return self.joints()
        q_prev, t_prev = self._stamped_joints()
        while rospy.get_time() < end and time.time() < wall_end and not rospy.is_shutdown():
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
            raise Aborted("no joint state of the arm", "robot") from None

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

    # ================================================================ gripper
    def gap(self) -> Optional[float]:
        return self.gstate.gap

    def _on_grip_feedback(self, m: GripperCommandActionFeedback):
        with self._grip_lock:
            if m.status.goal_id.id != self._grip_goal_id:
                return
            self.gstate.feedback(m.header.stamp.to_sec(), m.feedback.position)

    def _grip_send(self, gap: float, effort: float):
        """Send a gripper goal (never one the driver would not run) and collect its feedback."""
        position, effort = self.contract.goal(gap, effort)
        with self._grip_lock:
            self.gstate.begin(gap, rospy.get_time())
            self.grip.send_goal(GripperCommandGoal(command=GripperCommand(position=position, max_effort=effort)))
            gh = self.grip.gh
            self._grip_goal_id = gh.comm_state_machine.action_goal.goal_id.id if gh is not None else None

    def _grip_finish(self, what: str, gh=None, timeout: Optional[float] = None) -> bool:
        """Wait for the gripper goal's result; update the state from it. Returns holding."""
        self._wait_client(self.grip, timeout or self.closing_time * 3 + 2.0, what, gh, cause="gripper")
        r = self.grip.get_result()
        if self.grip.get_state() != GoalStatus.SUCCEEDED or r is None:
            raise Aborted(f"{what}: the gripper ended the goal {GoalStatus.to_string(self.grip.get_state())}", "gripper")
        with self._grip_lock:
            held = self.gstate.result(rospy.get_time(), r.position, r.stalled)
            self._grip_goal_id = None
        self._publish_gripper()
        return held

    def _grip(self, gap: float, effort: float, what: str, gh=None) -> bool:
        self._grip_send(gap, effort)
        return self._grip_finish(what, gh)

    def _publish_gripper(self):
        g = self.gstate
        m = GripperStateMsg(known=g.holding is not None, gap=g.gap if g.gap is not None else math.nan,
                            holding=bool(g.holding), stalled=g.stalled, closing_time=self.closing_time,
                            closing_time_source=self.closing_source, server_started=self.started)
        m.header.stamp = rospy.Time.from_sec(max(0.0, g.stamp)) if math.isfinite(g.stamp) else rospy.Time.now()
        self.pub_gripper.publish(m)

    def _closing_time_at_start(self, given: float, measure: bool):
        """(closing time, its source, the free stroke speed or None) without ever opening a
        gripper that may hold something: a probing close first (closing drops nothing)."""
        self.closing_time, self.closing_source = 0.85, "nominal"
        if self.dry_run:
            measure = False
        if self._probe:
            try:
                held = self._grip(0.0, self.contract.gentle_effort, "the start-up probe (a gentle close)")
                rospy.loginfo("movement: the gripper %s (probing close: gap %.1f mm)",
                              "holds something" if held else "is empty", 1000 * (self.gstate.gap or 0.0))
            except Aborted as e:
                rospy.logwarn("movement: the start-up probe of the gripper failed (%s): its state is unknown", e)
        if given > 0:
            ClosingTimeRecord(given)  # checks the range
            return float(given), "parameter", None
        try:
            rec = ClosingTimeRecord.load(self.closing_file)
            return rec.closing_time, f"file {self.closing_file}", rec.free_speed
        except ValueError as e:
            rospy.loginfo("movement: %s", e)
        nominal = self.cfg_nominal_closing_time()
        if not measure:
            rospy.logwarn("movement: the closing time is not measured (~measure_closing_time false): the description's "
                          "nominal %.2f s is used", nominal)
            return nominal, "nominal", None
        if self.gstate.may_hold():
            rospy.logwarn("movement: the gripper may hold something, so it is not opened to measure its closing time: "
                          "the nominal %.2f s is used until a release measures it", nominal)
            return nominal, "nominal", None
        T, v = self.measure_closing_time()
        try:
            ClosingTimeRecord(T, v, "measured", time.time()).save(self.closing_file)
        except OSError as e:
            rospy.logwarn("movement: cannot save the closing time to %s: %s", self.closing_file, e)
        return T, "measured", v

    def cfg_nominal_closing_time(self) -> float:
        import yaml

        try:
            with open(rospy.get_param("~gripper_config", default_paths()["gripper"])) as f:
                return float(yaml.safe_load(f)["closing_time"])
        except (OSError, KeyError, TypeError, ValueError):
            return 0.85

    def measure_closing_time(self, attempts: int = 2):
        """(time of a full close s, free closing speed m/s) of the empty gripper, from its
        feedback's stamps: open, close, open."""
        for _ in range(attempts):
            self._grip(self.open_gap, self.contract.gentle_effort, "the measurement's opening")
            self._grip(0.0, self.contract.gentle_effort, "the measurement's close")
            t, gap = self.gstate.stroke()
            self._grip(self.open_gap, self.contract.gentle_effort, "the measurement's opening")
            T = full_stroke_time(t, gap, self.open_gap)
            if T is None:
                continue
            s = stroke_speed(t, gap, 0.035, self.open_gap - 0.005)
            return float(T), (s[0] if s is not None else None)
        raise MotionError("could not measure the gripper's closing time (no full close seen in its feedback: does "
                          "the driver publish feedback while the fingers move?)")

    def _close_for_pick(self):
        self._grip_send(0.0, self.grip_effort)

    def _learn_closing_time(self, what: str = "pick close", lo: float = 0.035, hi: Optional[float] = None):
        """Every stroke is also a measurement (closing_time.py): if the fingers moved slower or
        faster than at start-up (a worn or slowed gripper), the closing time the closes are timed
        with follows it, and so do ~gripper_closing_time (the controller reads it before each
        pick) and the saved file. `lo`, `hi`: the gap window where the fingers move freely."""
        if self._learner is None:
            return
        hi = self.open_gap - 0.005 if hi is None else hi
        t, gap = self.gstate.stroke()
        speed = stroke_speed(t, gap, lo, hi, min_samples=6)  # a driver's 25-50 Hz feedback: a short window says little
        if speed is None:  # the learner keeps its time; say why, for a log read after the fact
            inside = int(np.sum((gap > lo) & (gap < hi))) if len(gap) else 0
            rospy.loginfo("movement: the gripper's %s says nothing of its speed: %d feedback samples, %d of them "
                          "between %.0f and %.0f mm, gaps %s", what, len(gap), inside, 1000 * lo, 1000 * hi,
                          f"{1000 * gap.min():.1f}-{1000 * gap.max():.1f} mm" if len(gap) else "none")
        elif speed[1] > self._learner.max_residual:
            rospy.loginfo("movement: the gripper's %s was disturbed (%.1f mm off a steady stroke)", what, 1000 * speed[1])
        why = self._learner.observe(speed)
        if why:
            self.closing_time, self.closing_source = self._learner.closing_time, "learned"
            rospy.logwarn("movement: the gripper's %s was %s", what, why)
            rospy.set_param("~gripper_closing_time", self.closing_time)
            try:
                ClosingTimeRecord(self.closing_time, self._learner.v_ref * self._learner.closing_time_ref /
                                  self.closing_time, "learned", time.time()).save(self.closing_file)
            except (OSError, ValueError) as e:
                rospy.logwarn("movement: cannot save the closing time to %s: %s", self.closing_file, e)
            self._publish_gripper()

    def _wait_client(self, client, timeout_sim, what, gh=None, cause="robot"):
        """Until the client's goal is done *with its result received* (get_state() already says
        SUCCEEDED when the status arrives, before the result message: reading get_result() then
        gives None); a sim-time deadline and a wall-clock one."""
        end, wall_end = rospy.get_time() + timeout_sim, _wall_deadline(timeout_sim)
        while client.simple_state != SimpleGoalState.DONE:
            if gh is not None:
                self._check_cancel(gh)
            if rospy.get_time() > end or time.time() > wall_end:
                client.cancel_goal()
                raise Aborted(f"{what} did not finish within {timeout_sim:.1f} s", cause)
            time.sleep(self.poll)

    # ================================================================ action
    def _reject(self, gh, reason):
        rospy.logwarn("movement: rejected goal: %s", reason)
        gh.set_rejected(MovementResult(success=False, reason=reason, cause="invalid"), reason)

    def _goal_cb(self, gh):
        try:
            self._check_goal(gh)
        except Exception as e:  # a goal left pending would never be answered
            rospy.logerr("movement: checking a goal failed: %s", e)
            self._reject(gh, f"internal error checking the goal: {e}")

    def _check_goal(self, gh):
        g = Goal.of(gh.get_goal())
        why = check_goal(g, rospy.get_time(), self.closing_time, self.max_wait)
        if why:
            return self._reject(gh, why)
        why = self.robot_stopped()
        if why:
            return self._reject(gh, f"robot: {why}")
        if g.timed:
            with self._robot_lock:
                why = self.robot.why_not_timed()
            if why:
                return self._reject(gh, f"robot: {why}")
        if g.pick and self.gstate.holding:
            return self._reject(gh, f"the gripper holds something (gap {1000 * (self.gap() or 0):.1f} mm): place it first")
        with self._lock:
            if self._homing:
                return self._reject(gh, "busy: a joint-space move (~go_home, ~move_to_joints) is running")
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
        gh.set_accepted("accepted")
        with self._lock:
            if self._pending is not None:  # replaced before it started
                self._pending.set_canceled(MovementResult(success=False, reason="replaced by a newer goal",
                                                          cause="preempted"), "replaced")
            self._pending = gh
            if self._active is not None:
                self._cancelled.add(self._active.get_goal_id().id)
        self._wake.set()

    def _cancel_cb(self, gh):
        with self._lock:
            if self._pending is not None and self._pending.get_goal_id().id == gh.get_goal_id().id:
                self._pending = None
                gh.set_canceled(MovementResult(success=False, reason="cancelled before it started", cause="preempted"),
                                "cancelled")
                return
            self._cancelled.add(gh.get_goal_id().id)

    def _check_cancel(self, gh):
        gid = gh.get_goal_id().id  # takes actionlib's lock: never while holding self._lock (see _goal_cb)
        with self._lock:
            stop = gid in self._cancelled
        if stop:
            raise Preempted()
        why = self.robot_stopped()
        if why:
            raise Aborted(f"robot: {why}", "robot")

    def _check_timed(self):
        """A timed pick before its close: the speed scaling dropped (the pendant's slider), so the
        arm arrives late and the timed close would miss: abort (cause robot) before closing."""
        with self._robot_lock:
            why = self.robot.why_not_timed()
        if why:
            raise Aborted(f"robot: {why} (it dropped during the approach: aborted before the close)", "robot")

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
                res.success, res.reason, res.cause = False, "cancelled: arm stopped", "preempted"
                gh.set_canceled(res, res.reason)
            except (Aborted, PlanningError, MotionError, GripperError) as e:
                self.arm.cancel_all_goals()
                res.success, res.reason = False, str(e)
                res.cause = getattr(e, "cause", "") or ("reach" if isinstance(e, PlanningError) else "internal")
                rospy.logwarn("movement: goal failed: %s", e)
                gh.set_aborted(res, res.reason)
            except Exception as e:  # never leave a goal dangling
                self.arm.cancel_all_goals()
                res.success, res.reason, res.cause = False, f"internal error: {e}", "internal"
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

    def _show_path(self, traj, what: str):
        """The planned TCP path as a line strip in rviz (~planned_path, planning frame)."""
        m = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns="planned_path", id=0)
        m.header.frame_id, m.header.stamp = self.plan_frame, rospy.Time.now()
        m.pose.orientation.w, m.scale.x = 1.0, 0.004
        m.color = ColorRGBA(1.0, 0.6, 0.0, 1.0) if self.dry_run else ColorRGBA(0.2, 0.8, 1.0, 0.8)
        m.text = what
        for q in traj.q[:: max(1, len(traj.q) // 100)]:
            p = self.kin.fk(q)[:3, 3]
            m.points.append(Point(*map(float, p)))
        self.pub_path.publish(m)

    def _run(self, traj, gh, what, on_tick=None, start: float = 0.0, from_current: bool = False):
        """Execute a planned trajectory through the arm's action (from sim time `start` if given;
        `from_current`: from wherever the arm is, cv.trajectory_msg); preemptable; aborted with the
        reason when the robot stops. A dry run shows it and stops."""
        self._show_path(traj, what)
        if self.dry_run:
            raise Aborted(f"dry run: the {what} was planned ({traj.duration:.2f} s, shown on ~planned_path) and not "
                          "executed", "dry_run")
        self.arm.send_goal(FollowJointTrajectoryGoal(trajectory=cv.trajectory_msg(traj, self.joint_names, start,
                                                                                 from_current)))
        with self._robot_lock:
            scaling = max(self.robot.scaling, 0.05)
        span = max(rospy.get_time(), start) - rospy.get_time() + traj.duration / scaling + 10.0
        end, wall_end = rospy.get_time() + span, _wall_deadline(span)
        while True:
            if self.arm.simple_state == SimpleGoalState.DONE:  # finished, its result received
                st = self.arm.get_state()
                break
            self._check_cancel(gh)
            if on_tick is not None:
                on_tick()
            if rospy.get_time() > end or time.time() > wall_end:
                raise Aborted(f"{what}: the arm did not finish in time", "robot")
            time.sleep(self.poll)
        if st != GoalStatus.SUCCEEDED:
            r = self.arm.get_result()
            why = self.robot_stopped()
            raise Aborted(f"{what}: the arm controller ended the motion ({GoalStatus.to_string(st)}"
                          f"{': ' + r.error_string if r is not None and r.error_string else ''})"
                          f"{'; robot: ' + why if why else ''}", "robot")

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
        contact, send = self.follow_cfg.close_timing(self.closing_time, self.open_gap, self.lip_diameter)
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
                        raise Aborted(f"no follow plan: {e}", "reach") from e
                    rospy.loginfo("movement: no follow grasping at the point's time (%s): planning the earliest", e)
            if rospy.get_time() <= start - 0.005:
                break
            lead *= 2.0  # a loaded machine: plan again, further ahead
        else:
            raise Aborted("planning took longer than the send lead three times: the follow timing is lost", "timing")
        res.planned_duration = plan.t_grasp - start
        self._feedback(gh, MovementFeedback.PLANNED)
        run = FollowExecution(plan, start, send)
        with self._update_lock:
            self._follow_update = None  # one for an earlier pick

        def tick():
            if not run.sent:
                self._check_timed()
            with self._update_lock:
                upd, self._follow_update = self._follow_update, None
            if upd is not None and not run.sent:
                new = self._take_over(run, upd, contact)
                if new is not None:
                    run.take_over(*new)
            for due in run.tick(rospy.get_time()):
                if due == "close":
                    gap, want = self.gap(), self._approach_gap()
                    if gap is not None and gap > want + 0.003:
                        rospy.logwarn("movement: the fingers were at %.1f mm, not %.1f, when the follow's close was "
                                      "sent: the pads touch the lip late", 1000 * gap, 1000 * want)
                    self._close_for_pick()
                elif due == "reached":
                    res.target_reached_time = run.reached_time
                    self._feedback(gh, MovementFeedback.TARGET_REACHED)

        self._feedback(gh, MovementFeedback.EXECUTING)
        self._run(run.plan.trajectory, gh, "follow", on_tick=tick, start=run.start)
        if not run.sent:
            raise Aborted("the follow trajectory ended before the close time", "timing")
        held, gap = self._finish_close(gh, res, hi=self._approach_gap() - 0.005)
        self._feedback(gh, MovementFeedback.MOVING_HOME)
        # the follow's own lift is low (joint accelerations); up clear of the other bottles, then
        # home; where the follow ended near the edge of the reach the straight lift may not fit:
        # then home directly (it rises on the way)
        try:
            back = self.planner.plan_after_pick(self.settled_joints(), bool(held), gap=gap)
        except PlanningError:
            back = self.planner.plan_home(self.joints(), gap=gap)
        self._run(back, gh, _phases_name(back), from_current=True)
        res.success = bool(held)
        if not held:
            res.cause = "grasp"
            res.reason = (f"the gripper closed on nothing (gap {1000 * res.gripper_gap:.1f} mm) while following: "
                          "no bottle between the fingers at the close")

    def _approach_gap(self) -> float:
        """The fingers' gap for a follow's approach (follow.approach_gap; fully open without it)."""
        return self.follow_cfg.pads_gap(self.open_gap)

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

    def _take_over(self, run: FollowExecution, upd, contact):
        """Replan a follow being executed for a corrected lip `upd`, from the arm's commanded state
        at the first trajectory sample at least send_lead ahead; the arm controller lets the new
        trajectory take over at its stamp. Returns the new (plan, start), or None (too late, not
        plannable, or planning took too long)."""
        plan, start = run.plan, run.start
        now = rospy.get_time()
        tr = plan.trajectory
        k = int(np.searchsorted(tr.t, now + self.send_lead - start))
        if k >= len(tr.t) or not run.can_take_over(start + float(tr.t[k])):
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
        the top of the free stroke's window). Returns (held, gap)."""
        try:
            held = self._grip_finish("gripper close", gh)
        finally:
            self._learn_closing_time(hi=hi)
        res.gripper_done_time = rospy.get_time()
        res.gripper_gap = self.gap() if self.gap() is not None else float("nan")
        self._feedback(gh, MovementFeedback.GRIPPER_DONE)
        return held, self.gap()

    def _open_for_pick(self, target: Optional[float] = None):
        """Open fully, or to `target` (a follow's approach_gap): the close's timing counts the
        stroke from there. Sent at the start of the approach; done before the close."""
        if self.dry_run:  # nothing moves in a dry run, not even the fingers
            return
        target = self.open_gap if target is None else target
        gap = self.gap()
        if gap is None or abs(gap - target) > 0.001:
            self._grip_send(target, self.contract.gentle_effort)

    def _execute(self, gh, res):
        g = Goal.of(gh.get_goal())
        if g.pick:
            if self.gstate.holding:
                # opening for the pick would drop it wherever the arm is: a held bottle is released
                # over the bin only (a place goal)
                raise Aborted(f"the gripper holds something (gap {1000 * (self.gap() or 0):.1f} mm): place it first",
                              "gripper")
            self._open_for_pick(self._approach_gap() if g.follow else None)
        if g.follow:
            return self._execute_follow(gh, g, res)
        p = self._point(g)
        q0 = self.joints()
        t0 = rospy.get_time()
        if g.pick:
            try:
                plan = self.planner.plan_pick(q0, p)
            except PlanningError as e:
                raise Aborted(f"no pick plan: {e}", "reach") from e
            res.planned_duration = plan.duration
            self._feedback(gh, MovementFeedback.PLANNED)
            # the close may start during the descent's end (motion.yaml grasp.close_overlap, bounded
            # so the closing fingers still leave the lip close_clearance each side on arrival)
            overlap = self.cfg.wait_close_overlap(self.open_gap, self.closing_time, self.lip_diameter)
            t_close = wait_close_time(g, self.closing_time, t0, plan.duration, overlap)
            sent = {"close": False}

            def tick():
                if not sent["close"] and g.timed:
                    self._check_timed()
                if not sent["close"] and rospy.get_time() >= t_close:
                    self._finish_open()
                    self._close_for_pick()
                    sent["close"] = True

            self._feedback(gh, MovementFeedback.EXECUTING)
            self._run(plan.trajectory, gh, "approach", on_tick=tick)
            res.target_reached_time = rospy.get_time()
            self._feedback(gh, MovementFeedback.TARGET_REACHED)
            wall_end = _wall_deadline(max(0.0, t_close - rospy.get_time()) + 1.0)
            while not sent["close"]:  # wait for the close time at the grasp pose
                self._check_cancel(gh)
                if time.time() > wall_end:
                    raise Aborted("the clock stopped while waiting for the close time", "timing")
                tick()
                time.sleep(self.poll)
            held, gap = self._finish_close(gh, res)
            back = self.planner.plan_after_pick(self.settled_joints(), bool(held), gap=gap)
        else:
            gap = self.gap()
            try:
                tr = self.planner.plan_place(q0, p, gap=gap)
            except PlanningError as e:
                raise Aborted(f"no place plan: {e}", "reach") from e
            res.planned_duration = tr.duration
            self._feedback(gh, MovementFeedback.PLANNED)
            if tr.duration > g.max_duration:
                raise Aborted(f"the motion to the point takes {tr.duration:.3f} s, more than max_duration "
                              f"{g.max_duration:.3f} s", "timing")
            # release in flight (motion.yaml place.release_radius): sent while the arm decelerates
            # onto the point, once the bottle would land within the radius; on arrival while the
            # speed slider is below 100 % (the motion's timing is then the scaled controller's)
            with self._robot_lock:
                full_speed = self.robot.scaling >= 1.0 - 1e-3
            t_release = self.planner.release_time(tr, p) if full_speed else tr.duration
            released = {"sent": False}
            t_start = rospy.get_time()

            def release():  # once: in flight (tick) or on arrival
                if not released["sent"]:
                    self._grip_send(self.cfg.release_gap, self.contract.gentle_effort)
                    released["sent"] = True

            def tick():
                if rospy.get_time() >= t_start + t_release:
                    release()

            self._feedback(gh, MovementFeedback.EXECUTING)
            self._run(tr, gh, "place", on_tick=tick if t_release < tr.duration else None)
            res.target_reached_time = rospy.get_time()
            self._feedback(gh, MovementFeedback.TARGET_REACHED)
            try:
                release()
                self._grip_finish("release", gh)
            finally:
                if self._learn_from_release:
                    # opening from the lip: free of contact from just above the widest lip
                    self._learn_closing_time("release", lo=0.03, hi=self.cfg.release_gap - 0.003)
            res.gripper_done_time = rospy.get_time()
            res.gripper_gap = self.gap() if self.gap() is not None else float("nan")
            self._feedback(gh, MovementFeedback.GRIPPER_DONE)
            held, gap = True, self.cfg.release_gap
            back = self.planner.plan_after_place(self.settled_joints(), gap=gap)
        self._feedback(gh, MovementFeedback.MOVING_HOME)
        self._run(back, gh, _phases_name(back), from_current=True)
        res.success = bool(held)
        if not held:
            res.cause = "grasp"
            res.reason = (f"the gripper closed on nothing (gap {1000 * res.gripper_gap:.1f} mm): no bottle between the "
                          "fingers at the close")

    def _finish_open(self):
        """Before the pick's close: the opening sent at the approach's start is done (its result
        read, so the gripper's state knows it), or is replaced by the close."""
        if self.grip.simple_state == SimpleGoalState.DONE:
            r = self.grip.get_result()
            if r is not None:
                with self._grip_lock:
                    self.gstate.result(rospy.get_time(), r.position, r.stalled)
                    self._grip_goal_id = None

    def _srv_home(self, _req):
        ok, msg, _ = self._move_joints(self.cfg.home_joints, "go home")
        return TriggerResponse(success=ok, message="home" if ok else msg)

    def _srv_move_to_joints(self, req):
        q = np.asarray(req.joints, float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            return MoveToJointsResponse(success=False, message=f"6 finite joint positions needed, got {list(req.joints)}")
        if np.any(q < self.limits.lower - 1e-9) or np.any(q > self.limits.upper + 1e-9):
            return MoveToJointsResponse(success=False, message="joints outside the planning limits")
        ok, msg, dur = self._move_joints(q, (req.name or "move to joints")[:60])
        return MoveToJointsResponse(success=ok, message=msg, duration=dur)

    def _srv_set_home(self, req):
        """Make `joints` the observation pose (where go_home, picks and places return) and move the
        arm there; the old one stays if the move fails (the controller's home_joints auto)."""
        q = np.asarray(req.joints, float)
        try:
            q = parse_home_joints(list(q), self.limits)
        except MotionError as e:
            return MoveToJointsResponse(success=False, message=str(e))
        if q is None:
            return MoveToJointsResponse(success=False, message="6 joint positions needed, got none")
        ok, msg, dur = self._move_joints(q, (req.name or "new observation pose")[:60])
        if ok:
            self.cfg = dataclasses.replace(self.cfg, home_joints=q)
            self.planner.cfg = self.cfg
            rospy.loginfo("movement: the observation pose is now %s (%s)", np.round(q, 4).tolist(), req.name or "set_home")
        return MoveToJointsResponse(success=ok, message=msg, duration=dur)

    def _move_joints(self, q1, what: str):
        """A collision-checked joint-space move outside any goal: (ok, message, planned s)."""
        why = self.robot_stopped()
        if why:
            return False, f"robot: {why}", 0.0
        with self._lock:
            busy = self._active is not None or self._pending is not None or self._homing
            if not busy:
                self._homing = True
        if busy:
            return False, "busy with a movement goal", 0.0
        try:
            why, dur = f"the arm did not reach the {what}'s pose", 0.0
            for _ in range(2):  # once more if the arm controller refused the start (the arm still moving)
                try:
                    tr = self.planner.move_joints(self.settled_joints(), np.asarray(q1, float), what, self.gap())
                    dur = tr.duration
                    self._show_path(tr, what)
                    if self.dry_run:
                        return False, f"dry run: the {what} was planned ({tr.duration:.2f} s) and not executed", dur
                    # from where the arm is: after a blocked motion it may be pressed against a
                    # bottle and never quite at rest (a plan's point 0 would be refused)
                    self.arm.send_goal_and_wait(FollowJointTrajectoryGoal(
                        trajectory=cv.trajectory_msg(tr, self.joint_names, from_current=True)),
                                                rospy.Duration(tr.duration / max(self.robot.scaling, 0.05) + 10.0))
                except (PlanningError, MotionError, Aborted) as e:
                    return False, str(e), dur
                if self.arm.get_state() == GoalStatus.SUCCEEDED:
                    return True, f"{what}: done", dur
                r = self.arm.get_result()
                why = (f"{what}: the arm controller ended the motion ({GoalStatus.to_string(self.arm.get_state())}"
                       f"{': ' + r.error_string if r is not None and r.error_string else ''})")
                rospy.logwarn("movement: %s", why)
                if self.robot_stopped():
                    break
            return False, why, dur
        finally:
            with self._lock:
                self._homing = False
