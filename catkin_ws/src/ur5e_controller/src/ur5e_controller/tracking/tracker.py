"""The better tracker: belt-motion prediction, gating, global assignment, confirmation,
deletion and coasting (ROS-free).

Bottles on a belt do not move independently: they all ride one rigid surface. The tracker
therefore keeps one motion model for the whole belt, a planar twist (see :mod:`.motion`),
estimated from the tracks themselves (their displacements over the last few frames), and
predicts every track with it. That is what lets it track at belt speeds where a bottle moves
several spacings between frames (nearest neighbours stop working at half a spacing per frame;
the original states v_max = FPS x spacing).

Per frame (stamp, points (N, 3) in a fixed frame whose xy plane is the lip plane):

1. Predict every live track from its last measurement with the belt motion.
2. Associate in two passes, both globally optimal (scipy's linear_sum_assignment): a coarse
   pass with a gate of 0.45 x the median nearest-neighbour distance between this frame's
   detections (so it can never pick a neighbour), whose median residual corrects the
   predictions (a speed change the model has not caught up with), then the fine pass with the
   tight gate (`gate`, grown by `gate_growth` per missed frame); what is left over is paired
   within the coarse gate (a single bottle that slipped or was bumped).
3. Matched tracks take the detection; a tentative track becomes confirmed (and gets its id) at
   `min_hits` detections. Unmatched confirmed tracks whose prediction is in view coast (their
   predicted position enters the history, measured=False) for up to `max_coast` frames, then are
   deleted; out of view (the caller's in_view says so) they wait without counting misses, for
   picking, up to `keep_out_of_view` s. Unmatched tentative tracks survive `tentative_coast`
   missed frames, then are dropped (false positives). Unmatched detections start tentative tracks,
   but not one within `min_separation` of a detection this frame gave a track (or of one that
   started a track before it, in the detector's order): two standing bottles' lips are at least a
   body's width apart, so that is a second detection of the same lip (a box drawn around the
   bottle's whole top or its shoulder beside the lip's own box, which IoU NMS lets through), and
   a track started from it would follow the bottle beside the first, under a second id.
4. The belt motion is refitted to the matched tracks' displacements of the last `motion_frames`
   frames (chord least squares, :func:`.belt_velocity.fit_twist`).

Bootstrapping the motion without aliasing. Before the tracker has a motion (start-up, or after
it lost it: most expected tracks unmatched for `lost_frames` frames, nothing matched at all, the
tracks' displacements not fitting one rigid motion to `max_motion_residual`, or no matched bottle
for `motion_stale` s) it does not associate by distance at all. It keeps the raw detections of the
last `bootstrap_frames` frames and registers consecutive ones (:func:`.motion.register`): rigid
motions that map the lips of one frame onto the next, each then scored on *every* transition
under one constant twist (refitted to all its correspondences): matches, minus twice the lips it
carries into a view where nothing was detected. The winner must score at least 3 and two more
than any distinct alternative; then the buffered frames' tentative tracks are joined along its
correspondences and normal tracking starts (a re-found motion gives the bottles in view new ids). What this assumes (and
docs/tracking.md states): the belt moves at a constant velocity over those frames; bottles do not
form an exactly regular lattice (random lateral offsets, the station's spawner default +-20 mm,
or random gaps); bottles stay in view over at least two consecutive frames; the rotation between
frames is below `reg_max_rotation`. Nothing about the belt's speed, direction or path is given
to it.
"""
from __future__ import annotations

import collections
import math
from typing import List, Optional

import numpy as np
from scipy.optimize import linear_sum_assignment

from .belt_velocity import BeltVelocity, BeltVelocityEstimator, fit_twist
from .motion import PlanarMotion, match_count, median, register
from .tracks import COASTING, CONFIRMED, DELETED, OUT_OF_VIEW, TENTATIVE, InView, Track, Tracker

_BIG = 1e6


class _Frame:
    __slots__ = ("stamp", "xy", "z", "owners", "view")

    def __init__(self, stamp, xy, z, owners, view):
        self.stamp, self.xy, self.z, self.owners, self.view = stamp, xy, z, owners, view


