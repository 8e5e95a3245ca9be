"""Ground-truth sequences from the simulator core (evaluation side: it reads the simulator's
truth, which no controller-side code may do).

:func:`record` runs ``ur5e_pybullet.simulation.Simulation`` (no camera rendering, no ROS) with the
station's URDF, the arm at an observation pose, the belt at a speed, and bottles put on it by
``model_spawner``'s SpawnPlanner (spacing, jitters, seed) exactly as the spawner node does; the
belt is filled at the start so the view is full from the first frame. Bottles that passed
``remove_s`` (path position, m) are removed to keep the physics light. Every 1/record_hz s it
stores each upright-on-the-belt bottle's lip-top position, the belt speed and the true camera
pose. Sequences are cached as .npz files (keyed by their spec).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import subprocess
import time
from dataclasses import dataclass
from typing import Callable, Optional, Tuple

import numpy as np

from ur5e_motion.share import package_dir, share

FORMAT_VERSION = 3
# the observation pose of ur5e_pybullet/config/sim.yaml (camera ~0.30 m above the lips, looking down)
OBSERVATION_Q = (1.6040, -1.4548, 1.0207, -1.1367, -1.5708, -1.5376)


def find_package(name: str) -> str:
    """A package's share directory (rospkg), the simulator's resolver of package:// URIs."""
    return package_dir(name)


def station_urdf(**xacro_args) -> str:
    """The station URDF (xacro through ur5e_description's wrapper), e.g. belt_shape="arc"."""
    xacro = share("ur5e_description", "scripts", "xacro")
    top = share("ur5e_station_description", "urdf", "station.urdf.xacro")
    cmd = [xacro, top] + [f"{k}:={v}" for k, v in xacro_args.items()]
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def observation_joints(height: float, x: float = -0.22, y: float = 0.5, lip_z: float = 0.90,
                       seed=OBSERVATION_Q) -> Tuple[float, ...]:
    """Arm joints that put the camera `height` m above the lip plane at (x, y) in world, looking
    straight down like the default observation pose (ur5e_motion's closed-form IK within the
    planning limits; the camera mount from the URDF)."""
    from ur5e_motion.config import PlanningLimits, default_paths
    from ur5e_motion.kinematics import T_BASE_LINK_BASE, UR5eKinematics
    from ur5e_pybullet.simulation import SimConfig, Simulation

    sim = Simulation(SimConfig(urdf=_station(), find_package=find_package, initial_joints=list(seed),
                               camera_enabled=False, render_process=False))
    try:
        T_w_cam = _pose_matrix(*sim.true_camera_pose())
        T_w_t0 = _pose_matrix(*sim.robot.link_pose("tool0"))
        T_w_bl = _pose_matrix(*sim.robot.link_pose("base_link"))
    finally:
        sim.close()
    T_t0_cam = np.linalg.inv(T_w_t0) @ T_w_cam
    P = default_paths()
    kin = UR5eKinematics.from_yaml(P["kinematics"])
    lim = PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"])
    target = T_w_cam.copy()
    target[:3, 3] = [x, y, lip_z + height]
    T_base_tool0 = np.linalg.inv(T_w_bl @ T_BASE_LINK_BASE) @ target @ np.linalg.inv(T_t0_cam)
    return tuple(round(float(q), 6) for q in kin.ik_best(T_base_tool0, np.array(seed, float), lim))


def _station(**belt_args) -> str:
    key = json.dumps(belt_args, sort_keys=True)
    if key not in _URDF_CACHE:
        _URDF_CACHE[key] = station_urdf(**belt_args)
    return _URDF_CACHE[key]


