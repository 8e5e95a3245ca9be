"""Where a tracked bottle will be, and when (ROS-free).

Every predictor answers ``predict(track, horizon=x)`` (x s after the track's last detection) or
``predict(track, stamp=T)`` (at an absolute stamp) with a :class:`Prediction`: the position (3,)
in the tracker's frame, the stamp at which the bottle is there, the method and a status saying
what the prediction rests on. ``update(tracks, belt, stamp)`` gives a predictor the current tracks
(and finished ones, for the trajectory analog) and the belt velocity estimate once per frame.

* :class:`ConstantVelocityPredictor`: least-squares line through the track's recent
  detections; its velocity is fused (inverse-covariance weighting) with the belt velocity
  estimate, which is much more precise for a bottle seen only a few times.
* :class:`TrajectoryAnalogPredictor` (the original's method): an earlier bottle that passed
  (within max_offset) where this one is now shows where this one will be: its trajectory,
  translated by the offset between the two, x seconds after it was here.
* :class:`ArcPredictor`: concentric circles (one centre, a radius per bottle) fitted to the
  recent detections of all tracks (algebraic fit, then geometric least squares), angular
  velocity pooled across bottles; a bottle then moves on its own circle at that rate.
* :class:`BeltMotionPredictor`: the belt's rigid motion (the virtual encoder's twist) applied to
  the track's position: straight and curved belts alike.

Scarce data: one detection and no belt estimate: not predictable (status "not enough data");
one detection with a belt estimate: the belt velocity; a short history without a belt
estimate: its own constant velocity; the trajectory analog with no earlier bottle nearby and
the arc fit without enough curvature or data fall back to constant velocity (saying so).
"""
from __future__ import annotations

import abc
import bisect
import itertools
import math
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Optional, Sequence

import numpy as np
from scipy.optimize import least_squares

from .belt_velocity import BeltVelocity
from .tracks import Track

OK = "ok"
NOT_ENOUGH_DATA = "not enough data"


@dataclass
class Prediction:
    """position (3,) m (NaN if not ok), stamp (s) when the bottle is there, horizon (s after its
    last detection), method, status ("ok" or what it fell back to), ok."""

    position: np.ndarray
    stamp: float
    horizon: float
    method: str
    status: str
    ok: bool = True
    info: dict = field(default_factory=dict)


def _target(track: Track, horizon: Optional[float], stamp: Optional[float]):
    t_last = track.last_seen
    if (horizon is None) == (stamp is None):
        raise ValueError("give exactly one of horizon (s after the last detection) and stamp (absolute, s)")
    T = t_last + float(horizon) if stamp is None else float(stamp)
    if not math.isfinite(T):
        raise ValueError("prediction stamp must be finite")
    return t_last, T


def _fail(method, T, t_last, status=NOT_ENOUGH_DATA) -> Prediction:
    return Prediction(np.full(3, np.nan), T, T - t_last, method, status, ok=False)


class Predictor(abc.ABC):
    name = "predictor"

    def __init__(self):
        self.belt: Optional[BeltVelocity] = None

    def update(self, tracks: Iterable[Track] = (), belt: Optional[BeltVelocity] = None, stamp: Optional[float] = None) -> None:
        self.belt = belt

    @abc.abstractmethod
    def predict(self, track: Track, horizon: Optional[float] = None, stamp: Optional[float] = None) -> Prediction:
        ...

    def predict_many(self, tracks: Sequence[Track], horizon: Optional[float] = None,
                     stamp: Optional[float] = None) -> List[Prediction]:
        """predict() for every track (the same horizon after each one's last detection, or the
        same absolute stamp)."""
        return [self.predict(t, horizon=horizon, stamp=stamp) for t in tracks]

    def _belt_ok(self) -> bool:
        return self.belt is not None and self.belt.valid and self.belt.motion is not None


