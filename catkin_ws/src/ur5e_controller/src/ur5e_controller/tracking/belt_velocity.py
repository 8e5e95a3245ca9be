"""The vision-only "virtual encoder": the belt's velocity from the tracks alone (ROS-free).

Every bottle on the belt moves with the belt surface, a rigid planar motion (see
:mod:`.motion`): v(p) = v_ref + omega J (p - ref). The estimator keeps the recent measured
positions of the confirmed tracks (a sliding window of `window` seconds) and fits that twist by
weighted least squares to chords of each track's history: the chord from observation i to i + h
(h = half the track's observations in the window, a long baseline) over dt gives, exactly for a
rigid motion,

    (p_{i+h} - p_i) / dt = g(omega dt) v(m),    m = the chord's midpoint,  g(phi) = tan(phi/2) / (phi/2)

Weights dt^2 (a chord's velocity noise goes as 1/dt); chords more than `outlier_sigma` robust
standard deviations off are dropped and the fit repeated. The covariance is the larger of the
least-squares one and the cluster-robust (sandwich) one with the tracks as clusters (chords of
one track share observations, so they are not independent).

Reports the velocity vector and speed at the tracks' centroid, the turn rate omega (0 within
its uncertainty on a straight belt), their standard deviations, and whether the estimate is
valid: enough data (a time span of at least min_span), and fresh (newest data at most
stale_after old at the stamp asked for).
"""
from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass, field
from typing import Dict, Optional

import numpy as np

from .motion import PlanarMotion, median


@dataclass
class BeltVelocity:
    """An estimate of the belt's motion at `stamp` (s). velocity (3,) m/s at `reference` (3,)
    m; speed, speed_std m/s; omega, omega_std rad/s (positive: counter-clockwise seen from +z);
    velocity_cov (2, 2); valid: usable (see status: "ok", "no data", "too short", "stale");
    age: s from the newest observation used to `stamp`; residual: m, the median distance between
    where the tracks went and where the fitted motion takes them (noise level when all is well)."""

    stamp: float
    valid: bool
    status: str
    velocity: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    speed: float = math.nan
    speed_std: float = math.nan
    omega: float = 0.0
    omega_std: float = math.nan
    reference: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    velocity_cov: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan))
    n_tracks: int = 0
    n_chords: int = 0
    age: float = math.inf
    span: float = 0.0
    motion: Optional[PlanarMotion] = None
    residual: float = math.nan      # m, median misfit of the track displacements to the fitted motion

    @property
    def speed_ci95(self):
        return (self.speed - 1.96 * self.speed_std, self.speed + 1.96 * self.speed_std)

    def velocity_at(self, points) -> np.ndarray:
        """Belt velocity (M, 3) at points (M, 3) (NaN if there is no estimate)."""
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self.motion is None:
            return np.full(P.shape, np.nan)
        v = self.motion.velocity_at(P[:, :2])
        return np.concatenate([v, np.zeros((len(P), 1))], axis=1)

    def displace(self, points, dt) -> np.ndarray:
        """Where points (M, 3) on the belt are after dt s (scalar or (M,)), z kept."""
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self.motion is None:
            return np.full(P.shape, np.nan)
        out = P.copy()
        out[:, :2] = self.motion.displace(P[:, :2], dt)
        return out


class _Series:
    __slots__ = ("t", "x", "y", "z")

    def __init__(self):
        self.t, self.x, self.y, self.z = [], [], [], []


