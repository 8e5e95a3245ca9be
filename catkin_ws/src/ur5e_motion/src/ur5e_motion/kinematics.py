"""UR5e forward and closed-form inverse kinematics (ROS-free).

The arm's standard DH parameters are read from ur5e_description's
``config/ur5e/default_kinematics.yaml``, the same file its xacro macro reads, so this model and
the URDF (and hence the simulator and rviz) agree by construction.

Frames: poses are of ``tool0`` (DH frame 6) in the robot's ``base`` frame (DH frame 0) unless a
function says otherwise. ``base`` is ROS' ``base_link`` turned pi about z (the UR convention);
:data:`T_BASE_LINK_BASE` converts. An optional fixed tool transform (e.g. tool0 -> gripper_tcp)
lets callers work with the TCP instead.

The inverse kinematics is the analytic solution of the UR family (as in K. P. Hawkins,
"Analytic Inverse Kinematics for the Universal Robots UR-5/UR-10 Arms", 2013), re-derived for the
regrouped chain: up to 8 solutions (shoulder left/right x wrist up/down x elbow up/down). It is
written with scalar ``math`` on purpose: for 6x6 problems numpy's per-call overhead dominates.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np
import yaml

from .errors import KinematicsError, UnreachableError

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)

#: base_link -> base: a half turn about z (UR convention).
T_BASE_LINK_BASE = np.array(
    [[-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)

_TWO_PI = 2.0 * math.pi


def dh_matrix(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH transform Rz(theta) Tz(d) Tx(a) Rx(alpha), shape (4, 4)."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def wrap_angle(x: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    y = math.fmod(x + math.pi, _TWO_PI)
    if y <= 0.0:
        y += _TWO_PI
    return y - math.pi


_wrap = wrap_angle


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, each an array of shape (6,) in rad, rad/s (and rad/s^2 where known)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    @classmethod
    def from_yaml(cls, path: str, names: Sequence[str] = JOINT_NAMES) -> "JointLimits":
        """Read ur5e_description's joint_limits.yaml."""
        with open(path) as f:
            data = yaml.safe_load(f)
        try:
            jl = data["joint_limits"]
            rows = [jl[n] for n in names]
        except (KeyError, TypeError) as e:
            raise KinematicsError(f"{path}: no joint_limits entry for {e}") from e
        return cls(
            lower=np.array([r["min_position"] for r in rows], float),
            upper=np.array([r["max_position"] for r in rows], float),
            velocity=np.array([r["max_velocity"] for r in rows], float),
            effort=np.array([r.get("max_effort", 0.0) for r in rows], float),
        )

    def contains(self, q: Sequence[float], tol: float = 1e-9) -> bool:
        q = np.asarray(q, float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))