@dataclass(frozen=True)
class SequenceSpec:
    """What to simulate. Lengths m, speeds m/s, times s."""

    shape: str = "straight"
    speed: float = 0.10
    spacing: float = 0.10
    duration: float = 10.0
    lateral_jitter: float = 0.02        # the spawner's default
    spacing_jitter: float = 0.0
    seed: int = 1
    belt_length: float = 0.0            # 0: 2.0 straight, 1.6 arc (the README's arc scenario)
    belt_radius: float = 0.6
    spawn_s: float = -0.6               # path position where bottles enter
    remove_s: float = 0.05              # bottles past this path position are removed
    record_hz: float = 60.0
    warmup: float = 0.25                # s simulated before recording (bottles settle)
    joints: Tuple[float, ...] = OBSERVATION_Q

    @property
    def length(self) -> float:
        return self.belt_length or (1.6 if self.shape == "arc" else 2.0)

    def key(self) -> str:
        d = dataclasses.asdict(self)
        d["version"] = FORMAT_VERSION
        return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


@dataclass
class GroundTruth:
    """times (T,) s; rows of (sample (K,), bottle (K,), lip (K, 3) world); belt_speed (T,);
    cam_pose (T, 4, 4) true optical frame pose in world; wall_s: simulation wall time."""

    spec: SequenceSpec
    times: np.ndarray
    sample: np.ndarray
    bottle: np.ndarray
    lip: np.ndarray
    belt_speed: np.ndarray
    cam_pose: np.ndarray
    wall_s: float = 0.0

    def __post_init__(self):
        self._start = np.searchsorted(self.sample, np.arange(len(self.times) + 1))
        self._per_bottle = None

    def at(self, i: int):
        """(bottle ids (B,), lips (B, 3)) at sample i."""
        a, b = self._start[i], self._start[i + 1]
        return self.bottle[a:b], self.lip[a:b]

    def index(self, t: float) -> int:
        return int(round((t - self.times[0]) * self.spec.record_hz))

    def position(self, bottle: int, t: float) -> Optional[np.ndarray]:
        """Lip of a bottle at time t (linear interpolation between samples), None if it was not
        on the belt then (or not recorded)."""
        if self._per_bottle is None:
            order = np.lexsort((self.sample, self.bottle))
            b = self.bottle[order]
            cuts = np.nonzero(np.diff(b))[0] + 1
            starts = np.concatenate([[0], cuts])
            ends = np.concatenate([cuts, [len(b)]])
            self._per_bottle = {int(b[s]): order[s:e] for s, e in zip(starts, ends)}
        rows = self._per_bottle.get(int(bottle))
        if rows is None:
            return None
        ts = self.times[self.sample[rows]]
        if t < ts[0] - 1e-9 or t > ts[-1] + 1e-9:
            return None
        k = int(np.searchsorted(ts, t - 1e-9))
        if k < len(ts) and abs(ts[k] - t) < 1e-6:
            return self.lip[rows[k]]
        if k == 0 or k >= len(ts) or self.sample[rows[k]] - self.sample[rows[k - 1]] != 1:
            return None
        w = (t - ts[k - 1]) / (ts[k] - ts[k - 1])
        return (1 - w) * self.lip[rows[k - 1]] + w * self.lip[rows[k]]

    def save(self, path: str) -> None:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        tmp = path + ".tmp.npz"
        np.savez_compressed(tmp, spec=json.dumps(dataclasses.asdict(self.spec)), times=self.times, sample=self.sample,
                            bottle=self.bottle, lip=self.lip, belt_speed=self.belt_speed, cam_pose=self.cam_pose,
                            wall_s=self.wall_s)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str) -> "GroundTruth":
        with np.load(path) as z:
            d = json.loads(str(z["spec"]))
            d["joints"] = tuple(d["joints"])
            return cls(SequenceSpec(**d), z["times"], z["sample"], z["bottle"], z["lip"], z["belt_speed"], z["cam_pose"],
                       float(z["wall_s"]))


def _pose_matrix(p, q) -> np.ndarray:
    x, y, z, w = q
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = p
    return T


_URDF_CACHE = {}


