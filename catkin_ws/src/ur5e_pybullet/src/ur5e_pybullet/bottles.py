"""Bottles in the simulated world: spawning from URDF, their states, removal (ROS-free).

States (ur5e_station_msgs/BottleState): ON_BELT (upright on the belt), GRASPED (attached to the
gripper), IN_BIN (inside the drop-off bin, upright or not), FALLEN (tipped over, or down on the
floor), DISCARDED (went past the belt's end into the discard area), FREE (anything else, e.g.
falling). Bodies that can no longer change anything are removed to keep the physics light:
discarded ones at once, fallen-to-the-floor ones and ones resting in the bin after a while; the
last state is kept in the record.
"""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from conveyor_belt_description.path import BeltPath
from ur5e_motion.pybullet_model import LoadedBody

from .errors import ModelError

ON_BELT, GRASPED, IN_BIN, FALLEN, DISCARDED, FREE = range(6)
STATE_NAMES = ("on_belt", "grasped", "in_bin", "fallen", "discarded", "free")

# Bottles are loaded with their fixed links merged into one rigid body (a multibody link per
# frame costs physics time for nothing: 19 bottles, 1.3 -> 0.7 ms a step); the lip frame's
# offset is read from the URDF instead.


def _rpy_matrix(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def lip_offset(urdf: str) -> Tuple[float, float, float]:
    """Position of the `lip_top` frame in the root link's frame, from the URDF's fixed joints."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as e:
        raise ModelError(f"bottle URDF is not valid XML: {e}") from e
    joints = {j.find("child").get("link"): j for j in root.findall("joint") if j.find("child") is not None}
    if "lip_top" not in joints:
        raise ModelError("bottle model has no link named 'lip_top' (the lip's top centre)")
    T = np.eye(4)
    link = "lip_top"
    while link in joints:
        j = joints[link]
        if j.get("type") != "fixed":
            raise ModelError("bottle model: lip_top must hang on fixed joints from the root link")
        o = j.find("origin")
        A = np.eye(4)
        if o is not None:
            A[:3, :3] = _rpy_matrix(*[float(v) for v in o.get("rpy", "0 0 0").split()])
            A[:3, 3] = [float(v) for v in o.get("xyz", "0 0 0").split()]
        T = A @ T
        link = j.find("parent").get("link")
    return tuple(float(v) for v in T[:3, 3])


def tilt(q) -> float:
    """Radians between a body's z axis and the world's vertical, for its orientation quaternion
    q = (x, y, z, w) (PyBullet's order): the z component of the rotated z axis is 1 - 2 (x^2 + y^2)."""
    x, y, z, w = q
    n = x * x + y * y + z * z + w * w
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y) / n)))


@dataclass

class BinRegion:
    """Inside of the drop-off bin: floor centre (3,) in the world, inner half sizes, wall height."""

    floor_center: np.ndarray
    half_x: float
    half_y: float
    wall_height: float

    def contains(self, p) -> bool:
        d = np.asarray(p, float) - self.floor_center
        return abs(d[0]) <= self.half_x and abs(d[1]) <= self.half_y and -0.03 <= d[2] <= self.wall_height + 0.05


@dataclass
class Bottle:
    id: int
    name: str
    body: int
    mass: float
    lip_offset: Tuple[float, float, float]
    inertial_pos: Tuple[float, float, float]
    inertial_orn: Tuple[float, float, float, float]
    lip_diameter: float
    height: float
    color: Tuple[float, float, float, float]
    spawn_time: float
    state: int = FREE
    removed: bool = False
    removed_time: float = math.inf
    state_since: float = 0.0
    last_pose: Tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    last_lip: Tuple = (0.0, 0.0, 0.0)
    last_twist: Tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    model: str = field(default="", repr=False)   # the URDF text it was spawned from (its body's pool)


@dataclass
class BottleEvent:
    t: float
    bottle: Bottle
    event: str          # "spawned", "state", "removed"
    old_state: int
    new_state: int
    position: Tuple[float, float, float]