class ConstantVelocityPredictor(Predictor):
    """Args: window (s of the track's history used), max_points, sigma_floor (m, the smallest
    position noise assumed), use_belt (fuse the belt velocity estimate)."""

    name = "constant_velocity"

    def __init__(self, window: float = 2.0, max_points: int = 60, sigma_floor: float = 0.0003, use_belt: bool = True):
        super().__init__()
        self.window, self.max_points = float(window), int(max_points)
        self.sigma_floor, self.use_belt = float(sigma_floor), bool(use_belt)

    def update(self, tracks=(), belt=None, stamp=None):
        super().update(tracks, belt, stamp)
        self._Ib = None
        if self.use_belt and self._belt_ok():
            cb = self.belt.velocity_cov
            if not np.all(np.isfinite(cb)):
                cb = np.eye(2) * 1e-4
            self._Ib = np.linalg.inv(cb + np.eye(2) * 1e-12)

    def velocity(self, track: Track):
        """(t_bar, p_bar (3,), v (2,), status) or None: the fit behind a prediction."""
        t, p = track.measured_arrays(since=track.last_seen - self.window, max_points=self.max_points)
        n = len(t)
        if n == 0:
            return None
        tb = float(t.sum()) / n
        pb = p.sum(axis=0) / n
        Ib = getattr(self, "_Ib", None) if self._belt_ok() else None
        vo = None
        if n >= 2:
            dtv = t - tb
            S = float(dtv @ dtv)
            if S > 0 and t[-1] > t[0]:      # (detections at one stamp: S is rounding, not a time span)
                q = p[:, :2] - pb[:2]
                vo = (dtv @ q) / S
                if n > 2:
                    res = q - np.outer(dtv, vo)
                    sig2 = float((res * res).sum()) / (2 * (n - 2))
                else:
                    sig2 = 0.0
                io = S / max(sig2, self.sigma_floor ** 2)     # own velocity information (isotropic)
        if Ib is not None:
            mo = self.belt.motion
            dx, dy = pb[0] - mo.ref[0], pb[1] - mo.ref[1]
            vb = np.array([mo.v_ref[0] - mo.omega * dy, mo.v_ref[1] + mo.omega * dx])
            if vo is None:
                return tb, pb, vb, "belt velocity only"
            a, b, c, d = Ib[0, 0] + io, Ib[0, 1], Ib[1, 0], Ib[1, 1] + io
            rx = io * vo[0] + Ib[0, 0] * vb[0] + Ib[0, 1] * vb[1]
            ry = io * vo[1] + Ib[1, 0] * vb[0] + Ib[1, 1] * vb[1]
            det = a * d - b * c
            return tb, pb, np.array([(d * rx - b * ry) / det, (a * ry - c * rx) / det]), OK
        if vo is None:
            return None
        return tb, pb, vo, "own history only"

    def predict_many(self, tracks, horizon=None, stamp=None) -> List[Prediction]:
        """Vectorised over the tracks (the same numbers as predict(), one pass of numpy)."""
        tracks = list(tracks)
        if not tracks:
            return []
        targets = [_target(t, horizon, stamp) for t in tracks]
        sl = []
        for t in tracks:
            i = bisect.bisect_left(t._mt, t.last_seen - self.window)
            sl.append(max(i, len(t._mt) - self.max_points) if self.max_points else i)
        n = np.array([len(t._mt) - i for t, i in zip(tracks, sl)])
        tot = int(n.sum())
        starts = np.concatenate([[0], np.cumsum(n)[:-1]])       # the tracks' rows are contiguous
        g = np.repeat(np.arange(len(tracks)), n)
        # rows: t, x, y, z
        X = np.empty((tot, 4))
        X[:, 0] = np.fromiter(itertools.chain.from_iterable(t._mt[i:] for t, i in zip(tracks, sl)), float, tot)
        X[:, 1:] = np.array(list(itertools.chain.from_iterable(t._mp[i:] for t, i in zip(tracks, sl))))
        mean = np.add.reduceat(X, starts, axis=0) / n[:, None]
        tb, pb = mean[:, 0], mean[:, 1:]
        D = X - mean[g]                                         # dt, dx, dy, dz about the means
        dtv = D[:, 0]
        M = np.add.reduceat(D[:, :3] * dtv[:, None], starts, axis=0)   # S, sum dt dx, sum dt dy
        S = M[:, 0]
        q = D[:, 1:3]
        with np.errstate(invalid="ignore", divide="ignore"):
            vo = M[:, 1:3] / S[:, None]
            res = q - dtv[:, None] * vo[g]
            sig2 = np.where(n > 2, np.add.reduceat((res * res).sum(axis=1), starts) / (2 * np.maximum(n - 2, 1)), 0.0)
            io = S / np.maximum(sig2, self.sigma_floor ** 2)
        own = (n >= 2) & (S > 0) & (X[starts + n - 1, 0] > X[starts, 0])     # a time span, not rounding
        Ib = getattr(self, "_Ib", None) if self._belt_ok() else None
        v = np.where(own[:, None], vo, np.nan)
        status = np.where(own, "own history only", NOT_ENOUGH_DATA).astype(object)
        if Ib is not None:
            mo = self.belt.motion
            vb = np.stack([mo.v_ref[0] - mo.omega * (pb[:, 1] - mo.ref[1]), mo.v_ref[1] + mo.omega * (pb[:, 0] - mo.ref[0])],
                          axis=1)
            iw = np.where(own, io, 0.0)
            a, b, c, d = Ib[0, 0] + iw, np.full(len(iw), Ib[0, 1]), np.full(len(iw), Ib[1, 0]), Ib[1, 1] + iw
            vo0 = np.where(own[:, None], vo, 0.0)
            rx = iw * vo0[:, 0] + Ib[0, 0] * vb[:, 0] + Ib[0, 1] * vb[:, 1]
            ry = iw * vo0[:, 1] + Ib[1, 0] * vb[:, 0] + Ib[1, 1] * vb[:, 1]
            det = a * d - b * c
            v = np.stack([(d * rx - b * ry) / det, (a * ry - c * rx) / det], axis=1)
            status = np.where(own, OK, "belt velocity only").astype(object)
        Tt = np.array([T for _, T in targets])
        pos = pb.copy()
        pos[:, :2] += v * (Tt - tb)[:, None]
        out = []
        for k, (t_last, T) in enumerate(targets):
            if status[k] == NOT_ENOUGH_DATA:
                out.append(_fail(self.name, T, t_last))
            else:
                out.append(Prediction(pos[k], T, T - t_last, self.name, status[k], True, {"velocity": v[k]}))
        return out

    def predict(self, track, horizon=None, stamp=None) -> Prediction:
        t_last, T = _target(track, horizon, stamp)
        fit = self.velocity(track)
        if fit is None:
            return _fail(self.name, T, t_last)
        tb, pb, v, status = fit
        pos = pb.copy()
        pos[:2] += v * (T - tb)
        return Prediction(pos, T, T - t_last, self.name, status, True, {"velocity": v})


