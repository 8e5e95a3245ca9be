"""ROS adapter of the simulator: makes the PyBullet station look like the real drivers.

Offers (names relative to the node's namespace):
  clock                       rosgraph_msgs/Clock at ~clock_rate (sim time of all nodes)
  joint_states                sensor_msgs/JointState (arm + fingers) at ~joint_state_rate
  ur5e/camera/image_raw       sensor_msgs/Image rgb8, rendered from the true camera pose,
  ur5e/camera/camera_info     stamped with the sim time of the render; camera_info is the
                              *calibration* (file at ~camera/info_url), not the simulator's truth
  <~arm_action>               control_msgs/FollowJointTrajectory (default: the UR driver's
                              scaled_pos_joint_traj_controller/follow_joint_trajectory)
  <~gripper_action>           control_msgs/GripperCommand (default gripper_controller/gripper_cmd)
  sim/ground_truth            ur5e_station_msgs/BottleStateArray   } evaluation and tests only:
  sim/bottle_events           ur5e_station_msgs/BottleEvent        } the controller side never
  sim/bottle_markers          visualization_msgs/MarkerArray       } subscribes to these
  sim/camera_mount_truth      geometry_msgs/TransformStamped       } (the true camera, latched)
  sim/camera_published        sensor_msgs/TimeReference            } (per frame: header.stamp the
                              image's stamp, time_ref the wall clock just before its publication:
                              where the perception latency's image transport starts)
  ur5e/camera/set_camera_info sensor_msgs/SetCameraInfo: a new calibration for camera_info
  sim/spawn_bottle, sim/delete_bottle, sim/set_belt_speed   world services
  sim/inject_fault            ur5e_station_msgs/InjectFault: schedule a fault of the plant or a
                              sensor at a sim time (ur5e_pybullet.faults); ~faults_file loads a
                              whole schedule at start. The controller side is never told
  diagnostics                 diagnostic_msgs/DiagnosticArray each sim second: real-time factor,
                              render and physics cost (the figures scripts/bench sim reports)

With ~driver real (station.launch driver:=real) it behaves like the real drivers instead
(ur5e_pybullet.robotiq, ur5e_pybullet.ur_driver; docs/simulation.md, "Driver profiles"):
  joint_states                the six arm joints only, at ~ur/joint_state_rate (500 Hz) of sim time,
                              in ros_control's (alphabetical) order
  sim/gripper_joint_states    the finger joints (for a robot_state_publisher feeding rviz)
  speed_scaling_factor        std_msgs/Float64 at ~ur/speed_scaling_rate
  ur_hardware_interface/robot_program_running  std_msgs/Bool, latched
  ur_hardware_interface/robot_mode, .../safety_mode   ur_dashboard_msgs, latched, on change
  ur_hardware_interface/dashboard/unlock_protective_stop, .../dashboard/play,
  ur_hardware_interface/resend_robot_program   std_srvs/Trigger
  sim/set_speed_slider        ur5e_station_msgs/SetSpeedSliderFraction: the pendant's slider
  <~gripper_name>             control_msgs/GripperCommand as robotiq_2f_gripper_action_server
                              (~min_gap, ~max_gap, ~min_effort, ~max_effort)
and no gripper_controller/gripper_cmd.

Bad input is refused with a reason: trajectory goals (validate_points; also a start more than
~max_start_delay ahead or longer than ~max_trajectory_duration), gripper goals, service requests
(spawns at NaN or beyond MAX_SPAWN_DISTANCE); a cancel stamped ahead of the clock counts as now.

Threading: one main loop owns PyBullet and steps it; ROS callbacks only validate what they
can from a snapshot and queue work for the loop, waiting for its answer where a reply is due.
"""
from __future__ import annotations

import math
import queue
import threading
import time
from typing import Callable

import actionlib
import numpy as np
import rospkg
import rospy
import yaml
from actionlib_msgs.msg import GoalID, GoalStatus
from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryFeedback,
    FollowJointTrajectoryResult,
    GripperCommandAction,
    GripperCommandFeedback,
    GripperCommandResult,
)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState, TimeReference
from sensor_msgs.srv import SetCameraInfo, SetCameraInfoResponse
from std_msgs.msg import Bool, Float64
from std_srvs.srv import Trigger, TriggerResponse
from trajectory_msgs.msg import JointTrajectoryPoint
from ur5e_station_msgs.msg import BottleEvent, BottleState, BottleStateArray
from ur5e_station_msgs.srv import (
    DeleteBottle,
    DeleteBottleResponse,
    InjectFault,
    InjectFaultResponse,
    SetBeltSpeed,
    SetBeltSpeedResponse,
    SetSpeedSliderFraction,
    SetSpeedSliderFractionResponse,
    SpawnBottle,
    SpawnBottleResponse,
)
from ur_dashboard_msgs.msg import RobotMode, SafetyMode
from visualization_msgs.msg import Marker, MarkerArray

from . import conversions as cv
from .bottles import STATE_NAMES
from .camera import CameraIntrinsics, Lighting
from .errors import SimError, TrajectoryError
from .faults import DRIVER_KINDS, FaultError, load_schedule, make_fault, params_from_yaml
from .pacing import Pacer
from .robotiq import STATUS_RATE, Registers2F85, ServerLogic, ServerParams
from .simulation import ARM_JOINTS, SimConfig, Simulation
from .trajectory import PiecewiseTrajectory, start_reference, validate_points
from .ur_driver import NOT_RUNNING, DriverError, JointStateResampler, URRobot

MAX_SPAWN_DISTANCE = 50.0  # m from the world origin along any axis: a spawn further away is refused
DRIVERS = ("legacy", "real")  # ~driver: the simulator's profile (docs/simulation.md, "Driver profiles")


def _resolve_url(url: str, rp: rospkg.RosPack) -> str:
    """camera_info_manager-style URL (file:///abs or package://pkg/rel) -> path."""
    if url.startswith("file://"):
        return url[len("file://"):]
    if url.startswith("package://"):
        pkg, _, rel = url[len("package://"):].partition("/")
        return rp.get_path(pkg) + "/" + rel
    return url