class BeltVelocityEstimator:
    """Sliding-window twist fit to track histories (see the module docstring).

    Args:
        window: s of history used.
        stale_after: s after the newest observation when the estimate stops being valid.
        min_span: s of history (the longest track's) needed for a valid estimate.
        fit_rotation: estimate omega (else omega = 0, a straight belt assumed).
        min_rotation_spread: m; with the chords' midpoints spread less than this, omega is not
            estimated (one bottle seen over a short stretch says nothing about a turn).
        outlier_sigma: chords this many robust sigmas off are dropped.
        max_chords: chords per track (spread evenly over its history in the window).
    """

    def __init__(self, window: float = 2.0, stale_after: float = 1.0, min_span: float = 0.2,
                 fit_rotation: bool = True, min_rotation_spread: float = 0.03, outlier_sigma: float = 4.0,
                 max_chords: int = 8):
        if not window > 0:
            raise ValueError("window must be positive")
        self.window = float(window)
        self.stale_after = float(stale_after)
        self.min_span = float(min_span)
        self.fit_rotation = bool(fit_rotation)
        self.min_rotation_spread = float(min_rotation_spread)
        self.outlier_sigma = float(outlier_sigma)
        self.max_chords = max(1, int(max_chords))
        self._series: Dict[int, _Series] = {}
        self.newest = -math.inf

    def add(self, track_id: int, stamp: float, position) -> None:
        """A measured position (3,) of a (confirmed) track at stamp. Older-than-newest stamps of the
        same track are ignored."""
        s = self._series.get(track_id)
        if s is None:
            s = self._series[track_id] = _Series()
        stamp = float(stamp)
        if s.t and stamp <= s.t[-1]:
            return
        s.t.append(stamp)
        s.x.append(float(position[0]))
        s.y.append(float(position[1]))
        s.z.append(float(position[2]))
        if stamp > self.newest:
            self.newest = stamp

    def forget(self, track_id: int) -> None:
        self._series.pop(track_id, None)

    def reset(self) -> None:
        self._series.clear()
        self.newest = -math.inf

    def _prune(self, now: float) -> None:
        lo = now - self.window
        for k in list(self._series):
            s = self._series[k]
            if s.t[0] >= lo:
                continue
            i = bisect.bisect_left(s.t, lo)
            del s.t[:i], s.x[:i], s.y[:i], s.z[:i]
            if not s.t:
                del self._series[k]

    def estimate(self, stamp: Optional[float] = None) -> BeltVelocity:
        """The estimate at `stamp` (default: the newest observation's)."""
        if not self._series:
            return BeltVelocity(stamp=math.nan if stamp is None else float(stamp), valid=False, status="no data")
        now = self.newest if stamp is None else float(stamp)
        self._prune(max(now, self.newest))
        series = [s for s in self._series.values() if len(s.t) >= 2]
        if not series:
            return BeltVelocity(stamp=now, valid=False, status="no data")
        lens = np.array([len(s.t) for s in series])
        n = int(lens.sum())
        chain = itertools.chain.from_iterable
        t = np.fromiter(chain(s.t for s in series), float, n)
        xy = np.empty((n, 2))
        xy[:, 0] = np.fromiter(chain(s.x for s in series), float, n)
        xy[:, 1] = np.fromiter(chain(s.y for s in series), float, n)
        zs = float(np.fromiter(chain(s.z for s in series), float, n).mean())
        starts = np.concatenate([[0], np.cumsum(lens)[:-1]])
        h = np.maximum(1, lens // 2)
        nch = np.minimum(lens - h, self.max_chords)
        grp = np.repeat(np.arange(len(series)), nch)
        # chords i -> i + h, i spread evenly over the first lens - h observations
        frac = (np.arange(nch.sum()) - np.repeat(np.cumsum(nch) - nch, nch)) / np.repeat(np.maximum(nch - 1, 1), nch)
        i0 = np.repeat(starts, nch) + np.round(frac * np.repeat(lens - h - 1, nch)).astype(np.int64)
        i1 = i0 + np.repeat(h, nch)
        d = xy[i1] - xy[i0]
        dt = t[i1] - t[i0]
        m = 0.5 * (xy[i1] + xy[i0])
        span = float(np.max(t[starts + lens - 1] - t[starts]))
        newest = float(np.max(t[starts + lens - 1]))
        est = self._fit(d, dt, m, grp)
        if est is None:
            return BeltVelocity(stamp=now, valid=False, status="no data")
        motion, cov, n_used, resid = est
        ref = motion.ref
        v = motion.v_ref
        speed = float(math.hypot(v[0], v[1]))
        u = v / speed if speed > 1e-12 else np.array([1.0, 0.0])
        cv = cov[:2, :2]
        age = now - newest
        status = "ok"
        if span < self.min_span:
            status = "too short"
        elif age > self.stale_after:
            status = "stale"
        return BeltVelocity(
            stamp=now, valid=status == "ok", status=status,
            velocity=np.array([v[0], v[1], 0.0]), speed=speed, speed_std=float(math.sqrt(max(u @ cv @ u, 0.0))),
            omega=motion.omega, omega_std=float(math.sqrt(max(cov[2, 2], 0.0))),
            reference=np.array([ref[0], ref[1], zs]), velocity_cov=cv, n_tracks=len(series),
            n_chords=n_used, age=age, span=span, motion=motion, residual=resid)

    def _fit(self, d, dt, m, grp):
        return fit_twist(d, dt, m, grp, self.fit_rotation, self.min_rotation_spread, self.outlier_sigma)


def fit_twist(d, dt, m, grp, fit_rotation: bool = True, min_rotation_spread: float = 0.03, outlier_sigma: float = 4.0,
              omega_prior: Optional[float] = None, want_cov: bool = True):
    """Weighted least-squares twist of chords (see the module docstring): d (K, 2) m over dt (K,)
    s with midpoints m (K, 2), grp (K,) int track index. When the chords are too close together
    to show a turn, omega is held at omega_prior (default 0). Returns (PlanarMotion, cov (3, 3)
    of (v_ref, omega) (None unless want_cov), chords used, median chord residual (m, over all
    chords)) or None."""
    w = dt * dt
    keep = np.ones(len(d), bool)
    ref = (w[:, None] * m).sum(axis=0) / w.sum()
    dm = m - ref
    spread = math.sqrt(float((w * (dm * dm).sum(axis=1)).sum() / w.sum()))
    rot = fit_rotation and spread >= min_rotation_spread
    nc = 3 if rot else 2
    fixed = None if rot else float(omega_prior or 0.0)
    omega = fixed or 0.0
    vel = d / dt[:, None]
    sol = N = A = Y = W = None
    corrected = fixed is not None and abs(fixed) * float(dt.max()) > 0.01
    for _ in range(4):
        k = keep
        used = k
        q = dm[k]
        y = vel[k]
        if corrected:
            phi = omega * dt[k]
            with np.errstate(invalid="ignore", divide="ignore"):
                gain = np.where(np.abs(phi) < 1e-6, 1.0, np.tan(phi / 2) / (phi / 2))
            y = y / gain[:, None]
        if fixed:
            y = y - fixed * np.stack([-q[:, 1], q[:, 0]], axis=1)
        nk = int(k.sum())
        A = np.zeros((2 * nk, nc))
        A[0::2, 0] = 1.0
        A[1::2, 1] = 1.0
        if rot:
            A[0::2, 2] = -q[:, 1]
            A[1::2, 2] = q[:, 0]
        Y = y.reshape(-1)
        W = np.repeat(w[k], 2)
        AtW = A.T * W
        N = AtW @ A
        try:
            sol = np.linalg.solve(N, AtW @ Y)
        except np.linalg.LinAlgError:
            return None
        omega = float(sol[2]) if rot else (fixed or 0.0)
        if not corrected and rot and abs(omega) * float(dt.max()) > 0.01:
            corrected = True       # chords of a turning belt: correct the chord gain and refit
            continue
        r = (Y - A @ sol).reshape(-1, 2)
        rn = np.hypot(r[:, 0], r[:, 1]) * np.sqrt(w[k])
        sigma = 1.4826 * median(rn) + 1e-12
        bad = rn > outlier_sigma * sigma
        if not bad.any() or nk - int(bad.sum()) < 2:
            break
        idx = np.nonzero(k)[0]
        keep = keep.copy()
        keep[idx[bad]] = False
    if not want_cov:
        cov = None
    else:
        cov = _covariance(N, A, Y, W, sol, grp[used], nc, rot)
    # how far (m) each chord's end is from where the fitted motion puts it (all chords, robust)
    pred = sol[:2] + omega * np.stack([-dm[:, 1], dm[:, 0]], axis=1)
    if corrected:
        phi = omega * dt
        with np.errstate(invalid="ignore", divide="ignore"):
            pred = pred * np.where(np.abs(phi) < 1e-6, 1.0, np.tan(phi / 2) / (phi / 2))[:, None]
    r = vel - pred
    resid = median(np.sqrt((r * r).sum(axis=1)) * dt)
    return PlanarMotion(sol[:2], omega, ref), cov, int(used.sum()), resid


def _covariance(N, A, Y, W, sol, groups, nc, rot):
    Ninv = np.linalg.inv(N)
    e = Y - A @ sol
    dof = max(1, len(Y) - nc)
    s2 = float(np.sum(W * e * e) / dof)
    cov = 2.0 * s2 * Ninv           # x2: each observation sits in up to two chords
    G = int(groups.max()) + 1 if len(groups) else 0
    ng = len(np.unique(groups))
    if ng >= 3:
        sc = A * (W * e)[:, None]                    # per-row scores
        S = np.zeros((G, nc))
        np.add.at(S, np.repeat(groups, 2), sc)
        cov_s = ng / (ng - 1) * Ninv @ (S.T @ S) @ Ninv
        if np.trace(cov_s[:2, :2]) > np.trace(cov[:2, :2]):
            cov = cov_s
    if not rot:
        full = np.zeros((3, 3))
        full[:2, :2] = cov
        cov = full
    return cov