class BeltMotionPredictor(Predictor):
    """The belt's rigid motion (the virtual encoder's twist) applied to the track's position,
    itself the mean of its recent detections each carried to the last one's stamp by that motion.
    Falls back to constant velocity without a belt estimate."""

    name = "belt_motion"

    def __init__(self, window: float = 2.0, max_points: int = 60):
        super().__init__()
        self.window, self.max_points = float(window), int(max_points)
        self._cv = ConstantVelocityPredictor(window, max_points)

    def update(self, tracks=(), belt=None, stamp=None):
        super().update(tracks, belt, stamp)
        self._cv.update(tracks, belt, stamp)

    def predict(self, track, horizon=None, stamp=None) -> Prediction:
        t_last, T = _target(track, horizon, stamp)
        if not self._belt_ok():
            p = self._cv.predict(track, stamp=T)
            p.method, p.status = self.name, f"fallback: constant velocity ({p.status})" if p.ok else p.status
            return p
        t, p = track.measured_arrays(since=t_last - self.window, max_points=self.max_points)
        now = self.belt.motion.displace(p[:, :2], t_last - t).mean(axis=0)
        xy = self.belt.motion.displace(now[None], T - t_last)[0]
        return Prediction(np.array([xy[0], xy[1], p[:, 2].mean()]), T, T - t_last, self.name, OK, True)