class _Call:
    """A function for the main loop to run, and a way for the caller to wait for its result."""

    def __init__(self, fn: Callable):
        self.fn, self.done, self.result, self.error = fn, threading.Event(), None, None

    def run(self):
        try:
            self.result = self.fn()
        except Exception as e:  # handed back to the waiting caller
            self.error = e
        self.done.set()

    def wait(self, timeout: float):
        if not self.done.wait(timeout):
            raise SimError(f"the simulator did not answer within {timeout} s")
        if self.error is not None:
            raise self.error
        return self.result


class _ActionServer(actionlib.ActionServer):
    """actionlib's ActionServer, except that a cancel request stamped ahead of the clock counts as
    stamped now: actionlib keeps the newest cancel stamp it has seen and cancels on arrival every
    later goal stamped before it, so one request stamped far ahead (garbage, a wrong clock) would
    refuse every goal for the rest of the run."""

    def internal_cancel_callback(self, goal_id):
        now = rospy.Time.now()
        if goal_id.stamp > now:
            rospy.logwarn_throttle(5.0, "sim: a cancel request on %s is stamped %.3f s ahead of the clock: taken as now",
                                   self.ns, (goal_id.stamp - now).to_sec())
            goal_id = GoalID(stamp=now, id=goal_id.id)
        super().internal_cancel_callback(goal_id)