class MotionTracker(Tracker):
    """Belt-motion tracker (see the module docstring). Lengths in m, times in s.

    Args:
        gate: fine association gate for a track seen in the previous frame.
        gate_growth: added to the gate per consecutive missed frame.
        coarse_fraction: coarse gate as a fraction of the detections' median nearest-neighbour
            distance; coarse_gate_max caps it.
        min_hits: detections that confirm a track.
        max_coast: missed in-view frames before a confirmed track is deleted.
        tentative_coast: missed in-view frames a tentative track survives.
        keep_out_of_view: s a track that left the view is kept (predicted) after its last detection.
        reacquire_time: s after its last detection a track can still be matched again (at least
            max_coast + 1.5 frame intervals; one that left the view long ago is only predicted: on
            an arc the twist would bring it round).
        reg_tol, reg_max_rotation: registration match tolerance (m) and largest rotation per frame (rad).
        bootstrap_frames: frames (3 or more) whose detections the motion must explain together.
        lost_fraction, lost_frames: the motion counts as lost when fewer than this fraction of the
            (>= 3) tracks expected in view are matched (and at least two are not), that many frames
            in a row, or when nothing at all is matched although tracks were expected in view, one
            frame more.
        motion_frames: the belt motion is fitted to the track displacements of this many frames.
        motion_stale: s without any matched bottle after which the motion must be re-found.
        max_motion_residual: m; when the median track displacement misses the fitted belt motion
            by more than this, the associations are wrong (aliasing) and the motion is re-found.
        min_separation: m; an unmatched detection this close to one a track has this frame is a
            second detection of that lip and starts no track (0 turns this off). Keep it below the
            narrowest bottle's width (two standing bottles' lips are at least that far apart).
        encoder_window, encoder_stale, encoder_min_span: the published belt velocity estimator's
            window, staleness and minimum span (see :class:`.BeltVelocityEstimator`).
    """

    def __init__(self, gate: float = 0.018, gate_growth: float = 0.004, coarse_fraction: float = 0.45,
                 coarse_gate_max: float = 0.08, min_hits: int = 2, max_coast: int = 3, tentative_coast: int = 1,
                 keep_out_of_view: float = 10.0, reacquire_time: float = 1.0,
                 reg_tol: float = 0.006, reg_max_rotation: float = 0.8, bootstrap_frames: int = 4,
                 lost_fraction: float = 0.7, lost_frames: int = 2, motion_frames: int = 3, motion_stale: float = 5.0,
                 max_motion_residual: float = 0.004, min_separation: float = 0.015,
                 encoder_window: float = 2.0, encoder_stale: float = 1.0, encoder_min_span: float = 0.2,
                 keep_finished: int = 5000):
        super().__init__(keep_finished)
        self.gate, self.gate_growth = float(gate), float(gate_growth)
        self.coarse_fraction, self.coarse_gate_max = float(coarse_fraction), float(coarse_gate_max)
        self.min_hits, self.max_coast, self.tentative_coast = max(1, int(min_hits)), int(max_coast), int(tentative_coast)
        self.keep_out_of_view = float(keep_out_of_view)
        self.reacquire_time = float(reacquire_time)
        self.reg_tol, self.reg_max_rotation = float(reg_tol), float(reg_max_rotation)
        self.lost_fraction, self.lost_frames = float(lost_fraction), int(lost_frames)
        self.motion_frames = max(1, int(motion_frames))
        self.motion_stale = float(motion_stale)
        self.max_motion_residual = float(max_motion_residual)
        self.min_separation = float(min_separation)
        if not self.min_separation >= 0.0:
            raise ValueError(f"min_separation must be >= 0 m, got {min_separation}")
        self.motion_residual = math.nan
        self.motion: Optional[PlanarMotion] = None
        self.motion_state = "none"          # "none" | "valid" | "lost"
        self._motion_seen = -math.inf       # last stamp the motion was supported by a match
        self._chords = collections.deque(maxlen=self.motion_frames)   # per frame: [(dx, dy, dt, mx, my, uid)]
        self._frame_chords: list = []
        self.encoder = BeltVelocityEstimator(window=encoder_window, stale_after=encoder_stale, min_span=encoder_min_span)
        self._buffer = collections.deque(maxlen=max(2, int(bootstrap_frames) - 1))
        self._next_id = 0
        self._next_uid = 0
        self._lost_count = 0
        self._nomatch_count = 0
        self._prev_stamp: Optional[float] = None

    # ------------------------------------------------------------------ public
    def belt_velocity(self, stamp: Optional[float] = None) -> BeltVelocity:
        """The virtual encoder: belt velocity from the confirmed tracks (see BeltVelocityEstimator)."""
        return self.encoder.estimate(stamp)

    def update(self, stamp: float, points, in_view: InView = None) -> List[Track]:
        P = self._accept_frame(stamp, points)
        if P is None:
            return self.tracks
        stamp = float(stamp)
        xy = P[:, :2]
        self._frame_chords = []
        if self.motion_state == "valid" and stamp - self._motion_seen > self.motion_stale:
            self.motion_state = "lost"
            self.stats["motion_stale"] += 1
        if self.motion_state != "valid" and len(P):
            self._bootstrap(stamp, xy, float(P[:, 2].mean()), in_view)
        tracks = self._tracks
        owners: List[Optional[Track]] = [None] * len(P)
        M = len(tracks)
        matched = np.zeros(M, bool)
        if M:
            lm = [t.last_measurement for t in tracks]
            ref = np.array([o.position for o in lm])
            seen = np.array([o.stamp for o in lm])
        else:
            ref, seen = np.zeros((0, 3)), np.zeros(0)
        pred = ref[:, :2] if self.motion is None else self.motion.displace(ref[:, :2], stamp - seen)
        # how long after its last detection a track may still be matched: reacquire_time, and at
        # least long enough to coast through max_coast missed frames
        frame_dt = stamp - self._prev_stamp if self._prev_stamp is not None else 0.0
        reacquire = max(self.reacquire_time, (self.max_coast + 1.5) * frame_dt)
        if in_view is None or M == 0:
            visible = np.ones(M, bool)
        else:
            visible = np.asarray(in_view(np.concatenate([pred, ref[:, 2:3]], axis=1)), bool).reshape(M)
            # a track unseen for long is only predicted, never expected in view again (on an arc the
            # belt's turn would carry it round into the image)
            visible &= (stamp - seen) <= reacquire
        if self.motion_state == "valid" and len(P) and M:
            # candidates: every track seen within reacquire, also one predicted just past the
            # image's edge (a lip the border cuts is detected inward of its centre, and flickers:
            # missed one frame, seen again the next, it must not start a second track)
            cand = np.nonzero(visible | (stamp - seen <= reacquire))[0]
            gates = self.gate + self.gate_growth * np.array([tracks[i].misses for i in cand], float)
            rescuable = np.array([tracks[i].status != TENTATIVE for i in cand], bool) & visible[cand]
            for ci, j in self._associate(pred[cand], gates, xy, rescuable):
                i = cand[ci]
                matched[i] = True
                owners[j] = tracks[i]
            self._check_lost(tracks, matched, visible, len(P))
        # apply
        for j, t in enumerate(owners):
            if t is not None:
                self._measure(t, stamp, P[j])
        survivors = []
        for i, t in enumerate(tracks):
            if matched[i]:
                survivors.append(t)
                continue
            if t.status == TENTATIVE:
                if self.motion_state != "valid":
                    if self._in_buffer(t):
                        survivors.append(t)
                elif visible[i] and t.misses < self.tentative_coast:
                    t.misses += 1
                    t.add(stamp, np.array([pred[i, 0], pred[i, 1], ref[i, 2]]), measured=False)
                    survivors.append(t)
                continue
            if visible[i]:
                t.misses += 1
                if t.misses > self.max_coast:
                    self._delete(t, stamp)
                    continue
                t.add(stamp, np.array([pred[i, 0], pred[i, 1], ref[i, 2]]), measured=False)
                t.status = COASTING
            else:
                if stamp - t.last_seen > self.keep_out_of_view:
                    self._delete(t, stamp)
                    continue
                t.status = OUT_OF_VIEW
            survivors.append(t)
        taken = [xy[j] for j in range(len(P)) if owners[j] is not None]
        for j in range(len(P)):
            if owners[j] is None:
                if self._duplicate(xy[j], taken):
                    self.stats["duplicates_dropped"] += 1
                    continue
                taken.append(xy[j])
                t = Track(-1, stamp, P[j])
                t.uid = self._new_uid()
                t._velocity_fn = self._velocity_of
                owners[j] = t
                survivors.append(t)
        self._tracks = survivors
        self._assigned(owners)
        # motion model
        if self._frame_chords:
            self._chords.append(self._frame_chords)
        if self.motion_state == "valid" and self._frame_chords:
            self._refit_motion()
        if len(P):
            self._buffer.append(_Frame(stamp, xy.copy(), float(P[:, 2].mean()), owners, in_view))
            if self.motion_state != "valid":
                # tentative tracks older than the buffered frames can no longer be joined
                oldest = self._buffer[0].stamp
                self._tracks = [t for t in self._tracks if t.status != TENTATIVE or t.last_seen >= oldest]
        self._prev_stamp = stamp
        self.last_stamp = stamp
        return self.tracks

    # ------------------------------------------------------------------ internals
    def _new_uid(self) -> int:
        self._next_uid += 1
        return self._next_uid

    def _velocity_of(self, t: Track) -> np.ndarray:
        if self.motion is None:
            return np.full(3, np.nan)
        v = self.motion.velocity_at(t.last_measurement.position[None, :2])[0]
        return np.array([v[0], v[1], 0.0])

    def _duplicate(self, p: np.ndarray, taken) -> bool:
        """Whether the lip-plane point p is within min_separation of one of the points taken."""
        if self.min_separation <= 0.0 or not taken:
            return False
        d = np.asarray(taken) - p
        return bool(np.min(np.hypot(d[:, 0], d[:, 1])) < self.min_separation)

    def _in_buffer(self, t: Track) -> bool:
        return bool(self._buffer) and t.last_seen >= self._buffer[0].stamp

    def _associate(self, pred, gates, xy, rescuable=None):
        """Coarse-to-fine global assignment; (track index, detection index) pairs. Tracks flagged
        rescuable (confirmed, predicted in view) may be paired within the coarse gate at the end."""
        M, N = len(pred), len(xy)
        if M == 0 or N == 0:
            return []
        diff = pred[:, None, :] - xy[None, :, :]
        D = np.sqrt((diff * diff).sum(axis=2))
        if N >= 2:
            dd = xy[:, None, :] - xy[None, :, :]
            DD = np.sqrt((dd * dd).sum(axis=2))
            np.fill_diagonal(DD, np.inf)
            nn = median(DD.min(axis=1))
            rc = min(self.coarse_fraction * nn, self.coarse_gate_max)
        else:
            rc = self.coarse_gate_max
        rc = max(rc, float(gates.max()))
        C = np.where(D < rc, D, _BIG)
        r, c = linear_sum_assignment(C)
        ok = C[r, c] < rc
        if np.any(ok):
            res = xy[c[ok]] - pred[r[ok]]
            corr = np.array([median(res[:, 0]), median(res[:, 1])])
            if np.hypot(*corr) > 1e-4:
                self.stats["coarse_corrections"] += 1
                diff += corr
                D = np.sqrt((diff * diff).sum(axis=2))
        C = np.where(D < gates[:, None], D, _BIG)
        r, c = linear_sum_assignment(C)
        ok = C[r, c] < gates[r]
        pairs = list(zip(r[ok].tolist(), c[ok].tolist()))
        # rescue: a bottle that alone jerked beyond the tight gate (it slipped or was bumped) is
        # still the only one within the coarse gate, which is less than half the spacing
        left_t = np.setdiff1d(np.arange(M), r[ok])
        if rescuable is not None:
            left_t = left_t[rescuable[left_t]]
        left_d = np.setdiff1d(np.arange(N), c[ok])
        if len(left_t) and len(left_d):
            Dl = D[np.ix_(left_t, left_d)]
            C = np.where(Dl < rc, Dl, _BIG)
            r2, c2 = linear_sum_assignment(C)
            ok2 = C[r2, c2] < rc
            if np.any(ok2):
                self.stats["rescued"] += int(ok2.sum())
                pairs += list(zip(left_t[r2[ok2]].tolist(), left_d[c2[ok2]].tolist()))
        return pairs

    def _check_lost(self, tracks, matched, visible, n_det):
        exp = [i for i, t in enumerate(tracks) if t.confirmed and visible[i]]
        n_match = int(matched[exp].sum()) if exp else 0
        # (two or more unmatched: a track at the edge of the view may just have left it)
        if len(exp) >= 3 and n_det >= 3 and n_match < self.lost_fraction * len(exp) and len(exp) - n_match >= 2:
            self._lost_count += 1
        else:
            self._lost_count = 0
        # nothing at all matched although tracks (tentative ones too) were expected in view: the
        # belt changed speed while nothing confirmed was in view, or the motion is wrong
        if n_det and np.any(visible) and not np.any(matched):
            self._nomatch_count += 1
        else:
            self._nomatch_count = 0
        if self._lost_count >= self.lost_frames or self._nomatch_count >= self.lost_frames + 1:
            self.motion_state = "lost"
            self.stats["motion_lost"] += 1
            self._lost_count = self._nomatch_count = 0

    def _measure(self, t: Track, stamp: float, p) -> None:
        prev = t.last_measurement
        t.add(stamp, p, measured=True)
        t.misses = 0
        if t.status == TENTATIVE:
            if t.hits >= self.min_hits:
                self._confirm(t)
        else:
            t.status = CONFIRMED
            self.encoder.add(t.uid, stamp, p)
        dt = stamp - prev.stamp
        if dt > 0:
            self._frame_chords.append((p[0] - prev.position[0], p[1] - prev.position[1], dt,
                                       0.5 * (p[0] + prev.position[0]), 0.5 * (p[1] + prev.position[1]), t.uid))
        self._motion_seen = stamp

    def _refit_motion(self) -> None:
        """The belt twist from the chords of the last motion_frames frames."""
        rows = [c for fr in self._chords for c in fr]
        A = np.array(rows)
        uids = A[:, 5].astype(np.int64)
        _, grp = np.unique(uids, return_inverse=True)
        fit = fit_twist(A[:, 0:2], A[:, 2], A[:, 3:5], grp, omega_prior=None if self.motion is None else self.motion.omega,
                        want_cov=False)
        if fit is None:
            return
        self.motion, self.motion_residual = fit[0], fit[3]
        if fit[3] > self.max_motion_residual and len(A) >= 3:
            # the tracks do not move as one rigid belt: associations are wrong (aliasing); the
            # motion is no prior for finding the right one
            self.motion_state = "lost"
            self.motion = None
            self._chords.clear()
            self.stats["motion_inconsistent"] += 1

    def _confirm(self, t: Track) -> None:
        t.id = self._next_id
        self._next_id += 1
        t.status = CONFIRMED
        for o in t.history:
            if o.measured:
                self.encoder.add(t.uid, o.stamp, o.position)

    def _delete(self, t: Track, stamp: float) -> None:
        t.status, t.deleted_at = DELETED, stamp
        self.finished.append(t)
        self.encoder.forget(t.uid)

    # ------------------------------------------------------------------ bootstrap
    def _bootstrap(self, stamp: float, xy: np.ndarray, z: float, in_view: InView) -> None:
        """Find the belt motion from the buffered frames and this one (see the module docstring);
        on success join the buffered frames' tracks and set the motion valid."""
        frames = [(f.stamp, f.xy, f.z, f.view) for f in self._buffer] + [(stamp, xy, z, in_view)]
        if len(frames) < self._buffer.maxlen + 1:
            return
        # steps: (points before, points after, dt, the view before, the view after, lip height)
        steps = [(frames[i][1], frames[i + 1][1], frames[i + 1][0] - frames[i][0], frames[i][3], frames[i + 1][3],
                  frames[i + 1][2]) for i in range(len(frames) - 1)]
        if any(st[2] <= 0 for st in steps):
            return
        tol = self.reg_tol
        dmax = max(st[2] for st in steps)
        cands: List[PlanarMotion] = []
        for a, b, dt, *_ in steps:
            for h in register(a, b, tol, self.reg_max_rotation * dt / dmax, top=10):
                cands.append(PlanarMotion.from_transform(h.R, h.t, dt, a.mean(axis=0)))
            if len(a) * len(b) <= 36:
                # few lips: every single correspondence, too (where one bottle per step is all
                # that the frames share, the two-point fits of chance pairs would crowd it out)
                for d in (b[None, :, :] - a[:, None, :]).reshape(-1, 2):
                    cands.append(PlanarMotion(d / dt, 0.0, a.mean(axis=0)))
        if self.motion is not None:
            cands.append(self.motion)
        scored = []
        for mo in cands:
            pairs, _ = self._score(mo, steps, tol)
            if sum(1 for p in pairs if len(p)) < 2:
                continue
            fit = self._refit(steps, pairs)
            if fit is None or fit[1] > 0.5 * self.max_motion_residual:
                continue
            mo2 = fit[0]
            pairs, unexplained = self._score(mo2, steps, tol)
            matched = sum(len(p) for p in pairs)
            if sum(1 for p in pairs if len(p)) < 2 or unexplained > 0.25 * (matched + unexplained) + 1:
                continue
            # each lip the motion carries into view where nothing was seen counts against it twice
            scored.append((matched - 2 * unexplained, mo2, pairs))
        if not scored:
            self.stats["bootstrap_failed"] += 1
            return
        scored.sort(key=lambda s: -s[0])
        best = scored[0]
        probe, dprobe = steps[-1][0], steps[-1][2]
        moved = best[1].displace(probe, dprobe)
        rivals = [s for s in scored[1:] if s[0] >= best[0] - 1
                  and np.max(np.linalg.norm(s[1].displace(probe, dprobe) - moved, axis=1)) > 3 * tol]
        if rivals and self.motion is not None:
            # the prior (the motion before it was lost) breaks the tie
            prior = self.motion.displace(probe, dprobe)
            options = [best] + rivals
            best = min(options, key=lambda s: float(np.max(np.linalg.norm(s[1].displace(probe, dprobe) - prior, axis=1))))
            rivals = []
            self.stats["bootstrap_prior_used"] += 1
        if rivals:
            self.stats["bootstrap_ambiguous"] += 1
            return
        if best[0] < min(3, len(steps)):
            self.stats["bootstrap_weak"] += 1
            return
        total, mo, pairs = best
        # join the buffered frames' tracks along the correspondences
        buf = list(self._buffer)
        self._tracks = [t for t in self._tracks if t.status != TENTATIVE or t.last_seen >= buf[0].stamp]
        for i in range(len(buf) - 1):
            f0, f1 = buf[i], buf[i + 1]
            for a, b in pairs[i]:
                t0, t1 = f0.owners[a], f1.owners[b]
                if t0 is None or t1 is None or t0 is t1:
                    continue
                if t1.status == TENTATIVE and t1.hits == 1 and t0.last_seen == f0.stamp and t1 in self._tracks:
                    self._tracks.remove(t1)
                    self._measure(t0, f1.stamp, t1.history[0].position)
                    f1.owners[b] = t0
        self.motion = mo
        self.motion_state = "valid"
        self._chords.clear()
        self._motion_seen = stamp
        self._lost_count = 0
        self.stats["bootstraps"] += 1

    @staticmethod
    def _score(mo: PlanarMotion, steps, tol):
        """Per step the correspondences a motion explains, and the number of lips it moves into
        the next frame's view where nothing was detected (or back into the previous frame's view
        where nothing was)."""
        pairs, unexplained = [], 0
        for a, b, dt, view_a, view_b, z in steps:
            moved = mo.displace(a, dt)
            p = match_count(moved, b, tol)[0]
            pairs.append(p)
            for view, pts, idx in ((view_b, moved, p[:, 0]), (view_a, mo.displace(b, -dt) if len(b) else b, p[:, 1])):
                if view is not None and len(pts):
                    inside = np.asarray(view(np.concatenate([pts, np.full((len(pts), 1), z)], axis=1)), bool)
                    inside[idx] = False
                    unexplained += int(inside.sum())
        return pairs, unexplained

    @staticmethod
    def _refit(steps, pairs):
        """One constant twist fitted (chord least squares) to every step's correspondences:
        (PlanarMotion, median residual m) or None."""
        d, dt, m = [], [], []
        for (a, b, h, *_), p in zip(steps, pairs):
            if len(p):
                d.append(b[p[:, 1]] - a[p[:, 0]])
                m.append(0.5 * (b[p[:, 1]] + a[p[:, 0]]))
                dt.append(np.full(len(p), h))
        if not d:
            return None
        d, dt, m = np.concatenate(d), np.concatenate(dt), np.concatenate(m)
        fit = fit_twist(d, dt, m, np.arange(len(d)), outlier_sigma=math.inf, want_cov=False)
        return None if fit is None else (fit[0], fit[3])