class TrajectoryAnalogPredictor(Predictor):
    """The original's method: translate an earlier bottle's trajectory.

    Args:
        max_offset: m; an earlier bottle must have passed this close to where the track is now.
        smooth: detections used for each local line fit (noise).
        min_reference_points: detections an earlier track needs.
        library_size: most recent earlier tracks kept as references.
    """

    name = "trajectory_analog"

    def __init__(self, max_offset: float = 0.05, smooth: int = 5, min_reference_points: int = 5, library_size: int = 60):
        super().__init__()
        self.max_offset, self.smooth = float(max_offset), max(2, int(smooth))
        self.min_reference_points, self.library_size = int(min_reference_points), int(library_size)
        self._library: Dict[int, Track] = {}
        self._cache: Dict[int, tuple] = {}
        self._cv = ConstantVelocityPredictor()

    def update(self, tracks=(), belt=None, stamp=None):
        super().update(tracks, belt, stamp)
        self._cv.update(tracks, belt, stamp)
        for t in tracks:
            if t.confirmed and t.hits >= self.min_reference_points:
                self._library[t.uid if t.uid >= 0 else id(t)] = t
        if len(self._library) > self.library_size:
            keep = sorted(self._library.items(), key=lambda kv: kv[1].created)[-self.library_size:]
            self._library = dict(keep)
            self._cache = {k: v for k, v in self._cache.items() if k in self._library}

    def _arrays(self, key, tr: Track):
        c = self._cache.get(key)
        if c is not None and c[0] == len(tr.history):
            return c[1], c[2]
        t, p = tr.measured_arrays()
        self._cache[key] = (len(tr.history), t, p)
        return t, p

    @staticmethod
    def _local(t, p, at, k):
        """Position (3,) and velocity (3,) at time `at` from a line through the k detections nearest `at`."""
        idx = np.argsort(np.abs(t - at))[:k]
        tt, pp = t[idx], p[idx]
        tb = tt.mean()
        pb = pp.mean(axis=0)
        S = float(((tt - tb) ** 2).sum())
        v = ((tt - tb) @ (pp - pb)) / S if S > 0 else np.zeros(3)
        return pb + v * (at - tb), v

    def predict(self, track, horizon=None, stamp=None) -> Prediction:
        t_last, T = _target(track, horizon, stamp)
        tq, pq = track.measured_arrays(max_points=self.smooth)
        if len(tq) == 0:
            return _fail(self.name, T, t_last)
        if len(tq) >= 2:
            here, _ = self._local(tq, pq, t_last, self.smooth)
        else:
            here = pq[-1]
        x = T - t_last
        best = None
        for key, ref in self._library.items():
            if ref is track or ref.created >= track.created:
                continue
            tr, pr = self._arrays(key, ref)
            if len(tr) < self.min_reference_points:
                continue
            d = np.hypot(pr[:, 0] - here[0], pr[:, 1] - here[1])
            i = int(np.argmin(d))
            if d[i] > self.max_offset:
                continue
            q0, v0 = self._local(tr, pr, tr[i], self.smooth)
            vv = float(v0[:2] @ v0[:2])
            tau = tr[i] + (float((here - q0)[:2] @ v0[:2]) / vv if vv > 0 else 0.0)
            delta = here - self._local(tr, pr, tau, self.smooth)[0]
            target = tau + x
            beyond = max(0.0, target - tr[-1])
            if beyond == 0.0:
                q, _ = self._local(tr, pr, target, self.smooth)
            else:
                # past the earlier bottle's last detection: carry on with the belt's velocity
                # there (or that bottle's own over its last detections)
                qe, ve = self._local(tr, pr, tr[-1], 3 * self.smooth)
                if self._belt_ok():
                    ve = self.belt.velocity_at(qe[None])[0]
                q = qe + ve * beyond
            score = (beyond, -ref.created)
            if best is None or score < best[0]:
                best = (score, q + delta, ref.id, beyond, float(np.hypot(*delta[:2])))
        if best is None:
            p = self._cv.predict(track, stamp=T)
            p.method = self.name
            p.status = f"fallback: constant velocity ({p.status}; no earlier bottle passed here)" if p.ok else p.status
            return p
        _, pos, rid, beyond, off = best
        status = OK if beyond == 0.0 else f"extrapolated {beyond:.2f} s past the earlier bottle's last detection"
        pos = pos.copy()
        pos[2] = pq[:, 2].mean()
        return Prediction(pos, T, x, self.name, status, True, {"reference": rid, "offset": off, "extrapolated": beyond})


