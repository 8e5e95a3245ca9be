"""Rigid planar motion of the belt surface, and registration of two point sets (ROS-free).

Everything a belt carries moves as one rigid body in the lip plane: a straight belt translates,
an arc belt turns about its centre. That motion is a planar twist, a velocity field

    v(p) = v_ref + omega * J (p - ref),      J = [[0, -1], [1, 0]]  (90 deg rotation)

with v_ref (m/s) the velocity at a reference point ref and omega (rad/s) the turn rate
(0 for a straight belt). Integrated over dt it is the rigid transform exp(twist dt):

    p(dt) = ref + R(omega dt) (p - ref) + V(omega dt) v_ref dt,
    V(phi) = [[sin phi, -(1 - cos phi)], [1 - cos phi, sin phi]] / phi.

Registration finds the rigid transform that maps the lips seen in one frame onto those seen in
a later one without knowing which is which: hypotheses from single correspondences (pure
translations) and from pairs of correspondences whose distances agree (rigid motions), each
scored by how many points it brings within a tolerance of a point of the other set. Bottles
that stand at random lateral offsets (or random gaps) make the true motion the only one that
brings many of them together; on an exactly regular lattice of bottles every shift by whole
spacings fits as well, which the result reports as ambiguous.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

J = np.array([[0.0, -1.0], [1.0, 0.0]])


def median(x) -> float:
    """Median of a small 1-D array (np.median's overhead dominates at the sizes used here)."""
    a = np.sort(np.asarray(x, dtype=np.float64).ravel())
    n = len(a)
    if n == 0:
        return math.nan
    h = n // 2
    return float(a[h]) if n % 2 else 0.5 * float(a[h - 1] + a[h])


def rot2(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def _V(phi):
    """V(phi) entries (a, b): V = [[a, -b], [b, a]], vectorised, series near 0."""
    phi = np.asarray(phi, dtype=np.float64)
    small = np.abs(phi) < 1e-4
    safe = np.where(small, 1.0, phi)
    a = np.where(small, 1.0 - phi * phi / 6.0, np.sin(safe) / safe)
    b = np.where(small, phi / 2.0 - phi ** 3 / 24.0, (1.0 - np.cos(safe)) / safe)
    return a, b


@dataclass
class PlanarMotion:
    """A planar twist (see the module docstring). v_ref (2,) m/s at ref (2,) m; omega rad/s."""

    v_ref: np.ndarray
    omega: float = 0.0
    ref: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self):
        self.v_ref = np.asarray(self.v_ref, dtype=np.float64).reshape(2)
        self.ref = np.asarray(self.ref, dtype=np.float64).reshape(2)
        self.omega = float(self.omega)

    def velocity_at(self, xy) -> np.ndarray:
        """Velocity (M, 2) of the belt surface at points (M, 2)."""
        q = np.asarray(xy, dtype=np.float64).reshape(-1, 2) - self.ref
        return self.v_ref + self.omega * np.stack([-q[:, 1], q[:, 0]], axis=1)

    def displace(self, xy, dt) -> np.ndarray:
        """Where points (M, 2) are after dt seconds (scalar or (M,)) of this motion."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        dt = np.broadcast_to(np.asarray(dt, dtype=np.float64), (len(p),))
        phi = self.omega * dt
        c, s = np.cos(phi), np.sin(phi)
        q = p - self.ref
        a, b = _V(phi)
        vx, vy = self.v_ref
        x = self.ref[0] + c * q[:, 0] - s * q[:, 1] + (a * vx - b * vy) * dt
        y = self.ref[1] + s * q[:, 0] + c * q[:, 1] + (b * vx + a * vy) * dt
        return np.stack([x, y], axis=1)

    def transform(self, dt: float):
        """The rigid transform (R (2, 2), t (2,)) x -> R x + t of dt seconds of motion."""
        phi = self.omega * dt
        R = rot2(phi)
        a, b = _V(phi)
        V = np.array([[float(a), -float(b)], [float(b), float(a)]])
        t = self.ref - R @ self.ref + V @ self.v_ref * dt
        return R, t

    @classmethod
    def from_transform(cls, R, t, dt: float, ref=(0.0, 0.0)) -> "PlanarMotion":
        """The constant twist that moves x -> R x + t in dt seconds, expressed at ref."""
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        R = np.asarray(R, dtype=np.float64)
        ref = np.asarray(ref, dtype=np.float64).reshape(2)
        phi = math.atan2(R[1, 0], R[0, 0])
        a, b = _V(phi)
        V = np.array([[float(a), -float(b)], [float(b), float(a)]])
        w = R @ ref + np.asarray(t, dtype=np.float64).reshape(2) - ref
        return cls(np.linalg.solve(V, w) / dt, phi / dt, ref)

    def rebase(self, ref) -> "PlanarMotion":
        """The same twist expressed at another reference point."""
        ref = np.asarray(ref, dtype=np.float64).reshape(2)
        return PlanarMotion(self.velocity_at(ref)[0], self.omega, ref)


def kabsch2d(P, Q, weights=None):
    """Least-squares rigid transform (R, t) with Q ~ R P + t, for (k, 2) point sets (k >= 2;
    one pair gives the pure translation)."""
    P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
    Q = np.asarray(Q, dtype=np.float64).reshape(-1, 2)
    if len(P) == 1:
        return np.eye(2), Q[0] - P[0]
    w = np.ones(len(P)) if weights is None else np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    pc, qc = w @ P, w @ Q
    A, B = P - pc, Q - qc
    H = (A * w[:, None]).T @ B
    phi = math.atan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1])
    R = rot2(phi)
    return R, qc - R @ pc


@dataclass
class Hypothesis:
    """A registration hypothesis: x_b ~ R x_a + t; pairs (k, 2) index pairs (a, b) within tol."""

    R: np.ndarray
    t: np.ndarray
    inliers: int
    rms: float
    pairs: np.ndarray

    @property
    def angle(self) -> float:
        return math.atan2(self.R[1, 0], self.R[0, 0])

    def apply(self, xy) -> np.ndarray:
        return np.asarray(xy, dtype=np.float64).reshape(-1, 2) @ self.R.T + self.t


def match_count(A2, B, tol: float):
    """Mutual nearest neighbours of (n, 2) and (m, 2) closer than tol: (pairs (k, 2), dists (k,))."""
    if len(A2) == 0 or len(B) == 0:
        return np.zeros((0, 2), int), np.zeros(0)
    D = np.linalg.norm(A2[:, None, :] - B[None, :, :], axis=2)
    ja = np.argmin(D, axis=1)
    ib = np.argmin(D, axis=0)
    ia = np.arange(len(A2))
    mutual = (ib[ja] == ia) & (D[ia, ja] < tol)
    pairs = np.stack([ia[mutual], ja[mutual]], axis=1)
    return pairs, D[ia[mutual], ja[mutual]]


def refine(h: Hypothesis, A, B, tol: float, iterations: int = 2, rigid: bool = True) -> Hypothesis:
    """Re-fit a hypothesis on its mutual inliers (least squares) and re-count."""
    for _ in range(iterations):
        pairs, d = match_count(h.apply(A), B, tol)
        if len(pairs) == 0:
            return h
        if rigid and len(pairs) >= 2:
            R, t = kabsch2d(A[pairs[:, 0]], B[pairs[:, 1]])
        else:
            R = h.R
            t = np.mean(B[pairs[:, 1]] - A[pairs[:, 0]] @ R.T, axis=0)
        h = Hypothesis(R, t, len(pairs), float(np.sqrt(np.mean(d ** 2))), pairs)
    pairs, d = match_count(h.apply(A), B, tol)
    rms = float(np.sqrt(np.mean(d ** 2))) if len(d) else math.inf
    return Hypothesis(h.R, h.t, len(pairs), rms, pairs)


def register(A, B, tol: float = 0.004, max_rotation: float = 0.8, max_points: int = 30,
             top: int = 6, distinct: Optional[float] = None) -> List[Hypothesis]:
    """Rigid transforms mapping point set A (n, 2) onto B (m, 2), best first, mutually distinct.

    Args:
        tol: distance (m) within which a transformed point of A matches one of B.
        max_rotation: largest |rotation| (rad) between the two sets.
        max_points: at most this many points of each set are used (those nearest its centroid).
        top: how many distinct hypotheses to return.
        distinct: hypotheses whose displacements of A's points differ by less than this (m,
            default 3 tol) count as the same.
    Returns hypotheses (refined by least squares on their inliers), most inliers first; an empty
    list if a set is empty. Two returned hypotheses with equal inlier counts mean the motion is
    ambiguous from these two sets alone.
    """
    A = np.asarray(A, dtype=np.float64).reshape(-1, 2)
    B = np.asarray(B, dtype=np.float64).reshape(-1, 2)
    if len(A) == 0 or len(B) == 0:
        return []
    ia_all, jb_all = np.arange(len(A)), np.arange(len(B))
    if len(A) > max_points:
        ia_all = np.sort(np.argsort(np.linalg.norm(A - A.mean(axis=0), axis=1))[:max_points])
    if len(B) > max_points:
        jb_all = np.sort(np.argsort(np.linalg.norm(B - B.mean(axis=0), axis=1))[:max_points])
    A_full, B_full = A, B
    A, B = A[ia_all], B[jb_all]
    distinct = 3.0 * tol if distinct is None else distinct
    n, m = len(A), len(B)
    # pure translations from single correspondences
    Rs = [np.repeat(np.eye(2)[None], n * m, axis=0)]
    ts = [(B[None, :, :] - A[:, None, :]).reshape(-1, 2)]
    # rigid motions from pairs of correspondences with matching distances
    if n >= 2 and m >= 2:
        ia1, ia2 = np.triu_indices(n, 1)
        jb1, jb2 = np.nonzero(~np.eye(m, dtype=bool))
        vA = A[ia2] - A[ia1]
        vB = B[jb2] - B[jb1]
        dA = np.linalg.norm(vA, axis=1)
        dB = np.linalg.norm(vB, axis=1)
        ok = (np.abs(dA[:, None] - dB[None, :]) < tol) & (dA[:, None] > 2.0 * tol)
        pi, qi = np.nonzero(ok)
        if len(pi):
            ang = np.arctan2(vB[qi, 1], vB[qi, 0]) - np.arctan2(vA[pi, 1], vA[pi, 0])
            ang = (ang + np.pi) % (2.0 * np.pi) - np.pi
            keep = np.abs(ang) <= max_rotation
            pi, qi, ang = pi[keep], qi[keep], ang[keep]
            c, s = np.cos(ang), np.sin(ang)
            R2 = np.stack([np.stack([c, -s], axis=1), np.stack([s, c], axis=1)], axis=1)
            ca = 0.5 * (A[ia1[pi]] + A[ia2[pi]])
            cb = 0.5 * (B[jb1[qi]] + B[jb2[qi]])
            Rs.append(R2)
            ts.append(cb - np.einsum("kij,kj->ki", R2, ca))
    Rs = np.concatenate(Rs)
    ts = np.concatenate(ts)
    # de-duplicate (rotation to ~tol over the set's extent, translation to tol)
    ext = max(float(np.ptp(A, axis=0).max()), tol)
    ang = np.arctan2(Rs[:, 1, 0], Rs[:, 0, 0])
    key = np.stack([np.round(ts[:, 0] / tol), np.round(ts[:, 1] / tol), np.round(ang * ext / tol)], axis=1)
    _, uniq = np.unique(key, axis=0, return_index=True)
    Rs, ts = Rs[uniq], ts[uniq]
    # score: points of A that land within tol of a point of B (one-sided count, in chunks)
    scores = np.empty(len(Rs), dtype=np.int64)
    cost = np.empty(len(Rs))
    chunk = max(1, 200000 // max(1, n * m))
    for k in range(0, len(Rs), chunk):
        A2 = np.einsum("hij,nj->hni", Rs[k:k + chunk], A) + ts[k:k + chunk, None, :]
        D = np.linalg.norm(A2[:, :, None, :] - B[None, None, :, :], axis=3).min(axis=2)
        inl = D < tol
        scores[k:k + chunk] = inl.sum(axis=1)
        cost[k:k + chunk] = np.where(inl, D, 0.0).sum(axis=1)
    order = np.lexsort((cost, -scores))
    out: List[Hypothesis] = []
    for tried, idx in enumerate(order):
        if len(out) >= top or scores[idx] == 0 or tried >= 20 * top:
            break
        moved = A @ Rs[idx].T + ts[idx]
        if any(np.max(np.linalg.norm(moved - o.apply(A), axis=1)) < distinct for o in out):
            continue
        h = refine(Hypothesis(Rs[idx], ts[idx], int(scores[idx]), 0.0, np.zeros((0, 2), int)), A, B, tol)
        moved = h.apply(A)
        if any(np.max(np.linalg.norm(moved - o.apply(A), axis=1)) < distinct for o in out):
            continue
        out.append(h)
    # inliers and pairs over the full sets
    out = [refine(h, A_full, B_full, tol, iterations=0) for h in out]
    out.sort(key=lambda h: (-h.inliers, h.rms))
    return out