class UR5eKinematics:
    """FK and analytic IK of a UR arm given its DH parameters.

    Args:
        d, a, alpha: DH parameters, sequences of 6 floats (m, m, rad).
        theta_offset: joint zero offsets (rad), theta_i = q_i + offset_i.
        tool: optional fixed transform tool0 -> TCP, shape (4, 4); when given, :meth:`fk`
            returns the TCP pose and :meth:`ik` takes one.
    """

    def __init__(
        self,
        d: Sequence[float],
        a: Sequence[float],
        alpha: Sequence[float],
        theta_offset: Sequence[float] = (0.0,) * 6,
        tool: Optional[np.ndarray] = None,
    ):
        if not (len(d) == len(a) == len(alpha) == len(theta_offset) == 6):
            raise KinematicsError("DH parameters must each have 6 entries")
        self.d = tuple(float(x) for x in d)
        self.a = tuple(float(x) for x in a)
        self.alpha = tuple(float(x) for x in alpha)
        self.offset = tuple(float(x) for x in theta_offset)
        expected_alpha = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
        if (
            any(abs(x - y) > 1e-6 for x, y in zip(self.alpha, expected_alpha))
            or abs(self.a[0]) > 1e-12
            or any(abs(self.a[i]) > 1e-12 for i in (3, 4, 5))
            or abs(self.d[1]) > 1e-12
            or abs(self.d[2]) > 1e-12
        ):
            raise KinematicsError(
                "closed-form IK needs the UR family's DH structure "
                "(alpha = [pi/2,0,0,pi/2,-pi/2,0], a1 = a4 = a5 = a6 = 0, d2 = d3 = 0)"
            )
        self.tool = None if tool is None else np.asarray(tool, float).reshape(4, 4)
        self.tool_inv = None if tool is None else np.linalg.inv(self.tool)

    @classmethod
    def from_yaml(cls, path: str, tool: Optional[np.ndarray] = None) -> "UR5eKinematics":
        """Build from ur5e_description's default_kinematics.yaml (dh: d, a, alpha), or from a
        cell's calibration as ur_calibration writes it (kinematics: shoulder .. wrist_3, each
        x y z roll pitch yaw): then a :class:`CalibratedUR5eKinematics`."""
        try:
            with open(path) as f:
                data = yaml.safe_load(f)
        except (OSError, yaml.YAMLError) as e:
            raise KinematicsError(f"cannot read the kinematics file {path}: {e}") from e
        if isinstance(data, dict) and "kinematics" in data and "dh" not in data:
            return CalibratedUR5eKinematics.from_calibration(data["kinematics"], tool, path)
        try:
            dh = data["dh"]
            return cls(dh["d"], dh["a"], dh["alpha"], data.get("theta_offset", [0.0] * 6), tool)
        except (KeyError, TypeError) as e:
            raise KinematicsError(f"{path}: neither DH parameters (dh: d, a, alpha) nor a ur_calibration "
                                  f"file (kinematics: shoulder .. wrist_3): missing {e}") from e

    def with_tool(self, tool: Optional[np.ndarray]) -> "UR5eKinematics":
        """The same arm with another tool transform (tool0 -> TCP)."""
        return UR5eKinematics(self.d, self.a, self.alpha, self.offset, tool)

    # ------------------------------------------------------------------ forward kinematics
    def fk_frames(self, q: Sequence[float]) -> List[np.ndarray]:
        """Poses of DH frames 1..6 in ``base``: list of 6 arrays of shape (4, 4)."""
        q = self._check_q(q)
        T = np.eye(4)
        out = []
        for i in range(6):
            T = T @ dh_matrix(q[i] + self.offset[i], self.d[i], self.a[i], self.alpha[i])
            out.append(T)
        return out

    def link_frames(self, q: Sequence[float]) -> List[np.ndarray]:
        """Poses in ``base`` of the URDF links shoulder_link .. wrist_3_link (the description's
        frames: link i sits on joint i's axis, DH frame i without its Tx(a_i) Rx(alpha_i))."""
        out = []
        for i, T in enumerate(self.fk_frames(q)):
            out.append(T @ _inv_rigid(dh_matrix(0.0, 0.0, self.a[i], self.alpha[i])))
        return out

    def fk(self, q: Sequence[float]) -> np.ndarray:
        """Pose of tool0 (or the TCP when a tool is set) in ``base``, shape (4, 4)."""
        T = self.fk_frames(q)[-1]
        return T @ self.tool if self.tool is not None else T

    # ------------------------------------------------------------------ inverse kinematics
    def ik(self, T: np.ndarray, q6_default: float = 0.0) -> List[Tuple[float, ...]]:
        """All joint solutions reaching pose ``T`` (tool0, or TCP if a tool is set) in ``base``.

        Args:
            T: target pose, shape (4, 4).
            q6_default: wrist-3 angle used where it is undetermined (wrist singularity, s5 = 0).
        Returns:
            up to 8 solutions, each a tuple of 6 angles in (-pi, pi]; empty if unreachable.
        Raises:
            KinematicsError: T is not a finite 4x4 rigid transform.
        """
        return [tuple(_wrap(a) for a in s) for s in self._solve(T, q6_default)]

    #: how far past the closed form's domain (|cos| > 1, the wrist centre inside d4) a target may be
    #: and still be solved (clamped): exact arms need none; a calibrated one's starts need some
    _clamp_tol = 1e-9

    def _solve(self, T, q6_default: float, seed=None) -> List[Tuple[float, ...]]:
        """The solutions, angles not wrapped (within a few turns of (-pi, pi]); `seed` is for
        subclasses that refine numerically."""
        T = np.asarray(T, float)
        if T.shape != (4, 4):
            raise KinematicsError(f"target pose must be a 4x4 matrix, got shape {T.shape}")
        b0, b1, b2, b3 = T[3].tolist()
        if not abs(b0) + abs(b1) + abs(b2) + abs(b3 - 1.0) <= 1e-6:
            raise KinematicsError(f"target pose's last row must be [0, 0, 0, 1], got {[b0, b1, b2, b3]}")
        if self.tool_inv is not None:
            T = T @ self.tool_inv
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = T[:3].tolist()
        _check_rigid(r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz)
        d1, _, _, d4, d5, d6 = self.d
        a2, a3 = self.a[1], self.a[2]
        off = self.offset
        sqrt, atan2, acos, sin, cos = math.sqrt, math.atan2, math.acos, math.sin, math.cos

        # shoulder pan: the wrist centre p05 must be d4 off the pan axis
        p05x, p05y = px - d6 * r02, py - d6 * r12
        rho = sqrt(p05x * p05x + p05y * p05y)
        if rho < abs(d4) - max(1e-12, self._clamp_tol * abs(d4)):
            return []
        phi = acos(max(-1.0, min(1.0, d4 / rho))) if rho > 0 else 0.0
        psi = atan2(p05y, p05x)
        sols: List[Tuple[float, ...]] = []
        for t1 in (psi + phi + math.pi / 2, psi - phi + math.pi / 2):
            s1, c1 = sin(t1), cos(t1)
            c5 = (px * s1 - py * c1 - d4) / d6
            if abs(c5) > 1.0 + self._clamp_tol:
                continue
            c5 = max(-1.0, min(1.0, c5))
            # |sin t5| from the rotation (s5 sin t6, s5 cos t6): acos(c5) resolves it only to 1e-8 near
            # the wrist singularity, where rounding would then pick t6 instead of q6_default
            n6y, n6x = -r01 * s1 + r11 * c1, r00 * s1 - r10 * c1
            a5 = atan2(sqrt(n6x * n6x + n6y * n6y), c5)
            for t5 in (a5, -a5):
                s5 = sin(t5)
                if abs(s5) < 1e-10:
                    t6 = q6_default + off[5]
                else:
                    t6 = atan2(n6y / s5, n6x / s5)
                s6, c6 = sin(t6), cos(t6)
                # frame 4 origin: p - d6 z6 - d5 z4, with z4 = -s6 x6 - c6 y6 (all in base)
                p4x = px - d6 * r02 + d5 * (s6 * r00 + c6 * r01)
                p4y = py - d6 * r12 + d5 * (s6 * r10 + c6 * r11)
                p4z = pz - d6 * r22 + d5 * (s6 * r20 + c6 * r21)
                # in frame 1 the elbow plane is x-y: frame-3 origin (x, y) = frame-4 origin there
                x = c1 * p4x + s1 * p4y
                y = p4z - d1
                c3 = (x * x + y * y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
                if abs(c3) > 1.0 + self._clamp_tol:
                    continue
                c3 = max(-1.0, min(1.0, c3))
                # x4 = c5 c6 x6 - c5 s6 y6 - s5 z6; theta2+3+4 is its angle in frame 1's x-y
                x4x = c5 * (c6 * r00 - s6 * r01) - s5 * r02
                x4y = c5 * (c6 * r10 - s6 * r11) - s5 * r12
                x4z = c5 * (c6 * r20 - s6 * r21) - s5 * r22
                t234 = atan2(x4z, c1 * x4x + s1 * x4y)
                a3c = acos(c3)
                for t3 in (a3c, -a3c):
                    s3 = sin(t3)
                    t2 = atan2(y, x) - atan2(a3 * s3, a2 + a3 * c3)
                    t4 = t234 - t2 - t3
                    sols.append((t1 - off[0], t2 - off[1], t3 - off[2], t4 - off[3], t5 - off[4], t6 - off[5]))
        return sols

    def ik_best(
        self,
        T: np.ndarray,
        seed: Sequence[float],
        limits: Optional[JointLimits] = None,
        weights: Optional[Sequence[float]] = None,
    ) -> np.ndarray:
        """The IK solution nearest ``seed`` (weighted joint distance) within ``limits``.

        Each joint angle is moved by whole turns to lie closest to the seed inside the limits
        (a UR joint spans +-2 pi, so most angles have two equivalents).

        Raises:
            UnreachableError: no solution, or none inside the limits.
        """
        seed = self._check_q(seed)
        sols = self._solve(T, seed[5], seed)
        if not sols:
            raise UnreachableError(
                f"pose out of reach: position {np.round(np.asarray(T)[:3, 3], 4).tolist()} m "
                "(in base) has no UR5e joint solution"
            )
        w = (1.0,) * 6 if weights is None else tuple(float(x) for x in weights)
        lo = tuple(limits.lower.tolist()) if limits is not None else (-_TWO_PI,) * 6
        hi = tuple(limits.upper.tolist()) if limits is not None else (_TWO_PI,) * 6
        best, best_cost = None, math.inf
        rng = range(6)
        for s in sols:
            q = []
            cost = 0.0
            for i in rng:
                ref = seed[i]
                v = s[i] + _TWO_PI * round((ref - s[i]) / _TWO_PI)  # the equivalent nearest the seed
                if v < lo[i] - 1e-9 or v > hi[i] + 1e-9:  # outside: the next one inside, if any
                    v = _nearest_equivalent(s[i], ref, lo[i], hi[i])
                    if v is None:
                        break
                q.append(v)
                cost += w[i] * (v - ref) * (v - ref)
                if cost >= best_cost:
                    break
            else:
                best, best_cost = q, cost
        if best is None:
            raise UnreachableError(
                f"pose reachable only outside the planning joint limits ({len(sols)} solutions, "
                "none within them)"
            )
        return np.array(best)

    @staticmethod
    def _check_q(q: Sequence[float]) -> Tuple[float, ...]:
        try:
            t = tuple(map(float, q))
        except (TypeError, ValueError) as e:
            raise KinematicsError(f"joint vector must be 6 numbers: {e}") from e
        if len(t) != 6 or not all(math.isfinite(x) for x in t):
            raise KinematicsError(f"joint vector must be 6 finite numbers, got {q!r}")
        return t


#: ur_calibration's (and ur_description's) names of the six joint origins
CALIBRATION_SEGMENTS = ("shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3")


def rpy_matrix(x: float, y: float, z: float, roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(4, 4) of a URDF origin: translation (x, y, z), rotation Rz(yaw) Ry(pitch) Rx(roll)."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()  # extrinsic x, y, z: URDF's rpy
    T[:3, 3] = [x, y, z]
    return T


class CalibratedUR5eKinematics(UR5eKinematics):
    """A UR5e with its calibrated kinematics (ur_calibration's output): each joint's origin from the
    previous link is a measured transform, so the chain is the nominal DH one only approximately.

    FK multiplies the measured origins (exactly as the URDF built from the same file does).
    IK starts from the closed-form solutions of the nominal DH structure nearest the
    calibration and refines each by Newton steps on the exact chain (geometric Jacobian) to
    `ik_tol` m / rad; a solution that does not converge is dropped.

    Args:
        origins: six (4, 4) joint origins (shoulder .. wrist_3) in the previous link's frame.
        tool: as UR5eKinematics'.
    """

    ik_tol = 1e-10
    ik_iterations = 40
    _clamp_tol = 0.02

    def __init__(self, origins: Sequence[np.ndarray], tool: Optional[np.ndarray] = None):
        O = [np.asarray(o, float).reshape(4, 4) for o in origins]
        if len(O) != 6 or not all(np.all(np.isfinite(o)) for o in O):
            raise KinematicsError("a calibrated UR5e needs six finite joint origins (shoulder .. wrist_3)")
        self.origins = O
        # the nominal structure nearest the calibration, for the closed-form start
        d = (O[0][2, 3], 0.0, 0.0, O[3][2, 3], -O[4][1, 3], O[5][1, 3])
        a = (0.0, O[2][0, 3], O[3][0, 3], 0.0, 0.0, 0.0)
        super().__init__(d, a, (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0), (0.0,) * 6, tool)

    @classmethod
    def from_calibration(cls, kin: dict, tool: Optional[np.ndarray] = None, where: str = "calibration") \
            -> "CalibratedUR5eKinematics":
        try:
            origins = [rpy_matrix(*(float(kin[n][k]) for k in ("x", "y", "z", "roll", "pitch", "yaw")))
                       for n in CALIBRATION_SEGMENTS]
        except (KeyError, TypeError, ValueError) as e:
            raise KinematicsError(f"{where}: a ur_calibration file needs kinematics: {', '.join(CALIBRATION_SEGMENTS)}, "
                                  f"each with x y z roll pitch yaw: {e}") from e
        return cls(origins, tool)

    def with_tool(self, tool: Optional[np.ndarray]) -> "UR5eKinematics":
        return CalibratedUR5eKinematics(self.origins, tool)

    def link_frames(self, q: Sequence[float]) -> List[np.ndarray]:
        q = self._check_q(q)
        T, out = np.eye(4), []
        for o, qi in zip(self.origins, q):
            c, s = math.cos(qi), math.sin(qi)
            Rz = np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
            T = T @ o @ Rz
            out.append(T)
        return out

    def fk_frames(self, q: Sequence[float]) -> List[np.ndarray]:
        return [T @ dh_matrix(0.0, 0.0, self.a[i], self.alpha[i]) for i, T in enumerate(self.link_frames(q))]

    def _solve(self, T, q6_default: float, seed=None) -> List[Tuple[float, ...]]:
        T = np.asarray(T, float)
        starts = super()._solve(T, q6_default)  # checks T; the nominal structure's closed form
        if seed is not None:  # near a singularity the closed form may miss the seed's branch
            starts = list(starts) + [tuple(seed)]
        target = T @ self.tool_inv if self.tool_inv is not None else T
        out = []
        for q0 in starts:
            q = self._refine(np.array(q0, float), target)
            if q is not None and not any(np.abs(np.angle(np.exp(1j * (q - np.array(o))))).max() < 1e-7 for o in out):
                out.append(tuple(q.tolist()))
        return out

    def _refine(self, q: np.ndarray, target: np.ndarray) -> Optional[np.ndarray]:
        """Newton steps on the exact chain from q towards the tool0 pose `target`."""
        for _ in range(self.ik_iterations):
            frames = self.link_frames(q)
            E = frames[-1]
            dp = target[:3, 3] - E[:3, 3]
            Rerr = target[:3, :3] @ E[:3, :3].T
            w = 0.5 * np.array([Rerr[2, 1] - Rerr[1, 2], Rerr[0, 2] - Rerr[2, 0], Rerr[1, 0] - Rerr[0, 1]])
            if np.linalg.norm(dp) < self.ik_tol and np.linalg.norm(w) < self.ik_tol:
                return q
            J = np.zeros((6, 6))
            for i, F in enumerate(frames):
                z, p = F[:3, 2], F[:3, 3]
                J[:3, i] = np.cross(z, E[:3, 3] - p)
                J[3:, i] = z
            # Newton steps of at most 0.2 rad: near a singularity a full step would jump to another
            # branch; the limit keeps it to the solution nearest the start
            try:
                step = np.linalg.solve(J, np.concatenate([dp, w]))
            except np.linalg.LinAlgError:
                return None
            n = float(np.abs(step).max())
            q = q + (step * (0.2 / n) if n > 0.2 else step)
        frames = self.link_frames(q)
        ok = np.linalg.norm(target[:3, 3] - frames[-1][:3, 3]) < 1e-7
        return q if ok else None


def _check_rigid(r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz) -> None:
    """Raise KinematicsError unless the numbers are a finite rigid transform (scalar math: cheap)."""
    if not all(map(math.isfinite, (r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz))):
        raise KinematicsError("target pose must be finite")
    tol = 1e-6
    for a, b, c, d, e, f in ((r00, r10, r20, r00, r10, r20), (r01, r11, r21, r01, r11, r21),
                             (r02, r12, r22, r02, r12, r22)):
        if abs(a * d + b * e + c * f - 1.0) > tol:
            raise KinematicsError("target pose's rotation is not orthonormal (a rotation matrix)")
    if (abs(r00 * r01 + r10 * r11 + r20 * r21) > tol or abs(r00 * r02 + r10 * r12 + r20 * r22) > tol
            or abs(r01 * r02 + r11 * r12 + r21 * r22) > tol):
        raise KinematicsError("target pose's rotation is not orthonormal (a rotation matrix)")
    # right-handed: x cross y = z
    if (r10 * r21 - r20 * r11) * r02 + (r20 * r01 - r00 * r21) * r12 + (r00 * r11 - r10 * r01) * r22 < 0:
        raise KinematicsError("target pose's rotation is a reflection, not a rotation")


def _inv_rigid(T: np.ndarray) -> np.ndarray:
    R = T[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def _nearest_equivalent(x: float, ref: float, lo: float, hi: float) -> Optional[float]:
    """x + 2 pi k closest to ref within [lo, hi], or None."""
    k = round((ref - x) / _TWO_PI)
    best = None
    for kk in (k - 1, k, k + 1):
        v = x + kk * _TWO_PI
        if lo - 1e-9 <= v <= hi + 1e-9 and (best is None or abs(v - ref) < abs(best - ref)):
            best = v
    return best