@dataclass
class ArcModel:
    """Fitted belt arc: centre (2,), radius (mean over the bottles, m), omega (rad/s),
    rms (m, geometric residual), n_points, n_tracks, span (rad of arc covered), stamp."""

    centre: np.ndarray
    radius: float
    omega: float
    rms: float
    n_points: int
    n_tracks: int
    span: float
    stamp: float


class ArcPredictor(Predictor):
    """Circular-arc prediction (see the module docstring).

    Args:
        window: s of track history pooled for the fit.
        max_points_per_track: subsampling of each track's detections for the fit.
        min_points: pooled detections needed.
        max_radius: m; a fitted radius above this means a straight belt (fall back to CV).
        min_span: rad of arc the pooled detections must cover.
        refit_period: s between fits (update() refits when due).
        track_window: s of the predicted track's own history used for its radius and phase.
        fallback: the constant-velocity predictor used before the first fit and when none is
            found (a new one if not given; update() updates it).
        keep_model: s a fitted arc is kept through refits that lack the data to fit (too few
            detections, too little arc: the camera looked away while the arm picked); a refit
            that finds the belt straight replaces it at once.
        adopt: use each refit's result as the model (as above). AutoPredictor sets it False and
            adopts a fit itself only when it explains the paths better than straight lines.

    update() returns True when it refitted (every refit_period s); `fitted` holds that fit's
    result (None when it found none, `reason` says why), `model` the arc predictions use.
    """

    name = "arc"

    def __init__(self, window: float = 6.0, max_points_per_track: int = 30, min_points: int = 12, max_radius: float = 10.0,
                 min_span: float = 0.05, refit_period: float = 0.5, track_window: float = 2.0,
                 fallback: Optional["ConstantVelocityPredictor"] = None, keep_model: float = 30.0,
                 adopt: bool = True):
        super().__init__()
        self.window, self.max_points_per_track = float(window), int(max_points_per_track)
        self.min_points, self.max_radius = int(min_points), float(max_radius)
        self.min_span, self.refit_period, self.track_window = float(min_span), float(refit_period), float(track_window)
        self.model: Optional[ArcModel] = None
        self.fitted: Optional[ArcModel] = None
        self.adopt = bool(adopt)
        self.reason = "no fit yet"
        self._last_fit = -math.inf
        self._cv = fallback if fallback is not None else ConstantVelocityPredictor()
        self.keep_model = float(keep_model)

    def update(self, tracks=(), belt=None, stamp=None) -> bool:
        super().update(tracks, belt, stamp)
        self._cv.update(tracks, belt, stamp)
        tracks = list(tracks)
        if stamp is None:
            stamp = max((t.last_seen for t in tracks), default=-math.inf)
        if stamp - self._last_fit >= self.refit_period:
            self._last_fit = stamp
            new = self.fitted = self.fit(tracks, stamp)
            if not self.adopt:
                return True
            lacking = new is None and self.reason.startswith(("not enough detections", "the detections cover too little"))
            if lacking and self.model is not None and stamp - self.model.stamp <= self.keep_model:
                # the belt did not change shape while the camera looked away (a pick): the first
                # refit after it, on a few frames, must not drop the arc for constant velocity,
                # whose tangent runs ~33 mm off a 0.6 m arc over a 2 s horizon (arc_auto_1.6's misses)
                return True
            self.model = new
            return True
        return False

    def fit(self, tracks, stamp: float) -> Optional[ArcModel]:
        pts, ts, grp = [], [], []
        k = 0
        for tr in tracks:
            if not tr.confirmed:
                continue
            t, p = tr.measured_arrays(since=stamp - self.window)
            if len(t) < 2:
                continue
            if len(t) > self.max_points_per_track:
                sel = np.linspace(0, len(t) - 1, self.max_points_per_track).round().astype(int)
                t, p = t[sel], p[sel]
            pts.append(p[:, :2])
            ts.append(t)
            grp.append(np.full(len(t), k))
            k += 1
        if k == 0 or sum(len(t) for t in ts) < self.min_points:
            self.reason = "not enough detections for an arc fit"
            return None
        P, Tt, G = np.concatenate(pts), np.concatenate(ts), np.concatenate(grp)
        mu = P.mean(axis=0)
        Q = P - mu
        # algebraic (Kasa) fit of concentric circles: |q|^2 = 2 c.q + e_k
        A = np.zeros((len(Q), 2 + k))
        A[:, 0:2] = 2.0 * Q
        A[np.arange(len(Q)), 2 + G] = 1.0
        b = (Q * Q).sum(axis=1)
        sol, *_ = np.linalg.lstsq(A, b, rcond=None)
        c0 = sol[:2]
        r2 = sol[2:] + c0 @ c0
        if not np.all(np.isfinite(sol)) or np.any(r2 <= 0) or math.sqrt(float(r2.mean())) > 50 * self.max_radius:
            self.reason = "no curvature (straight belt)"
            return None
        r0 = np.sqrt(r2)

        def fun(x):
            return np.hypot(Q[:, 0] - x[0], Q[:, 1] - x[1]) - x[2:][G]

        def jac(x):
            dq = Q - x[:2]
            n = np.hypot(dq[:, 0], dq[:, 1])[:, None]
            Jm = np.zeros((len(Q), 2 + k))
            Jm[:, :2] = -dq / n
            Jm[np.arange(len(Q)), 2 + G] = -1.0
            return Jm

        res = least_squares(fun, np.concatenate([c0, r0]), jac=jac, method="lm", xtol=1e-12, ftol=1e-12)
        c, radii = res.x[:2], res.x[2:]
        R = float(np.mean(radii))
        if not np.isfinite(R) or R > self.max_radius:
            self.reason = f"no curvature (fitted radius {R:.1f} m: straight belt)"
            return None
        ang = np.arctan2(Q[:, 1] - c[1], Q[:, 0] - c[0])
        num = den = 0.0
        for g in range(k):
            sel = G == g
            th = np.unwrap(ang[sel])
            tt = Tt[sel]
            dtt = tt - tt.mean()
            num += float(dtt @ (th - th.mean()))
            den += float(dtt @ dtt)
        # the arc covered, over all tracks (angles relative to their mean direction)
        mean_dir = math.atan2(float(np.sin(ang).mean()), float(np.cos(ang).mean()))
        rel = (ang - mean_dir + np.pi) % (2 * np.pi) - np.pi
        span = float(rel.max() - rel.min())
        if span < self.min_span or den <= 0:
            self.reason = f"the detections cover too little arc ({span:.3f} rad)"
            return None
        rms = float(np.sqrt(np.mean(res.fun ** 2)))
        self.reason = "ok"
        return ArcModel(c + mu, R, num / den, rms, len(Q), k, span, stamp)

    def predict(self, track, horizon=None, stamp=None) -> Prediction:
        t_last, T = _target(track, horizon, stamp)
        m = self.model
        if m is None:
            p = self._cv.predict(track, stamp=T)
            p.method = self.name
            p.status = f"fallback: constant velocity ({self.reason})" if p.ok else p.status
            return p
        t, p = track.measured_arrays(since=t_last - self.track_window)
        if len(t) == 0:
            return _fail(self.name, T, t_last)
        d = p[:, :2] - m.centre
        r = float(np.hypot(d[:, 0], d[:, 1]).mean())
        th = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        # phase at the mean stamp given the pooled angular velocity
        th0 = float(np.mean(th - m.omega * (t - t.mean())))
        a = th0 + m.omega * (T - t.mean())
        pos = np.array([m.centre[0] + r * math.cos(a), m.centre[1] + r * math.sin(a), p[:, 2].mean()])
        return Prediction(pos, T, T - t_last, self.name, OK, True, {"radius": r, "centre": m.centre.copy(), "omega": m.omega})