class BottleRegistry:
    """Args:
        pb, client: pybullet module and client.
        belt: the belt path; bin_region: the drop-off bin's inside.
        find_package: resolver for package:// URIs in bottle models.
        floor_removal_delay, bin_removal_delay: s before fallen / binned bottles are removed.
    """

    UPRIGHT_TILT = math.radians(30.0)

    def __init__(self, pb, client, belt: BeltPath, bin_region: BinRegion, find_package=None,
                 floor_removal_delay=2.0, bin_removal_delay=2.0, friction=0.6, max_bodies: int = 300):
        self.pb, self.client = pb, client
        self.belt, self.bin = belt, bin_region
        self.find_package = find_package
        self.floor_delay, self.bin_delay = floor_removal_delay, bin_removal_delay
        self.friction = friction
        self.bottles: Dict[int, Bottle] = {}
        self._next_id = 1
        self._by_body: Dict[int, int] = {}
        # Removed bottles' bodies are parked and reused by the next bottle of the same model:
        # PyBullet does not free all of a loaded URDF's memory on removeBody (~14 kB a body,
        # measured), which a station spawning a bottle a second for hours would pile up.
        self._pool: Dict[str, List[int]] = {}      # model (URDF text) -> parked body ids
        self._body_info: Dict[int, tuple] = {}     # body -> (link masses, visual colours, inertial pose)
        self.keep_removed = 120.0                  # s a removed bottle's record is kept (recent(), faults)
        # bodies loaded in all (active and parked): a spawn past it is refused, so a flood of
        # sim/spawn_bottle calls (each a new model, which the pool cannot reuse) cannot exhaust memory
        self.max_bodies = int(max_bodies)

    def check_model(self, urdf: str) -> None:
        """Refuse (ModelError) a bottle model that reaches outside the workspace's packages: every
        file it names (meshes) must be a package:// URI of a package the resolver knows, and stay
        inside that package's directory."""
        try:
            root = ET.fromstring(urdf)
        except ET.ParseError as e:
            raise ModelError(f"the bottle model is not valid XML: {e}") from e
        for el in root.iter():
            f = el.get("filename")
            if f is None:
                continue
            if not f.startswith("package://"):
                raise ModelError(f"the bottle model names the file {f!r}: only package:// URIs of the workspace's "
                                 "packages are loaded")
            pkg, _, rel = f[len("package://"):].partition("/")
            try:
                base = os.path.realpath(self.find_package(pkg)) if self.find_package else None
            except Exception as e:  # noqa: BLE001  (rospkg raises its own ResourceNotFound)
                raise ModelError(f"the bottle model names {f!r}: no package {pkg!r} in the workspace") from e
            if base is None:
                raise ModelError(f"the bottle model names {f!r} but no package resolver was given")
            full = os.path.realpath(os.path.join(base, rel))
            if os.path.commonpath([base, full]) != base:
                raise ModelError(f"the bottle model names {f!r}, which leaves the package {pkg!r}")

    # ---------------------------------------------------------------- spawning
    def spawn(self, t: float, urdf: str, position, quat=(0, 0, 0, 1), name: str = "",
              color=None, velocity=None, lip_diameter=0.0, height=0.0) -> Bottle:
        """Load a bottle model (URDF text with a `lip_top` link) at a base pose in the world."""
        pb, cid = self.pb, self.client
        position = np.asarray(position, float)
        quat = np.asarray(quat, float)
        if position.shape != (3,) or quat.shape != (4,) or not (np.all(np.isfinite(position)) and np.all(np.isfinite(quat))):
            raise ValueError("spawn pose must be a finite position (3) and quaternion (4)")
        qn = float(np.linalg.norm(quat))
        if qn < 1e-6:
            raise ValueError("spawn orientation quaternion has zero length")
        quat = quat / qn
        if name and any(b.name == name and not b.removed for b in self.bottles.values()):
            raise ValueError(f"a bottle named '{name}' already exists")
        lip = lip_offset(urdf)
        pooled = self._pool.get(urdf)
        if not pooled:
            self.check_model(urdf)
            if len(self._body_info) >= self.max_bodies:
                raise ModelError(f"the simulator holds {len(self._body_info)} bottle bodies, its limit "
                                 f"(max_bodies {self.max_bodies}): remove bottles or reuse a model")
        if pooled:
            body_id = pooled.pop()
            masses, colours, (ipos, iorn) = self._body_info[body_id]
            for li, m in masses.items():  # parked static: dynamic again
                pb.changeDynamics(body_id, li, mass=m, physicsClientId=cid)
        else:
            # not URDF_MERGE_FIXED_LINKS: PyBullet's merge puts the merged centre of mass where the
            # root link's frame is, not its <inertial> origin (the bottle's at its bottom: it stood
            # itself up from lying on its side, like a weeble); the lip_top frame stays a link
            body_id = LoadedBody(cid, urdf, fixed_base=False, find_package=self.find_package).id
            masses = {}
            for li in [-1] + list(range(pb.getNumJoints(body_id, physicsClientId=cid))):
                masses[li] = float(pb.getDynamicsInfo(body_id, li, physicsClientId=cid)[0])
                pb.changeDynamics(body_id, li, lateralFriction=self.friction, spinningFriction=0.001,
                                  rollingFriction=0.0005, restitution=0.0, physicsClientId=cid)
            dyn = pb.getDynamicsInfo(body_id, -1, physicsClientId=cid)
            ipos, iorn = tuple(dyn[3]), tuple(dyn[4])
            colours = [(vs[1], tuple(vs[7])) for vs in pb.getVisualShapeData(body_id, physicsClientId=cid)]
            self._body_info[body_id] = (masses, colours, (ipos, iorn))
        mass = float(sum(masses.values()))
        # place the base link frame (bottom centre) at the requested pose
        com_p, com_q = pb.multiplyTransforms(position.tolist(), quat.tolist(), ipos, iorn)
        pb.resetBasePositionAndOrientation(body_id, com_p, com_q, physicsClientId=cid)
        lin = [0.0, 0.0, 0.0] if velocity is None else list(map(float, velocity))
        pb.resetBaseVelocity(body_id, lin, [0, 0, 0], physicsClientId=cid)
        if color is not None and len(color) == 4 and color[3] > 0:
            for link, _ in colours:
                pb.changeVisualShape(body_id, link, rgbaColor=list(color), physicsClientId=cid)
        else:
            for link, rgba in colours:  # the model's own (a reused body may have been painted)
                pb.changeVisualShape(body_id, link, rgbaColor=list(rgba), physicsClientId=cid)
            color = colours[0][1] if colours else (0.5, 0.5, 0.5, 1.0)
        bid = self._next_id
        self._next_id += 1
        b = Bottle(id=bid, name=name or f"bottle_{bid}", body=body_id, mass=mass, lip_offset=lip,
                   inertial_pos=tuple(ipos), inertial_orn=tuple(iorn), lip_diameter=float(lip_diameter),
                   height=float(height), color=tuple(float(c) for c in color), spawn_time=t, state_since=t)
        b.model = urdf
        self.bottles[bid] = b
        self._by_body[body_id] = bid
        self._refresh(b)
        b.state = self._classify(b, None)
        return b

    def remove(self, bid: int, t: float) -> Bottle:
        b = self.bottles.get(bid)
        if b is None or b.removed:
            raise KeyError(f"no live bottle with id {bid}")
        self._park(b.body)
        self._pool.setdefault(b.model, []).append(b.body)
        self._by_body.pop(b.body, None)
        b.removed, b.removed_time = True, t
        return b

    def _park(self, body: int) -> None:
        """Out of the world until reused: static (mass 0: no gravity, nothing moves it), far below
        the floor, each body at its own spot (static bodies do not collide with each other)."""
        pb, cid = self.pb, self.client
        for li in self._body_info[body][0]:
            pb.changeDynamics(body, li, mass=0.0, physicsClientId=cid)
        pb.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        pb.resetBasePositionAndOrientation(body, [50.0 + 0.5 * (body % 200), 50.0 + 0.5 * (body // 200), -50.0],
                                           [0, 0, 0, 1], physicsClientId=cid)

    def pooled(self) -> int:
        """Parked bodies waiting for reuse."""
        return sum(len(v) for v in self._pool.values())

    # ---------------------------------------------------------------- queries
    def live(self) -> List[Bottle]:
        return [b for b in self.bottles.values() if not b.removed]

    def bodies_and_masses(self):
        return [(b.body, b.mass) for b in self.bottles.values() if not b.removed]

    def live_bodies(self):
        return [b.body for b in self.bottles.values() if not b.removed]

    def by_body(self, body: int) -> Optional[Bottle]:
        bid = self._by_body.get(body)
        return None if bid is None else self.bottles[bid]

    def recent(self, t: float, keep: float = 5.0) -> List[Bottle]:
        """Live bottles and those removed less than `keep` s ago."""
        return [b for b in self.bottles.values() if not b.removed or t - b.removed_time < keep]

    # ---------------------------------------------------------------- states
    def _refresh(self, b: Bottle) -> None:
        pb, cid = self.pb, self.client
        com_p, com_q = pb.getBasePositionAndOrientation(b.body, physicsClientId=cid)
        inv_p, inv_q = pb.invertTransform(b.inertial_pos, b.inertial_orn)
        b.last_pose = pb.multiplyTransforms(com_p, com_q, inv_p, inv_q)
        b.last_lip = pb.multiplyTransforms(b.last_pose[0], b.last_pose[1], b.lip_offset, (0, 0, 0, 1))[0]
        b.last_twist = pb.getBaseVelocity(b.body, physicsClientId=cid)

    def _classify(self, b: Bottle, attached_body: Optional[int]) -> int:
        if attached_body is not None and b.body == attached_body:
            return GRASPED
        p, q = b.last_pose
        tilted = tilt(q) > self.UPRIGHT_TILT
        if self.bin.contains(p):
            return IN_BIN
        s, lat = self.belt.locate(p)
        z_belt = self.belt.top_z
        if s > self.belt.length / 2 and p[2] < z_belt - 0.15:
            return DISCARDED
        if p[2] < 0.15:
            return FALLEN
        if tilted:
            return FALLEN
        if abs(p[2] - z_belt) < 0.02 and self.belt.on_footprint(p, margin=0.005):
            return ON_BELT
        return FREE

    def update(self, t: float, attached_body: Optional[int]) -> List[BottleEvent]:
        """Refresh every live bottle's state; remove what is done. Returns the events."""
        events: List[BottleEvent] = []
        for b in list(self.bottles.values()):
            if b.removed:
                if t - b.removed_time > self.keep_removed:
                    del self.bottles[b.id]
                continue
            self._refresh(b)
            new = self._classify(b, attached_body)
            if new != b.state:
                events.append(BottleEvent(t, b, "state", b.state, new, tuple(b.last_pose[0])))
                b.state, b.state_since = new, t
            speed = float(np.linalg.norm(b.last_twist[0]))
            done = (
                b.state == DISCARDED
                or (b.state == FALLEN and b.last_pose[0][2] < 0.15 and t - b.state_since >= self.floor_delay)
                or (b.state == IN_BIN and speed < 0.02 and t - b.state_since >= self.bin_delay)
                or b.last_pose[0][2] < -1.0
            )
            if done:
                self.remove(b.id, t)
                events.append(BottleEvent(t, b, "removed", b.state, b.state, tuple(b.last_pose[0])))
        return events
