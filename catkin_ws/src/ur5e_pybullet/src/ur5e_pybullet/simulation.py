"""The simulated station as one object: world, belt, arm, gripper, camera, bottles (ROS-free).

:class:`Simulation` owns a PyBullet client in DIRECT mode (no GUI) and advances it in fixed
steps. It is not thread-safe: one thread (the bridge's main loop) calls it.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
import pybullet as pb

from conveyor_belt_description.path import BeltPath
from ur5e_motion.pybullet_model import LoadedBody, resolve_package_uris

from .arm import ArmController, GoalOutcome
from .belt import BeltDrive
from .bottles import BinRegion, BottleRegistry
from .camera import RENDERERS, CameraIntrinsics, Lighting, SimCamera, load_egl
from .errors import ModelError
from .faults import Fault, FaultInjector
from .gripper import GripperSim
from .layout_check import belt_conflicts, belt_hides
from .render import InProcessRenderer, ProcessRenderer

ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)


@dataclass
class SimConfig:
    """Everything the simulation is built from. Lengths in m, angles in rad, times in s."""

    urdf: str
    find_package: Optional[object] = None
    prefix: str = ""
    physics_hz: float = 240.0
    solver_iterations: int = 30
    initial_joints: Sequence[float] = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
    joint_effort: Sequence[float] = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    # belt (path args must match the xacro's)
    belt_shape: str = "straight"
    belt_length: float = 2.0
    belt_width: float = 0.30
    belt_radius: float = 0.6
    belt_speed: float = 0.10
    belt_friction: float = 0.8
    belt_acceleration: float = 0.5
    # bin
    bin_inner_x: float = 0.30
    bin_inner_y: float = 0.30
    bin_wall_height: float = 0.20
    # gripper
    stroke: float = 0.085
    closing_time: float = 0.85
    max_force: float = 235.0
    # camera (true values; calibration must find them)
    camera_enabled: bool = True
    camera: CameraIntrinsics = field(default_factory=lambda: CameraIntrinsics.from_fov(640, 480, 60.0))
    camera_rate: float = 15.0
    camera_noise: float = 0.0
    camera_mount_xyz: Sequence[float] = (0.0, 0.0, 0.0)   # true - nominal, in the nominal optical frame
    camera_mount_rpy: Sequence[float] = (0.0, 0.0, 0.0)
    camera_latency: float = 0.05   # sim s from the state a frame shows to its publication
    render_process: bool = True     # render in separate processes (the other core)
    render_workers: int = 2         # render processes, frames in turn
    renderer: str = "tiny"          # "tiny" (TinyRenderer) or "egl" (OpenGL, PyBullet's eglRenderer plugin)
    lighting: Lighting = field(default_factory=Lighting)
    seed: int = 0
    faults: Sequence[Fault] = ()   # a fault schedule (ur5e_pybullet.faults), sim times


class Simulation:
    """The station in PyBullet. See :class:`SimConfig`."""

    def __init__(self, cfg: SimConfig):
        self.cfg = cfg
        if cfg.renderer not in RENDERERS:
            raise ModelError(f"unknown renderer {cfg.renderer!r} (one of {', '.join(RENDERERS)})")
        self.client = pb.connect(pb.DIRECT)
        cid = self.client
        # EGL in this client (rendering here, or images of it: the data set) must come before any body
        self.why_not_egl = load_egl(pb, cid) if cfg.renderer == "egl" and not cfg.render_process else None
        self.dt = 1.0 / float(cfg.physics_hz)
        self.t = 0.0
        self.steps = 0
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSolverIterations=cfg.solver_iterations,
                                     numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=cid)
        self.robot = LoadedBody(cid, cfg.urdf, fixed_base=True, find_package=cfg.find_package)
        P = cfg.prefix
        self.arm_joint_names = [P + n for n in ARM_JOINTS]
        self.finger_joint_names = [P + "left_finger_joint", P + "right_finger_joint"]
        arm_idx = [self.robot.joint(n) for n in self.arm_joint_names]
        self.arm = ArmController(pb, cid, self.robot.id, arm_idx, cfg.joint_effort)
        self.arm.reset(cfg.initial_joints)
        # every other movable joint (fingers) is driven by the gripper; none is left free
        self.gripper = GripperSim(
            pb, cid, self.robot.id, self.robot.joint(self.finger_joint_names[0]),
            self.robot.joint(self.finger_joint_names[1]), self.robot.link(P + "left_pad"),
            self.robot.link(P + "right_pad"), self.robot.link(P + "robotiq_coupling"),
            stroke=cfg.stroke, closing_time=cfg.closing_time, max_force=cfg.max_force)
        # belt
        conv_p, conv_q = self.robot.link_pose(P + "conveyor_link")
        yaw = pb.getEulerFromQuaternion(conv_q)[2]
        self.belt_path = BeltPath(cfg.belt_shape, cfg.belt_length, cfg.belt_width, cfg.belt_radius,
                                  np.array(conv_p), yaw)
        self.belt = BeltDrive(pb, cid, self.belt_path, self.robot.id, self.robot.link(P + "conveyor_belt_link"),
                              friction=cfg.belt_friction, acceleration=cfg.belt_acceleration)
        self.belt.set_speed(cfg.belt_speed, immediate=True)
        bin_p, _ = self.robot.link_pose(P + "dropoff_bin_link")
        conflicts = belt_conflicts(self.belt_path, self.robot.link_pose(P + "base_link")[0], bin_p)
        if conflicts:
            pb.disconnect(physicsClientId=cid)
            raise ModelError(f"this belt ({cfg.belt_shape}, {cfg.belt_length} m long"
                             + (f", radius {cfg.belt_radius} m" if cfg.belt_shape == "arc" else "")
                             + ") does not fit the station: " + "; ".join(conflicts))
        # what the belt hides from the camera (the calibration boards): the bridge logs it
        boards = {n: P + n for n in ("checkerboard", "charuco_board")}
        self.layout_warnings = belt_hides(self.belt_path, {
            n: tuple(np.r_[lo[:2], hi[:2]]) for n, link in boards.items() if link in self.robot.links
            for lo, hi in [pb.getAABB(self.robot.id, self.robot.link(link), physicsClientId=cid)]})
        self.bottles = BottleRegistry(pb, cid, self.belt_path,
                                      BinRegion(np.array(bin_p), cfg.bin_inner_x / 2, cfg.bin_inner_y / 2,
                                                cfg.bin_wall_height),
                                      find_package=cfg.find_package)
        # camera
        self.camera_link = self.robot.link(P + "camera_optical_frame")
        self.renderer = None
        if cfg.camera_enabled:
            if cfg.render_process:
                self.renderer = ProcessRenderer(resolve_package_uris(cfg.urdf, cfg.find_package), cfg.camera,
                                                cfg.camera_noise, cfg.seed, cfg.lighting, cfg.render_workers,
                                                renderer=cfg.renderer)
            else:
                self.renderer = InProcessRenderer(SimCamera(pb, cid, cfg.camera, noise_sigma=cfg.camera_noise,
                                                            seed=cfg.seed, lighting=cfg.lighting,
                                                            renderer=self.image_renderer), self.why_not_egl)
        self.camera_period = 1.0 / cfg.camera_rate if cfg.camera_rate > 0 else math.inf
        self.camera_latency = max(0.0, float(cfg.camera_latency))
        self._next_frame = 0.0
        self._frame_seq = 0
        self._in_flight = collections.deque()   # (seq, stamp, publish_at)
        self._last_publish = 0.0
        self._mount = (list(map(float, cfg.camera_mount_xyz)),
                       list(pb.getQuaternionFromEuler(list(map(float, cfg.camera_mount_rpy)))))
        self._moving_joints = [j for n, j in self.robot.joints.items()
                               if self.robot.joint_types[n] != pb.JOINT_FIXED]
        self.faults = FaultInjector(self, cfg.faults, seed=cfg.seed)

    # ---------------------------------------------------------------- stepping
    def step(self) -> Optional[GoalOutcome]:
        """One physics step. Returns the arm goal's outcome if it ended in this step."""
        if self.faults.pending:
            self.faults.step(self.t, self.dt)
        self.belt.step(self.dt, self.bottles.bodies_and_masses())
        outcome = self.arm.step(self.t)
        self.gripper.step(self.dt, self.bottles.live_bodies)
        pb.stepSimulation(physicsClientId=self.client)
        self.steps += 1
        self.t = self.steps * self.dt
        return outcome

    # ---------------------------------------------------------------- camera
    @property
    def image_renderer(self) -> str:
        """The renderer that draws this client's images ("egl" once its plugin is loaded here)."""
        return "egl" if self.cfg.renderer == "egl" and not self.cfg.render_process and self.why_not_egl is None \
            else "tiny"

    def bump_camera(self, xyz, rpy) -> None:
        """The camera knocked on its mount: the true optical frame moved by (xyz m, rpy rad),
        expressed in itself. The calibration is not told; the images show it."""
        q = pb.getQuaternionFromEuler(list(map(float, rpy)))
        self._mount = tuple(map(list, pb.multiplyTransforms(self._mount[0], self._mount[1], list(map(float, xyz)), q)))

    @property
    def camera_mount(self):
        """(xyz, quaternion xyzw) of the true optical frame in the URDF's nominal one (truth)."""
        return tuple(self._mount[0]), tuple(self._mount[1])

    def true_camera_pose(self):
        """True optical frame pose in the world: the URDF's nominal one times the mount error."""
        p, q = self.robot.link_pose(self.camera_link)
        return pb.multiplyTransforms(p, q, self._mount[0], self._mount[1])

    def snapshot(self):
        """What a frame taken now shows: joint positions, bottle poses, true camera pose."""
        cid = self.client
        js = pb.getJointStates(self.robot.id, self._moving_joints, physicsClientId=cid)
        joints = {j: s[0] for j, s in zip(self._moving_joints, js)}
        poses = {b.id: pb.getBasePositionAndOrientation(b.body, physicsClientId=cid) for b in self.bottles.live()}
        return joints, poses, self.true_camera_pose()

    def camera_frames(self):
        """Take a frame if one is due; return the frames due for publication now as a list of
        (stamp, image (h, w, 3) uint8). Blocks if a due frame is still being rendered.

        Camera faults act here: a frame captured during a dropout is neither rendered nor
        published; a latency fault delays its publication (never before the frame before it)."""
        if self.renderer is None:
            return []
        if self.t + 1e-9 >= self._next_frame:
            if not (self.faults.pending and self.faults.camera_dropped(self.t)):
                self._frame_seq += 1
                self.renderer.submit(self._frame_seq, self.snapshot())
                delay = self.faults.camera_delay(self.t) if self.faults.pending else 0.0
                self._last_publish = max(self._last_publish, self.t + self.camera_latency + delay)
                self._in_flight.append((self._frame_seq, self.t, self._last_publish))
            while self._next_frame <= self.t + 1e-9:
                self._next_frame += self.camera_period
        out = []
        while self._in_flight and self._in_flight[0][2] <= self.t + 1e-9:
            seq, stamp, _ = self._in_flight.popleft()
            out.append((stamp, self.renderer.wait(seq)))
        return out

    # ---------------------------------------------------------------- bottles
    def spawn_bottle(self, urdf, position, quat=(0, 0, 0, 1), name="", color=None, velocity=None,
                     lip_diameter=0.0, height=0.0):
        b = self.bottles.spawn(self.t, urdf, position, quat, name, color, velocity, lip_diameter, height)
        if self.renderer is not None:
            self.renderer.add_body(b.id, resolve_package_uris(urdf, self.cfg.find_package), b.color)
        return b

    def remove_bottle(self, bid):
        b = self.bottles.remove(bid, self.t)
        # its body is parked for reuse, not destroyed: a grasp on it would drag the arm along
        self.gripper.forget(b.body)
        if self.renderer is not None:
            self.renderer.remove_body(bid)
        return b

    # ---------------------------------------------------------------- state
    def joint_state(self):
        """(names, positions, velocities, efforts) of the arm and finger joints."""
        q, qd, eff = self.arm.state()
        (ql, qr), (vl, vr), (fl, fr) = self.gripper.finger_positions()
        names = self.arm_joint_names + self.finger_joint_names
        return (names, np.concatenate([q, (ql, qr)]), np.concatenate([qd, (vl, vr)]),
                np.concatenate([eff, (fl, fr)]))

    def update_bottles(self):
        events = self.bottles.update(self.t, self.gripper.attached)
        if self.renderer is not None:
            for e in events:
                if e.event == "removed":
                    self.renderer.remove_body(e.bottle.id)
        return events

    def close(self):
        if self.renderer is not None:
            self.renderer.close()
        try:
            pb.disconnect(physicsClientId=self.client)
        except pb.error:
            pass