class AutoPredictor(Predictor):
    """``prediction: auto``: the belt's observed shape picks the predictor. The tracks' paths are
    fitted with concentric circles (ArcPredictor's fit, every refit_period s); when `confirm` fits
    in a row find a curve (radius at most max_radius m, rms residual at most max_rms m) the arc
    predictor is used, when `confirm` fits in a row find none (a straight belt: no fit, or a radius
    beyond max_radius) constant velocity is. `choice` and `reason` say which and why; `changed`
    is set when the choice changes (the controller logs it and clears it).

    A curve must also explain the paths better than straight lines do: the arc fit's rms at most
    line_ratio (0.5) x the rms about parallel lines (a common direction, an offset per track: the
    straight belt's model, see _line_rms). Only such a fit becomes the arc predictor's model; one
    that does not, or finds no curve, votes for constant velocity and leaves the model as it was
    until `confirm` votes switch (the arc's predictions do not fall back on one odd refit). A straight
    belt seen through a slightly imperfect calibration bends its tracks by a millimetre or so, and
    concentric circles of large radius fit that bend as well as lines do (on default.yaml a
    radius of 1.86 m with 1.4 mm rms was taken for a curve before this test); a 0.6 m arc over
    the 0.3 m view departs 19 mm from its chord and no line comes near it.

    max_radius 3 m: the station's arcs are 0.6 m; over a 0.3 m view a 3 m arc departs 4 mm from
    its chord, about what constant velocity's prediction tolerates (docs/tracking.md).

    A fit votes only once the tracks cover `min_length` (0.15 m) of the belt along its direction:
    over less a 0.6 m arc departs under 5 mm from its chord, and the first fits of a run (short
    tracks) found "no curvature" on the arc, which made the choice settled on constant velocity
    and the first pick closed on nothing. And the line test has hysteresis: the arc is chosen at
    line_ratio (0.5), kept up to line_ratio_keep (0.8): on the 0.6 m arc a fit after a pick gave
    1.4 mm against lines' 2.7 mm (0.52), which without it switched back to constant velocity for
    the next pick, which missed; a straight belt's curve fits no better than its lines (about 1)."""

    name = "auto"

    def __init__(self, constant_velocity: Optional[dict] = None, arc: Optional[dict] = None, max_radius: float = 3.0,
                 max_rms: float = 0.004, confirm: int = 2, line_ratio: float = 0.5, line_ratio_keep: float = 0.8,
                 min_length: float = 0.15):
        super().__init__()
        self.cv = ConstantVelocityPredictor(**(constant_velocity or {}))
        # the arc's own fallback (before its first fit) is the same predictor
        self.arc = ArcPredictor(**(arc or {}), fallback=self.cv, adopt=False)
        self.max_radius, self.max_rms, self.confirm = float(max_radius), float(max_rms), int(confirm)
        self.line_ratio, self.line_ratio_keep, self.min_length = float(line_ratio), float(line_ratio_keep), float(min_length)
        self.line_rms = math.nan
        self.choice = "constant_velocity"
        self.reason = "constant velocity until the tracks' paths are fitted"
        self.changed = False
        self._fits = self._votes = 0
        self._vote = None

    def update(self, tracks=(), belt=None, stamp=None):
        super().update(tracks, belt, stamp)
        if not self.arc.update(tracks, belt, stamp):  # updates self.cv too; True when it refitted
            return
        m = self.arc.fitted
        if m is None and self.arc.reason.startswith(("not enough detections", "the detections cover too little")):
            return  # too little seen yet to tell a curve from a line: no vote
        t_fit = stamp if stamp is not None else (m.stamp if m is not None else None)
        if t_fit is None or self._length(tracks, t_fit) < self.min_length:
            return  # the tracks cover too short a stretch of the belt to tell: no vote
        self._fits += 1
        curved = m is not None and m.radius <= self.max_radius and m.rms <= self.max_rms
        if curved:
            self.line_rms = self._line_rms(tracks, t_fit)
            ratio = self.line_ratio_keep if self.choice == "arc" else self.line_ratio
            curved = m.rms <= ratio * self.line_rms
        if curved:
            self.arc.model = m  # a fit that explains the paths better than lines replaces the arc's
        vote = "arc" if curved else "constant_velocity"
        self._votes = self._votes + 1 if vote == self._vote else 1
        self._vote = vote
        if vote != self.choice and self._votes >= self.confirm:
            self.choice, self.changed = vote, True
            self.reason = (f"the tracks' paths curve: radius {m.radius:.3f} m about ({m.centre[0]:.3f}, "
                           f"{m.centre[1]:.3f}), rms {1000 * m.rms:.1f} mm over {m.n_tracks} tracks (straight lines: "
                           f"{1000 * self.line_rms:.1f} mm): arc" if curved else
                           "the tracks' paths are straight (" + (f"an arc of radius {m.radius:.2f} m fits with rms "
                                                                   f"{1000 * m.rms:.1f} mm, lines with "
                                                                   f"{1000 * self.line_rms:.1f} mm"
                                                                   if m is not None else self.arc.reason)
                           + "): constant velocity")

    @property
    def settled(self) -> bool:
        """Has the belt's shape been measured: `confirm` fits that could tell a curve from a line
        (the controller picks only then: a first pick on a curved belt with constant velocity's
        prediction closes on nothing)."""
        return self._fits >= self.confirm

    def _length(self, tracks, stamp: float) -> float:
        """m of the belt the confirmed tracks' points (the arc fit's window) cover along their
        principal direction."""
        pts = [tr.measured_arrays(since=stamp - self.arc.window)[1][:, :2] for tr in tracks if tr.confirmed]
        pts = [p for p in pts if len(p)]
        if not pts:
            return 0.0
        q = np.concatenate(pts)
        q = q - q.mean(axis=0)
        if len(q) < 2:
            return 0.0
        _, _, vt = np.linalg.svd(q, full_matrices=False)
        d = q @ vt[0]
        return float(d.max() - d.min())

    def _line_rms(self, tracks, stamp: float) -> float:
        """rms (m) of the confirmed tracks' points (the arc fit's window) about parallel straight
        lines: one direction common to all tracks, an offset per track (the straight belt's model,
        as the arc's is concentric circles: the least-squares fit is each track's points about
        their own mean, projected across the principal direction of them all).

        Not a line per track: a track seen over a few centimetres of a 0.6 m arc is straight to
        within the detections' noise, so free lines fitted as well as the circles and the choice
        went back to constant velocity (arc_auto_2.0.yaml, 2026-12-18: "an arc of radius 1.38 m
        fits with rms 0.4 mm, lines with 0.4 mm", and the next approach was aborted). On an arc
        the tracks' directions differ by the arc they are apart; on a straight belt they do not,
        and parallel lines fit as well as free ones."""
        qs = []
        for tr in tracks:
            if not tr.confirmed:
                continue
            _, p = tr.measured_arrays(since=stamp - self.arc.window)
            if len(p) < 3:
                continue
            qs.append(p[:, :2] - p[:, :2].mean(axis=0))
        if not qs:
            return math.nan
        q = np.concatenate(qs)
        _, _, vt = np.linalg.svd(q, full_matrices=False)
        r = q @ vt[1]  # distances across the common direction
        return float(np.sqrt(np.mean(r * r)))

    def predict(self, track, horizon=None, stamp=None) -> Prediction:
        return (self.arc if self.choice == "arc" else self.cv).predict(track, horizon, stamp)


PREDICTORS = {c.name: c for c in (ConstantVelocityPredictor, TrajectoryAnalogPredictor, ArcPredictor, BeltMotionPredictor,
                                  AutoPredictor)}