class SimBridge:
    """Builds the simulation from private parameters and serves it. Call :meth:`run`."""

    def __init__(self):
        self.rp = rospkg.RosPack()
        g = lambda name, default: rospy.get_param("~" + name, default)  # noqa: E731
        urdf = rospy.get_param(g("robot_description_param", "robot_description"), None)
        if not urdf:
            raise SimError("no robot_description on the parameter server; load the station description first")
        layout = self._load_yaml(g("layout_file", self.rp.get_path("ur5e_station_description") + "/config/layout.yaml"))
        gripper = self._load_yaml(g("gripper_config", self.rp.get_path("robotiq_2f85_description") + "/config/robotiq_2f85.yaml"))
        limits = self._load_yaml(g("joint_limits_file", self.rp.get_path("ur5e_description") + "/config/ur5e/joint_limits.yaml"))
        self.prefix = g("prefix", "")
        jl = limits["joint_limits"]
        self.lower = np.array([jl[n]["min_position"] for n in ARM_JOINTS])
        self.upper = np.array([jl[n]["max_position"] for n in ARM_JOINTS])
        self.vmax = np.array([jl[n]["max_velocity"] for n in ARM_JOINTS])
        effort = [jl[n]["max_effort"] for n in ARM_JOINTS]

        w, h = int(g("camera/width", 640)), int(g("camera/height", 480))
        true = CameraIntrinsics.from_fov(w, h, float(g("camera/hfov_deg", 60.0)))
        true = CameraIntrinsics(w, h, float(g("camera/fx", true.fx)), float(g("camera/fy", true.fy)),
                                float(g("camera/cx", true.cx)), float(g("camera/cy", true.cy)),
                                list(g("camera/distortion", [0.0] * 5)))
        info_url = g("camera/info_url", "package://wrist_camera_description/config/nominal_640x480.yaml")
        try:
            self.claimed = CameraIntrinsics.from_calibration_yaml(_resolve_url(info_url, self.rp))
        except (OSError, ValueError, rospkg.ResourceNotFound) as e:
            raise SimError(f"cannot read camera_info from '{info_url}': {e}") from e
        if (self.claimed.width, self.claimed.height) != (w, h):
            rospy.logwarn("camera_info %s is for %dx%d but the camera renders %dx%d; scaling it",
                          info_url, self.claimed.width, self.claimed.height, w, h)
            sx, sy = w / self.claimed.width, h / self.claimed.height
            c = self.claimed
            self.claimed = CameraIntrinsics(w, h, c.fx * sx, c.fy * sy, (c.cx + 0.5) * sx - 0.5,
                                            (c.cy + 0.5) * sy - 0.5, c.D)
        belt_w = float(g("belt/width", layout["conveyor"]["width"]))
        self.driver = g("driver", "legacy")
        if self.driver not in DRIVERS:
            raise SimError(f"~driver must be one of {', '.join(DRIVERS)}, got {self.driver!r}")
        self.real = self.driver == "real"
        faults_file = g("faults_file", "")
        try:
            faults = load_schedule(faults_file) if faults_file else []
        except FaultError as e:
            raise SimError(f"~faults_file: {e}") from e
        bad = sorted({f.kind for f in faults if f.kind in DRIVER_KINDS}) if not self.real else []
        if bad:
            raise SimError(f"~faults_file: {', '.join(bad)} need(s) the driver:=real profile (~driver is {self.driver})")
        self.cfg = SimConfig(
            urdf=urdf, find_package=self.rp.get_path, prefix=self.prefix,
            physics_hz=float(g("physics_hz", 240.0)),
            initial_joints=list(g("initial_joints", [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])),
            joint_effort=effort,
            belt_shape=g("belt/shape", "straight"), belt_length=float(g("belt/length", 2.0)),
            belt_width=belt_w, belt_radius=float(g("belt/radius", 0.6)),
            belt_speed=float(g("belt/speed", 0.10)), belt_friction=float(g("belt/friction", 0.8)),
            belt_acceleration=float(g("belt/acceleration", 0.5)),
            bin_inner_x=layout["dropoff_bin"]["inner_x"], bin_inner_y=layout["dropoff_bin"]["inner_y"],
            bin_wall_height=layout["dropoff_bin"]["wall_height"],
            stroke=gripper["stroke"], closing_time=float(g("gripper/closing_time", gripper["closing_time"])),
            max_force=gripper["max_force"],
            camera_enabled=bool(g("camera/enabled", True)), camera=true,
            camera_rate=float(g("camera/rate", 15.0)), camera_noise=float(g("camera/noise_sigma", 0.0)),
            camera_mount_xyz=list(g("camera/mount_offset_xyz", [0.0, 0.0, 0.0])),
            camera_mount_rpy=list(g("camera/mount_offset_rpy", [0.0, 0.0, 0.0])),
            lighting=Lighting(**g("camera/lighting", {})),
            camera_latency=float(g("camera/latency", 0.05)),
            render_process=bool(g("render_process", True)),
            render_workers=int(g("render_workers", 2)),
            renderer=str(g("renderer", "tiny")),
            seed=int(g("seed", 0)),
            faults=faults,
        )
        self.rtf_target = float(g("real_time_factor", 1.0))
        self.pacer = Pacer(self.rtf_target)
        # trajectory goals that would keep the arm's action busy for ever are refused
        self.max_start_delay = float(g("max_start_delay", 60.0))             # s a stamped goal may start ahead
        self.max_trajectory_time = float(g("max_trajectory_duration", 600.0))  # s of time_from_start
        self.js_period = 1.0 / float(g("joint_state_rate", 125.0))
        # /clock: every node on sim time gets each one, and rospy publishing costs ~0.5 ms a
        # message in Python, so not every physics step
        self.clock_period = 1.0 / float(g("clock_rate", 125.0))
        self.gt_period = 1.0 / float(g("ground_truth_rate", 30.0))
        self.marker_period = 1.0 / float(g("marker_rate", 10.0))
        self.stats_period = float(g("stats_period", 10.0))
        self.camera_frame = g("camera/frame_id", self.prefix + "camera_optical_frame")
        self.sim = Simulation(self.cfg)
        rospy.loginfo("sim: station loaded (%d joints), physics %.0f Hz, camera %dx%d at %.1f Hz%s",
                      len(self.sim.robot.joints), self.cfg.physics_hz, w, h, self.cfg.camera_rate,
                      "" if self.cfg.camera_enabled else " (camera off)")
        for w_ in self.sim.layout_warnings:
            rospy.logwarn("sim: %s", w_)
        r = self.sim.renderer
        if r is not None:
            if r.why_not_egl:
                rospy.logwarn("sim: the EGL renderer does not work here (%s): frames are drawn by TinyRenderer",
                              r.why_not_egl)
            rospy.loginfo("sim: camera frames drawn by %s", {"egl": "OpenGL (EGL)", "tiny": "TinyRenderer"}[r.renderer])

        self._calls: "queue.Queue[_Call]" = queue.Queue()
        self._lock = threading.Lock()
        self._snapshot = (np.array(self.cfg.initial_joints, float), np.zeros(6))

        # publishers
        self.pub_clock = rospy.Publisher("clock", Clock, queue_size=10)
        self.pub_js = rospy.Publisher("joint_states", JointState, queue_size=10)
        self.pub_img = rospy.Publisher("ur5e/camera/image_raw", Image, queue_size=2)
        self.pub_info = rospy.Publisher("ur5e/camera/camera_info", CameraInfo, queue_size=2)
        self.pub_img_wall = rospy.Publisher("sim/camera_published", TimeReference, queue_size=10)
        self.pub_gt = rospy.Publisher("sim/ground_truth", BottleStateArray, queue_size=5)
        self.pub_events = rospy.Publisher("sim/bottle_events", BottleEvent, queue_size=100)
        self.pub_markers = rospy.Publisher("sim/bottle_markers", MarkerArray, queue_size=2)
        self.pub_diag = rospy.Publisher("diagnostics", DiagnosticArray, queue_size=5)
        # ground truth (evaluation and tests only): the true camera in the URDF's nominal optical frame
        self.pub_mount_truth = rospy.Publisher("sim/camera_mount_truth", TransformStamped, queue_size=2, latch=True)
        self._mount_published = None
        self._render_ms = []      # every frame's render time (ms), for percentiles
        self._step_s = 0.0        # wall time spent in physics steps
        self._frames = 0
        # services
        rospy.Service("sim/spawn_bottle", SpawnBottle, self._srv_spawn)
        rospy.Service("sim/delete_bottle", DeleteBottle, self._srv_delete)
        rospy.Service("sim/set_belt_speed", SetBeltSpeed, self._srv_belt)
        rospy.Service("sim/inject_fault", InjectFault, self._srv_fault)
        # camera_info_manager's service, as a camera driver offers it: a new calibration published
        # from now on (a recalibration on the station; the true camera does not change)
        rospy.Service("ur5e/camera/set_camera_info", SetCameraInfo, self._srv_set_camera_info)
        for f in faults:
            rospy.loginfo("sim: scheduled from %s: %s", faults_file, f.describe())
        # actions
        self.arm_goal = None     # the active FollowJointTrajectory goal handle
        self.grip_goal = None    # the active GripperCommand goal handle
        self._goal_seq = 0
        self._goal_handles = {}
        self.arm_as = _ActionServer(
            g("arm_action", "scaled_pos_joint_traj_controller/follow_joint_trajectory"),
            FollowJointTrajectoryAction, self._arm_goal_cb, self._arm_cancel_cb, auto_start=False)
        if self.real:
            self._init_real(g)
            self.grip_as = _ActionServer(self.gripper_name, GripperCommandAction, self._rq_goal_cb,
                                         self._rq_cancel_cb, auto_start=False)
        else:
            self.grip_as = _ActionServer(
                g("gripper_action", "gripper_controller/gripper_cmd"), GripperCommandAction,
                self._grip_goal_cb, self._grip_cancel_cb, auto_start=False)
        self.arm_as.start()
        self.grip_as.start()
        rospy.loginfo("sim: driver profile %s", self.driver)

    # ================================================================ driver:=real
    def _init_real(self, g):
        """The real drivers' contracts (docs/simulation.md, "Driver profiles")."""
        try:
            self.ur = URRobot(self.sim.arm, stop_time=float(g("ur/stop_time", 0.25)),
                              start_delay=float(g("ur/program_start_delay", 0.5)),
                              stop_trajectory_duration=float(g("ur/stop_trajectory_duration", 0.5)),
                              goal_outcome=g("ur/program_stop_goal", "preempted"))
            self.rq_params = ServerParams(float(g("min_gap", -0.017)), float(g("max_gap", 0.085)),
                                          float(g("min_effort", 30.0)), float(g("max_effort", 100.0)))
            self.js_resampler = JointStateResampler(float(g("ur/joint_state_rate", 500.0)))
        except (DriverError, ValueError) as e:
            raise SimError(f"driver:=real: {e}") from e
        # the scaled_pos_joint_traj_controller's constraints (ur5e_controllers.yaml)
        arm = self.sim.arm
        arm.default_goal_tol = float(g("ur/constraints/goal", 0.1))
        arm.default_goal_time_tol = float(g("ur/constraints/goal_time", 0.6))
        arm.stopped_vel_tol = float(g("ur/constraints/stopped_velocity_tolerance", 0.05))
        self.path_default = float(g("ur/constraints/trajectory", 0.2))
        self.arm_fb_period = 1.0 / float(g("ur/action_monitor_rate", 20.0))
        self.sim.faults.attach_driver(self.ur)
        names = self.sim.arm_joint_names
        self._js_order = sorted(range(len(names)), key=lambda i: names[i])   # ros_control's order
        self._js_msg = JointState(name=[names[i] for i in self._js_order])
        self.scaling_period = 1.0 / float(g("ur/speed_scaling_rate", 125.0))
        self._scaling_msg = Float64()
        self.rq_period = 1.0 / float(g("gripper_status_rate", STATUS_RATE))
        self.gripper_name = g("gripper_name", "gripper")
        self.rq_logic = ServerLogic(self.rq_params)
        self.rq_hw = Registers2F85(self.sim.gripper)
        self.rq_goal = None
        ns = "ur_hardware_interface/"
        self.pub_scaling = rospy.Publisher("speed_scaling_factor", Float64, queue_size=10)
        self.pub_running = rospy.Publisher(ns + "robot_program_running", Bool, queue_size=10, latch=True)
        self.pub_robot_mode = rospy.Publisher(ns + "robot_mode", RobotMode, queue_size=1, latch=True)
        self.pub_safety_mode = rospy.Publisher(ns + "safety_mode", SafetyMode, queue_size=1, latch=True)
        self.pub_grip_js = rospy.Publisher("sim/gripper_joint_states", JointState, queue_size=10)
        self._published_modes = (None, None, None)
        self._publish_driver_state()
        rospy.Service("sim/set_speed_slider", SetSpeedSliderFraction, self._srv_slider)
        rospy.Service(ns + "dashboard/unlock_protective_stop", Trigger, lambda req: self._trigger(self.ur.unlock))
        rospy.Service(ns + "dashboard/play", Trigger, lambda req: self._trigger(self.ur.play))
        rospy.Service(ns + "resend_robot_program", Trigger, lambda req: self._trigger(self.ur.resend_program))
        rospy.loginfo("sim: driver:=real: joint states at %.0f Hz (arm only), speed scaling at %.0f Hz, gripper "
                      "'%s' (gap %.3f..%.3f m, effort %.1f..%.1f N, status %.0f Hz)", self.js_resampler.rate,
                      1.0 / self.scaling_period, self.gripper_name, self.rq_params.min_gap, self.rq_params.max_gap,
                      self.rq_params.min_effort, self.rq_params.max_effort, 1.0 / self.rq_period)

    def _publish_driver_state(self):
        """robot_program_running, robot_mode, safety_mode: latched, each when it changes."""
        ur = self.ur
        now = (ur.program_running, ur.robot_mode, ur.safety_mode)
        old = self._published_modes
        if now[0] != old[0]:
            self.pub_running.publish(Bool(data=now[0]))
        if now[1] != old[1]:
            self.pub_robot_mode.publish(RobotMode(mode=now[1]))
        if now[2] != old[2]:
            self.pub_safety_mode.publish(SafetyMode(mode=now[2]))
        self._published_modes = now

    def _trigger(self, fn):
        """A std_srvs/Trigger service of the driver, run in the main loop at the current sim time."""
        try:
            ok, msg = self._run_in_loop(lambda: fn(self.sim.t))
        except SimError as e:
            return TriggerResponse(success=False, message=str(e))
        (rospy.loginfo if ok else rospy.logwarn)("sim: %s: %s", fn.__name__, msg)
        return TriggerResponse(success=ok, message=msg)

    def _srv_slider(self, req):
        f = req.speed_slider_fraction
        try:
            msg = self._run_in_loop(lambda: self.ur.set_speed_slider(f, self.sim.t))
        except (DriverError, SimError) as e:
            rospy.logwarn("sim: set_speed_slider refused: %s", e)
            return SetSpeedSliderFractionResponse(success=False)
        rospy.loginfo("sim: %s", msg)
        return SetSpeedSliderFractionResponse(success=True)

    def _real_after_step(self, sim, next_scaling, next_rq):
        """After each physics step under driver:=real: the driver's events, joint states at its
        rate, speed scaling, the gripper's status. Returns the next publication times."""
        ur = self.ur
        ur.step(sim.t)
        if ur.outcomes:
            for out, canceled in ur.outcomes:
                self._finish_arm(out, canceled=canceled)
            ur.outcomes.clear()
        if ur.events:
            for ev in ur.events:
                rospy.logwarn("sim: t=%.3f s robot: %s (program running %s, safety mode %d)", ev.t, ev.message,
                              ev.program_running, ev.safety_mode)
            ur.events.clear()
            self._publish_driver_state()
        q, qd, eff = sim.arm.state()
        with self._lock:
            self._snapshot = (q, qd)
        o = self._js_order
        samples = self.js_resampler.add(sim.t, q[o], qd[o], eff[o])
        if samples:
            js = self._js_msg
            js.effort = samples[0][3].tolist()
            for ts, qs, qds, _ in samples:
                ns = int(round(ts * 1e9))   # k / rate s, to the ns
                js.header.stamp.secs, js.header.stamp.nsecs = divmod(ns, 1_000_000_000)
                js.position, js.velocity = qs.tolist(), qds.tolist()
                self.pub_js.publish(js)
        if sim.t + 1e-9 >= next_scaling:
            next_scaling += self.scaling_period
            self._scaling_msg.data = ur.speed_scaling
            self.pub_scaling.publish(self._scaling_msg)
        if sim.t + 1e-9 >= next_rq:
            next_rq += self.rq_period
            self._rq_tick()
        return next_scaling, next_rq

    def _rq_goal_cb(self, gh):
        cmd = gh.get_goal().command

        def accept():
            # a SimpleActionServer: a new goal preempts the active one (preemptCB: setPreempted)
            if self.rq_goal is not None:
                rospy.loginfo("%s: Preempted", self.gripper_name)
                self.rq_goal.set_canceled(GripperCommandResult(), "")
            gh.set_accepted("")
            self.rq_goal = gh
            regs, msg = self.rq_logic.goal(cmd.position, cmd.max_effort)
            if regs is None:   # the real server's words; the goal stays active
                rospy.logwarn(msg)
                rospy.loginfo("%s No goal issued to gripper", self.gripper_name)
            else:
                rospy.loginfo(msg)
                self.rq_hw.command(*regs)
        self._calls.put(_Call(accept))

    def _rq_cancel_cb(self, gh):
        def cancel():   # preemptCB: the goal is preempted, the fingers go on to the last command
            if self.rq_goal == gh:
                rospy.loginfo("%s: Preempted", self.gripper_name)
                gh.set_canceled(GripperCommandResult(), "")
                self.rq_goal = None
        self._calls.put(_Call(cancel))

    def _rq_tick(self):
        """A status of the gripper: analysisCB for the active goal, and the finger joint states."""
        sim = self.sim
        st = self.rq_hw.status(sim.t)
        if self.rq_goal is not None:
            what, r = self.rq_logic.status(st)
            fields = dict(position=r.position, effort=r.effort, stalled=r.stalled, reached_goal=r.reached_goal)
            if what == "succeeded":
                rospy.loginfo("%s succeeded", self.gripper_name)
                self.rq_goal.set_succeeded(GripperCommandResult(**fields), "")
                self.rq_goal = None
            elif what == "aborted":
                rospy.logwarn("%s faulted with code: %x", self.gripper_name, st.gFLT)
                self.rq_goal.set_aborted(GripperCommandResult(**fields), "")
                self.rq_goal = None
            else:
                self.rq_goal.publish_feedback(GripperCommandFeedback(**fields))
        (ql, qr), (vl, vr), (fl, fr) = sim.gripper.finger_positions()
        js = JointState(name=sim.finger_joint_names, position=[ql, qr], velocity=[vl, vr], effort=[fl, fr])
        js.header.stamp = cv.stamp(sim.t)
        self.pub_grip_js.publish(js)

    @staticmethod
    def _load_yaml(path):
        try:
            with open(path) as f:
                return yaml.safe_load(f)
        except OSError as e:
            raise SimError(f"cannot read {path}: {e}") from e

    def _run_in_loop(self, fn, timeout=10.0):
        c = _Call(fn)
        self._calls.put(c)
        return c.wait(timeout)

    # ================================================================ arm action
    def _arm_goal_cb(self, gh):
        goal = gh.get_goal()
        res = FollowJointTrajectoryResult()
        names = list(goal.trajectory.joint_names)
        expected = self.sim.arm_joint_names
        if self.real and not self.ur.accepts_goals:   # the controller_stopper stopped the controller
            res.error_code, res.error_string = FollowJointTrajectoryResult.INVALID_GOAL, NOT_RUNNING
            rospy.logerr("sim: scaled_pos_joint_traj_controller: %s", NOT_RUNNING)
            gh.set_rejected(res, NOT_RUNNING)
            return
        try:
            if len(set(names)) != len(names):
                raise TrajectoryError(f"joint names repeat: {names}", TrajectoryError.INVALID_JOINTS)
            unknown = [n for n in names if n not in expected]
            if unknown:
                raise TrajectoryError(f"unknown joints {unknown}; this controller drives {expected}",
                                      TrajectoryError.INVALID_JOINTS)
            missing = [n for n in expected if n not in names]
            if missing:
                raise TrajectoryError(f"goal lacks joints {missing}; all of {expected} are needed",
                                      TrajectoryError.INVALID_JOINTS)
            order = [names.index(n) for n in expected]
            pts = cv.trajectory_waypoints(goal.trajectory, order)
            with self._lock:
                q_now = self._snapshot[0].copy()
            start = goal.trajectory.header.stamp.to_sec()
            now = self.sim.t
            # a stamped trajectory starts from where the arm is commanded at its stamp (it goes on
            # along what it does until then: trajectory replacement), also a stamp just passed
            q_ref = start_reference(start, q_now, self.sim.arm.setpoint_at)
            validate_points(pts, self.lower, self.upper, self.vmax, q_ref, expected)
            if start > 0 and start + pts[-1].t < now:
                raise TrajectoryError(
                    f"trajectory ended in the past (header stamp {start:.3f} s + {pts[-1].t:.3f} s < now {now:.3f} s)",
                    TrajectoryError.OLD_HEADER_TIMESTAMP)
            if start > 0 and start - now > self.max_start_delay:
                raise TrajectoryError(f"trajectory starts {start - now:.3f} s from now (header stamp {start:.3f} s); "
                                      f"at most {self.max_start_delay:g} s ahead is accepted")
            if pts[-1].t > self.max_trajectory_time:
                raise TrajectoryError(f"trajectory lasts {pts[-1].t:.3f} s; at most {self.max_trajectory_time:g} s "
                                      "is accepted")
            tol = {t.name: t for t in goal.goal_tolerance}
            ptol = {t.name: t for t in goal.path_tolerance}
            goal_tol = np.array([tol[n].position if n in tol else 0.0 for n in expected])
            path_tol = np.array([ptol[n].position if n in ptol else 0.0 for n in expected]) if ptol else None
            if self.real:   # the JTC's: 0 the controller's default, < 0 none
                goal_tol = np.where(goal_tol < 0, np.inf, goal_tol)
                p = np.zeros(len(expected)) if path_tol is None else path_tol
                path_tol = np.where(p < 0, np.inf, np.where(p > 0, p, self.path_default))
        except TrajectoryError as e:
            res.error_code, res.error_string = e.code, str(e)
            rospy.logwarn("sim: rejected trajectory goal: %s", e)
            gh.set_rejected(res, str(e))
            return
        gh.set_accepted("accepted")
        self._goal_seq += 1
        gid = self._goal_seq
        self._goal_handles[gid] = gh
        gtt = goal.goal_time_tolerance.to_sec()

        def start_goal():
            # a stamped goal starts at its stamp (until then the arm goes on along what it was
            # doing), an unstamped one now; a first segment before the first point starts from
            # where the arm is then
            if self.real and not self.ur.accepts_goals:   # stopped after it was accepted
                self._goal_handles.pop(gid, None)
                gh.set_canceled(FollowJointTrajectoryResult(), "")
                return
            t0 = start if start > 0 else self.sim.t
            if t0 > self.sim.t:
                q, qd, _ = self.sim.arm.setpoint_at(t0)
            else:
                q, qd, _ = self.sim.arm.state()
            traj = PiecewiseTrajectory.from_waypoints(pts, q, qd)
            old = self.sim.arm.start(gid, traj, t0, goal_tol, gtt, path_tol)
            self.arm_goal = gid
            if old is not None:
                self._finish_arm(old, canceled=True)

        self._calls.put(_Call(start_goal))

    def _arm_cancel_cb(self, gh):
        def cancel():
            for gid, h in list(self._goal_handles.items()):
                if h == gh:
                    if self.sim.arm.goal_id == gid:
                        out = self.sim.arm.cancel(self.sim.t)
                        if out is not None:
                            self._finish_arm(out, canceled=True)
                    else:  # accepted but not started yet, or already done
                        self._goal_handles.pop(gid, None)
                        st = gh.get_goal_status().status
                        if st in (GoalStatus.ACTIVE, GoalStatus.PREEMPTING, GoalStatus.PENDING, GoalStatus.RECALLING):
                            gh.set_canceled(FollowJointTrajectoryResult(), "cancelled before it started")
        self._calls.put(_Call(cancel))

    def _finish_arm(self, out, canceled=False):
        gh = self._goal_handles.pop(out.goal_id, None)
        if gh is None:
            return
        res = FollowJointTrajectoryResult(error_code=out.code, error_string=out.message)
        if canceled or out.preempted:
            gh.set_canceled(res, out.message)
        elif out.code == 0:
            gh.set_succeeded(res, "trajectory executed")
        else:
            rospy.logwarn("sim: trajectory goal aborted: %s", out.message)
            gh.set_aborted(res, out.message)
        if self.arm_goal == out.goal_id:
            self.arm_goal = None

    def _arm_feedback(self):
        gid = self.sim.arm.goal_id
        gh = self._goal_handles.get(gid) if gid is not None else None
        if gh is None:
            return
        q, qd, _ = self.sim.arm.state()
        dq, dqd, _ = self.sim.arm.desired
        fb = FollowJointTrajectoryFeedback()
        fb.header.stamp = cv.stamp(self.sim.t)
        fb.joint_names = self.sim.arm_joint_names
        fb.desired = JointTrajectoryPoint(positions=dq.tolist(), velocities=dqd.tolist())
        fb.actual = JointTrajectoryPoint(positions=q.tolist(), velocities=qd.tolist())
        fb.error = JointTrajectoryPoint(positions=(dq - q).tolist(), velocities=(dqd - qd).tolist())
        gh.publish_feedback(fb)

    # ================================================================ gripper action
    def _grip_goal_cb(self, gh):
        cmd = gh.get_goal().command
        if not (math.isfinite(cmd.position) and math.isfinite(cmd.max_effort)):
            gh.set_rejected(GripperCommandResult(), "gripper command must be finite numbers")
            rospy.logwarn("sim: rejected gripper goal with non-finite values")
            return
        if cmd.position < -1e-3 or cmd.position > self.cfg.stroke + 1e-3:
            msg = f"gripper position {cmd.position:.4f} m outside [0, {self.cfg.stroke}] m"
            gh.set_rejected(GripperCommandResult(), msg)
            rospy.logwarn("sim: rejected gripper goal: %s", msg)
            return
        gh.set_accepted("accepted")

        def start():
            if self.grip_goal is not None and self.grip_goal != gh:
                self.grip_goal.set_canceled(self._grip_result(), "preempted by a new gripper goal")
            self.sim.gripper.command(cmd.position, cmd.max_effort)
            self.grip_goal = gh
        self._calls.put(_Call(start))

    def _grip_cancel_cb(self, gh):
        def cancel():
            if self.grip_goal == gh:
                st = self.sim.gripper.status()
                self.sim.gripper.command(st.gap, self.sim.gripper.force)
                self.sim.gripper.moving = False
                gh.set_canceled(self._grip_result(), "cancelled: fingers stopped")
                self.grip_goal = None
        self._calls.put(_Call(cancel))

    def _grip_result(self, cls=GripperCommandResult):
        st = self.sim.gripper.status()
        return cls(position=st.gap, effort=st.effort, stalled=st.stalled, reached_goal=st.reached)

    def _grip_monitor(self, feedback: bool):
        if self.grip_goal is None:
            return
        st = self.sim.gripper.status()
        if not st.moving:
            self.grip_goal.set_succeeded(self._grip_result(),
                                         "stalled on an object" if st.stalled and not st.reached else "reached")
            self.grip_goal = None
        elif feedback:
            self.grip_goal.publish_feedback(self._grip_result(GripperCommandFeedback))

    # ================================================================ services
    def _srv_spawn(self, req):
        p, q = cv.pose_to_arrays(req.pose)
        color = (req.color.r, req.color.g, req.color.b, req.color.a)
        why = ""
        if not all(math.isfinite(c) for c in color):
            why = f"colour must be finite numbers, got {color}"
        elif not all(math.isfinite(v) and v >= 0 for v in (req.lip_diameter, req.height)):
            why = f"lip_diameter and height must be finite and >= 0, got {req.lip_diameter}, {req.height}"
        elif np.all(np.isfinite(p)) and np.max(np.abs(p)) > MAX_SPAWN_DISTANCE:
            why = f"spawn position {p.tolist()} is more than {MAX_SPAWN_DISTANCE:g} m from the world origin"
        if why:
            rospy.logwarn("sim: spawn refused: %s", why)
            return SpawnBottleResponse(success=False, message=why, id=0)

        stamp = req.stamp.to_sec()

        def spawn():
            vel, pos = None, p
            path = self.sim.belt_path
            if req.match_belt_velocity and path.on_footprint(p):
                if stamp > 0:  # carried on by the belt from where it was at `stamp`
                    s, lat = path.locate(p)
                    pos = path.point(s + self.sim.belt.speed * max(0.0, self.sim.t - stamp), lat)
                    pos[2] = p[2]
                vel = path.surface_velocity(pos, self.sim.belt.speed)
            b = self.sim.spawn_bottle(req.model_xml, pos, q, req.name, color, vel, req.lip_diameter, req.height)
            self._publish_event(b, "spawned", b.state, b.state)
            return b
        try:
            b = self._run_in_loop(spawn)
        except (SimError, ValueError) as e:
            rospy.logwarn("sim: spawn refused: %s", e)
            return SpawnBottleResponse(success=False, message=str(e), id=0)
        return SpawnBottleResponse(success=True, message=f"spawned {b.name}", id=b.id)

    def _srv_delete(self, req):
        by = getattr(req, "_connection_header", {}).get("callerid", "") or "an unknown caller"

        def delete():
            b = self.sim.remove_bottle(req.id)
            self._publish_event(b, "removed", b.state, b.state, by=by)
            rospy.loginfo("sim: bottle %d removed at the request of %s", b.id, by)
        try:
            self._run_in_loop(delete)
        except (KeyError, SimError) as e:
            return DeleteBottleResponse(success=False, message=str(e).strip("'\""))
        return DeleteBottleResponse(success=True, message=f"deleted bottle {req.id}")

    def _srv_belt(self, req):
        if not math.isfinite(req.speed) or abs(req.speed) > 2.0:
            return SetBeltSpeedResponse(success=False, message=f"belt speed must be finite and within +-2 m/s, got {req.speed}")
        self._run_in_loop(lambda: self.sim.belt.set_speed(req.speed))
        rospy.loginfo("sim: belt speed set to %.3f m/s", req.speed)
        return SetBeltSpeedResponse(success=True, message=f"belt ramping to {req.speed:.3f} m/s")

    def _srv_set_camera_info(self, req):
        c = req.camera_info
        try:
            if (c.width, c.height) != (self.claimed.width, self.claimed.height):
                raise ValueError(f"a {c.width}x{c.height} calibration for a {self.claimed.width}x{self.claimed.height} camera")
            K = list(c.K)
            if not all(math.isfinite(v) for v in list(K) + list(c.D)) or K[0] <= 0 or K[4] <= 0:
                raise ValueError("K and D must be finite, fx and fy positive")
            new = CameraIntrinsics(c.width, c.height, K[0], K[4], K[2], K[5], list(c.D))
        except (ValueError, IndexError, TypeError) as e:
            rospy.logwarn("sim: set_camera_info refused: %s", e)
            return SetCameraInfoResponse(success=False, status_message=str(e))
        self.claimed = new
        rospy.loginfo("sim: camera_info replaced (fx %.1f fy %.1f cx %.1f cy %.1f)", new.fx, new.fy, new.cx, new.cy)
        return SetCameraInfoResponse(success=True, status_message="camera_info updated")

    def _srv_fault(self, req):
        try:
            f = make_fault(req.kind, req.start, req.duration, params_from_yaml(req.params_yaml))
            if f.kind in DRIVER_KINDS and not self.real:
                raise FaultError(f"{f.kind} needs the driver:=real profile; this simulator runs driver:={self.driver}")
        except FaultError as e:
            rospy.logwarn("sim: inject_fault refused: %s", e)
            return InjectFaultResponse(success=False, message=str(e))
        try:
            f = self._run_in_loop(lambda: self.sim.faults.add(f, self.sim.t))
        except SimError as e:
            return InjectFaultResponse(success=False, message=str(e))
        rospy.loginfo("sim: fault scheduled: %s", f.describe())
        return InjectFaultResponse(success=True, message=f"scheduled {f.describe()}")

    # ================================================================ publishing
    def _publish_event(self, b, event, old, new, by=""):
        e = BottleEvent(id=b.id, name=b.name, event=event, old_state=old, new_state=new,
                        by=by or ("simulator" if event == "removed" else ""))
        e.header.stamp = cv.stamp(self.sim.t)
        e.header.frame_id = "world"
        e.position.x, e.position.y, e.position.z = b.last_pose[0]
        self.pub_events.publish(e)

    def _publish_mount_truth(self):
        xyz, q = self.sim.camera_mount
        if (xyz, q) == self._mount_published:
            return
        self._mount_published = (xyz, q)
        t = TransformStamped()
        t.header.stamp = cv.stamp(self.sim.t)
        t.header.frame_id, t.child_frame_id = "camera_optical_frame", "camera_optical_frame_true"
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = xyz
        t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = q
        self.pub_mount_truth.publish(t)

    def _publish_ground_truth(self):
        self._publish_mount_truth()
        msg = BottleStateArray()
        msg.header.stamp = cv.stamp(self.sim.t)
        msg.header.frame_id = "world"
        msg.belt_speed = self.sim.belt.speed
        for b in self.sim.bottles.recent(self.sim.t):
            s = BottleState(id=b.id, name=b.name, state=b.state, removed=b.removed,
                            lip_diameter=b.lip_diameter, height=b.height)
            s.pose = cv.pose_msg(*b.last_pose)
            s.lip.x, s.lip.y, s.lip.z = b.last_lip
            s.twist = cv.twist_msg(*b.last_twist)
            s.color = cv.color_msg(b.color)
            msg.bottles.append(s)
        self.pub_gt.publish(msg)

    def _publish_markers(self):
        arr = MarkerArray()
        clear = Marker(action=Marker.DELETEALL)
        clear.header.frame_id = "world"
        arr.markers.append(clear)
        for b in self.sim.bottles.live():
            m = Marker(type=Marker.CYLINDER, action=Marker.ADD, id=b.id, ns="sim_bottles")
            m.header.frame_id = "world"
            m.header.stamp = cv.stamp(self.sim.t)
            h = b.height if b.height > 0 else 0.15
            up = np.array(self.sim.bottles.pb.getMatrixFromQuaternion(b.last_pose[1])).reshape(3, 3)[:, 2]
            c = np.array(b.last_pose[0]) + up * h / 2
            m.pose = cv.pose_msg(c, b.last_pose[1])
            m.scale.x = m.scale.y = max(b.lip_diameter * 2.0, 0.03)
            m.scale.z = h
            m.color = cv.color_msg(b.color)
            m.frame_locked = False
            arr.markers.append(m)
        self.pub_markers.publish(arr)

    def _publish_joint_states(self):
        names, q, qd, eff = self.sim.joint_state()
        js = JointState()
        js.header.stamp = cv.stamp(self.sim.t)
        js.name = names
        js.position, js.velocity, js.effort = q.tolist(), qd.tolist(), eff.tolist()
        self.pub_js.publish(js)
        with self._lock:
            self._snapshot = (q[:6].copy(), qd[:6].copy())

    def _publish_diagnostics(self, wall_elapsed, sim_elapsed):
        r = np.array(self._render_ms[-2000:]) if self._render_ms else np.zeros(1)
        values = {
            "sim_time": f"{self.sim.t:.3f}",
            "real_time_factor": f"{sim_elapsed / wall_elapsed:.4f}" if wall_elapsed > 0 else "0",
            "camera_frames": str(self._frames),
            "render_ms_p50": f"{np.percentile(r, 50):.3f}",
            "render_ms_p99": f"{np.percentile(r, 99):.3f}",
            "physics_step_ms": f"{1000 * self._step_s / max(self.sim.steps, 1):.4f}",
            "bottles_live": str(len(self.sim.bottles.live())),
            "real_time_factor_target": f"{self.rtf_target:g}",
            "fell_behind": str(self.pacer.falls_behind),     # times the lag passed 0.5 s (then dropped)
            "behind_s": f"{self.pacer.behind_s:.2f}",        # wall s of lag dropped in all
            "render_process": str(self.cfg.render_process),
            "renderer": self.sim.renderer.renderer if self.sim.renderer is not None else "none",
            "frames_by_renderer": " ".join(f"{k}:{v}" for k, v in sorted(
                (self.sim.renderer.frames_by_renderer if self.sim.renderer is not None else {}).items())),
        }
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name="ur5e_sim: simulator",
                              message="running", hardware_id="pybullet")
        st.values = [KeyValue(k, v) for k, v in values.items()]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = cv.stamp(self.sim.t)
        self.pub_diag.publish(msg)

    # ================================================================ main loop
    def run(self):
        sim = self.sim
        next_js = next_gt = next_mk = next_fb = next_diag = next_clock = 0.0
        run_wall0, run_sim0 = time.monotonic(), sim.t
        self.pacer.reset(sim.t)
        stat_wall, stat_sim, stat_render, stat_frames = time.monotonic(), sim.t, 0.0, 0
        clock = Clock()
        next_scaling = next_rq = 0.0
        fb_period = self.arm_fb_period if self.real else 0.04
        if self.real:
            next_scaling, next_rq = self._real_after_step(sim, next_scaling, next_rq)
        else:
            self._publish_joint_states()
        while not rospy.is_shutdown():
            while True:
                try:
                    self._calls.get_nowait().run()
                except queue.Empty:
                    break
            s0 = time.perf_counter()
            outcome = sim.step()
            self._step_s += time.perf_counter() - s0
            if sim.t + 1e-9 >= next_clock:
                next_clock += self.clock_period
                clock.clock = cv.stamp(sim.t)
                self.pub_clock.publish(clock)
            if outcome is not None:
                self._finish_arm(outcome)
            if sim.faults.log:
                for t_f, what in sim.faults.log:
                    rospy.loginfo("sim: t=%.3f s %s", t_f, what)
                sim.faults.log.clear()
            if self.real:
                next_scaling, next_rq = self._real_after_step(sim, next_scaling, next_rq)
                if sim.t + 1e-9 >= next_fb:
                    next_fb = sim.t + fb_period
                    self._arm_feedback()
            else:
                if sim.t + 1e-9 >= next_js:
                    next_js += self.js_period
                    self._publish_joint_states()
                if sim.t + 1e-9 >= next_fb:
                    next_fb = sim.t + 0.04
                    self._arm_feedback()
                    self._grip_monitor(feedback=True)
                else:
                    self._grip_monitor(feedback=False)
            for t_img, img in sim.camera_frames():
                stat_render += sim.renderer.last_render_s
                stat_frames += 1
                self._frames += 1
                self._render_ms.append(1000.0 * sim.renderer.last_render_s)
                msg = cv.rgb_to_image_msg(img, t_img, self.camera_frame)
                published = rospy.Time.from_sec(time.time())
                self.pub_img.publish(msg)
                self.pub_img_wall.publish(TimeReference(header=msg.header, time_ref=published, source="wall"))
                self.pub_info.publish(cv.camera_info_msg(self.claimed, t_img, self.camera_frame))
            if sim.t + 1e-9 >= next_gt:
                next_gt += self.gt_period
                for ev in sim.update_bottles():
                    self._publish_event(ev.bottle, ev.event, ev.old_state, ev.new_state)
                    if ev.event == "state":
                        rospy.logdebug("sim: %s %s -> %s", ev.bottle.name, STATE_NAMES[ev.old_state],
                                       STATE_NAMES[ev.new_state])
                self._publish_ground_truth()
            if sim.t + 1e-9 >= next_mk:
                next_mk += self.marker_period
                if self.pub_markers.get_num_connections() > 0:
                    self._publish_markers()
            # pacing to the target real-time factor: never ahead of the wall clock; a lag of more
            # than 0.5 s is dropped, not caught up, and counted (pacing.py)
            self.pacer.tick(sim.t)
            if sim.t + 1e-9 >= next_diag:
                next_diag += 1.0
                self._publish_diagnostics(time.monotonic() - run_wall0, sim.t - run_sim0)
            now = time.monotonic()
            if now - stat_wall >= self.stats_period:
                rtf = (sim.t - stat_sim) / (now - stat_wall)
                rospy.loginfo("sim: t=%.1f s, real-time factor %.2f, %d frames, render %.1f ms/frame, %d bottles",
                              sim.t, rtf, stat_frames, 1000 * stat_render / max(stat_frames, 1),
                              len(sim.bottles.live()))
                stat_wall, stat_sim, stat_render, stat_frames = now, sim.t, 0.0, 0
        sim.close()