def record(spec: SequenceSpec, progress: Optional[Callable[[str], None]] = None) -> GroundTruth:
    """Simulate a sequence (see the module docstring)."""
    from model_spawner.bottle import BottleSpec, bottle_urdf
    from model_spawner.spawner import SpawnConfig, SpawnPlanner
    from ur5e_pybullet import bottles as B
    from ur5e_pybullet.simulation import SimConfig, Simulation

    belt_args = {"belt_shape": spec.shape, "belt_length": spec.length, "belt_radius": spec.belt_radius}
    t_wall = time.perf_counter()
    sim = Simulation(SimConfig(urdf=_station(**belt_args), find_package=find_package, initial_joints=list(spec.joints),
                               camera_enabled=False, render_process=False, belt_speed=spec.speed, seed=spec.seed,
                               **belt_args))
    try:
        path = sim.belt_path
        planner = SpawnPlanner(SpawnConfig(spacing=spec.spacing, spacing_jitter=spec.spacing_jitter,
                                           lateral_jitter=spec.lateral_jitter, seed=spec.seed, spawn_s=spec.spawn_s), path)
        urdf = bottle_urdf(BottleSpec())

        def spawn(s):
            p, q, c = planner.make(s)
            sim.spawn_bottle(urdf, p, q, color=c, velocity=path.surface_velocity(p, spec.speed))

        s = min(spec.remove_s, path.length / 2) - 0.01
        while s >= planner.spawn_s - 1e-9:
            spawn(s)
            s -= planner.next_gap
        sub = int(round(sim.cfg.physics_hz / spec.record_hz))
        if abs(sub * spec.record_hz - sim.cfg.physics_hz) > 1e-6:
            raise ValueError(f"record_hz {spec.record_hz} must divide the physics rate {sim.cfg.physics_hz}")
        n_warm = int(round(spec.warmup * sim.cfg.physics_hz / sub)) * sub
        n_rec = int(round(spec.duration * spec.record_hz))
        times, rows_s, rows_b, rows_p, speeds, poses = [], [], [], [], [], []
        for k in range(n_warm + n_rec * sub):
            sim.step()
            if (k + 1) % sub:
                continue
            sim.update_bottles()
            live = [b for b in sim.bottles.live() if b.state == B.ON_BELT]
            for b in list(sim.bottles.live()):
                if path.locate(b.last_pose[0])[0] > spec.remove_s:
                    sim.remove_bottle(b.id)
            s_new = planner.due([b.last_pose[0] for b in live])
            if s_new is not None:
                spawn(s_new)
            if k + 1 <= n_warm:
                continue
            i = len(times)
            times.append(sim.t)
            speeds.append(sim.belt.speed)
            poses.append(_pose_matrix(*sim.true_camera_pose()))
            for b in live:
                if path.locate(b.last_pose[0])[0] <= spec.remove_s:
                    rows_s.append(i)
                    rows_b.append(b.id)
                    rows_p.append(b.last_lip)
            if progress and i % int(spec.record_hz * 5) == 0:
                progress(f"  sim {spec.shape} v={spec.speed:.3f} s={spec.spacing:.3f}: {sim.t:.1f}/{spec.duration:.0f} s")
        return GroundTruth(spec, np.array(times), np.array(rows_s, dtype=np.int64), np.array(rows_b, dtype=np.int64),
                           np.array(rows_p, dtype=float).reshape(-1, 3), np.array(speeds), np.array(poses),
                           time.perf_counter() - t_wall)
    finally:
        sim.close()


def load_or_record(spec: SequenceSpec, cache_dir: Optional[str], progress=None) -> GroundTruth:
    """A cached sequence if one with this spec exists in cache_dir, else simulate (and cache)."""
    path = os.path.join(cache_dir, f"seq_{spec.key()}.npz") if cache_dir else None
    if path and os.path.exists(path):
        try:
            return GroundTruth.load(path)
        except Exception:  # a broken cache file: simulate again
            pass
    gt = record(spec, progress)
    if path:
        gt.save(path)
    return gt
