"""A drift monitor between calibration checks (ROS-free): has the camera moved since the last
passed check? From data the controller already has, at the observation pose:

1. **Frame-to-frame jumps.** Each frame's lips (on the lip plane, base frame) against the previous
   frame's lips carried forward by the belt's velocity estimate over the time between them,
   matched nearest-neighbour: the median offset. Between consecutive frames of a still camera it
   is the detections' noise (about a millimetre); a camera knocked on its mount moves every lip
   at once, by about the camera's height times the tilt (0.30 m x 1 degree = 5 mm). Across a gap
   (the arm away picking, where a knock is likeliest) the belt may have changed speed meanwhile,
   so only the offset across the belt counts there.
   The same bottles must still be in view: a gap of a pick (several seconds) leaves none, so a
   knock during a pick is left to the next two signals.
2. **The belt's direction.** The belt-velocity estimate's heading against the one the reference
   period measured: a camera turned about its optical axis turns it by the same angle.
3. **The belt's centre line.** The mean position across the belt of the last `lateral_bottles`
   distinct bottles (the tracker's IDs; each bottle its own mean over the frames it was seen in)
   against the mean of the first `lateral_reference` bottles after the heading's reference: the
   bottles stand anywhere within the spawner's lateral jitter, but their mean does not move; a
   camera tilted about the belt's direction moves it by the camera's height times the tilt. Its
   noise is the jitter over the square root of the bottles (+-2 cm: a spread of 11.5 mm, 2.4 mm
   for the difference of 40 and 50 bottles), so the alarm is at `lateral_mm` or `lateral_sigma`
   standard errors of that difference (the spread measured in the reference), whichever is more.
   Counting bottles, not seconds: a station picking back to back watches about 1 s in 5, and 10 s
   of frames held 8-10 bottles (three false alarms at 8.0-8.3 mm in 556 s at the operating point,
   2026-12-25).

Signals 2 and 3 hold on a straight belt only: on a curved one the belt-velocity estimate's
heading and the lips' mean across a straight line change with where on the arc the bottles are
in view (on the 0.6 m arc the heading wandered 5.5 degrees in the first 16 s with nothing moved).
The caller says whether the belt is straight (`straight`, from its predictor's choice); on a
curved belt only the jumps are watched, and the references of 2 and 3 start again when it is
straight.

A jump raises the alarm when it lasts: the `confirm` frames after it are still off the frame
before it by as much (a single glitched frame jumps there and back). A heading beyond its
threshold in `confirm` consecutive frames raises it too. The caller then runs the full check;
`reset()` after a passed check or a recalibration starts a new reference.
Units: m, s, degrees; points (N, 3) in the tracking frame, velocities (3,).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np


@dataclass(frozen=True)
class DriftConfig:
    """step_mm: a frame-to-frame median offset beyond this (across the belt, or along it between
    consecutive frames) is a jump; gap: s between frames beyond which only the across-belt part
    counts; match_mm: nearest-neighbour gate; min_matches: lips matched for a pair to count;
    heading_deg: the belt's heading off the reference by more than this; reference_s: s of
    settled belt estimates the heading's reference averages; confirm / window: pairs beyond a
    threshold that raise the alarm (window: at most this many frames wait for the confirmation);
    lateral_mm, lateral_sigma, lateral_bottles, lateral_reference, lateral_min_frames: the centre
    line's alarm (mm, or that many standard errors if more), the bottles its mean is over, the
    bottles its reference is over, the frames a bottle needs to count."""

    step_mm: float = 4.0
    gap: float = 0.5
    match_mm: float = 25.0
    min_matches: int = 3
    heading_deg: float = 1.0
    reference_s: float = 10.0
    lateral_mm: float = 8.0
    lateral_sigma: float = 4.0
    lateral_bottles: int = 40
    lateral_reference: int = 50
    lateral_min_frames: int = 3
    confirm: int = 2
    window: int = 5

    def __post_init__(self):
        for k in ("step_mm", "gap", "match_mm", "heading_deg", "reference_s", "lateral_mm", "lateral_sigma"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"drift monitor: {k} must be a positive number, got {v!r}")
        if not (1 <= int(self.confirm) <= int(self.window)):
            raise ValueError(f"drift monitor: need 1 <= confirm <= window, got {self.confirm}, {self.window}")
        for k in ("lateral_bottles", "lateral_reference", "lateral_min_frames"):
            v = getattr(self, k)
            if not (isinstance(v, int) and v >= (1 if k == "lateral_min_frames" else 2)):
                raise ValueError(f"drift monitor: {k} must be a whole number of at least "
                                 f"{1 if k == 'lateral_min_frames' else 2}, got {v!r}")


class DriftMonitor:
    def __init__(self, cfg: DriftConfig = DriftConfig()):
        self.cfg = cfg
        self.reset()

    def reset(self):
        """A new reference (after a passed check or a recalibration)."""
        self._prev: Optional[Tuple[float, np.ndarray]] = None
        self._pending = None         # (stamp, lips, dt, offset) of the frame before an unconfirmed jump
        self._confirmed = self._waited = 0
        self._reset_belt_references()
        self._straight = True
        self._lateral_fed = False    # bottles with track ids given (the centre line is watched)
        self.alarm: Optional[str] = None
        self.last_offset_mm = (math.nan, math.nan)   # (along, across) of the last pair

    def _reset_belt_references(self):
        """The heading's and the centre line's references start again."""
        self._ref_heading: Optional[float] = None
        self._headings = []          # (stamp, heading rad) while the reference is being measured
        self._ref_start: Optional[float] = None
        self._heading_hits = 0
        self._bottles = {}           # track id -> [sum of across-belt positions m, frames], first seen first
        self._ref_ids = set()        # the reference's bottles (not counted again after it)
        self._ref_across: Optional[float] = None
        self._ref_spread = math.nan  # the standard deviation of the reference's per-bottle means (m)
        self.last_lateral_mm = math.nan               # the centre line's shift off the reference
        self.last_heading_deg = math.nan              # the last estimate's heading off the reference

    def update(self, stamp: float, points: np.ndarray, velocity: Optional[np.ndarray], settled: bool,
               straight: bool = True, bottles=None) -> Optional[str]:
        """One frame at the observation pose: its lips (N, 3) and the belt's velocity estimate
        (None or not settled: no heading and no carrying forward); `straight`: the belt is
        straight (else the heading and the centre line are not watched); `bottles`: (track id,
        position (3,)) of the tracked bottles seen in this frame, for the centre line (None: it
        is not watched). Returns the alarm's reason when it is raised now (once; then `alarm`
        holds it until reset)."""
        if self.alarm is not None:
            return None
        self._straight = bool(straight)
        self._lateral_fed = self._lateral_fed or bottles is not None
        P = np.asarray(points, float).reshape(-1, 3)
        P = P[np.all(np.isfinite(P), axis=1)]
        v = None if velocity is None else np.asarray(velocity, float).reshape(3)
        moving = v is not None and settled and np.all(np.isfinite(v)) and float(np.hypot(v[0], v[1])) > 1e-3
        why = None
        if moving and self._prev is not None and len(P) and len(self._prev[1]):
            why = self._jump(stamp, P, v)
        if moving and straight:
            why = why or self._heading(stamp, v)
            why = why or self._lateral(bottles)
        elif not straight:
            self._reset_belt_references()
        self._prev = (float(stamp), P)
        if why is not None:
            self.alarm = why
        return why

    def _offset(self, t0: float, P0: np.ndarray, stamp: float, P: np.ndarray, v: np.ndarray):
        """(along, across) median offset (m) of P from P0 carried forward to `stamp`, or None."""
        dt = stamp - t0
        if dt <= 0 or not len(P0):
            return None
        carried = P0[:, :2] + v[:2] * dt
        d = np.linalg.norm(P[:, None, :2] - carried[None], axis=2)
        j = np.argmin(d, axis=1)
        ok = d[np.arange(len(P)), j] <= self.cfg.match_mm / 1000.0
        if int(ok.sum()) < self.cfg.min_matches:
            return None
        off = np.median(P[ok, :2] - carried[j[ok]], axis=0)
        u = v[:2] / np.linalg.norm(v[:2])
        return float(off @ u), float(off[0] * -u[1] + off[1] * u[0])

    def _is_jump(self, off, dt: float) -> bool:
        lim = self.cfg.step_mm / 1000.0
        return off is not None and (abs(off[1]) > lim or (dt <= self.cfg.gap and abs(off[0]) > lim))

    def _jump(self, stamp: float, P: np.ndarray, v: np.ndarray) -> Optional[str]:
        t0, P0 = self._prev
        off = self._offset(t0, P0, stamp, P, v)
        if off is not None:
            self.last_offset_mm = (1000 * off[0], 1000 * off[1])
        if self._pending is not None:  # a jump seen: does it last against the frame before it?
            tp, Pp, dtp, first = self._pending
            o = self._offset(tp, Pp, stamp, P, v)
            if o is not None and self._is_jump(o, dtp):
                self._confirmed += 1
                if self._confirmed >= self.cfg.confirm:
                    self._pending = None
                    return (f"the lips jumped by {1000 * first[0]:+.1f} mm along and {1000 * first[1]:+.1f} mm across "
                            f"the belt between frames {dtp:.2f} s apart, and stayed (at most {self.cfg.step_mm:g} mm): "
                            "the camera may have moved")
                return None
            self._waited += 1
            if o is not None or self._waited >= self.cfg.window:
                self._pending = None  # it jumped back (a glitched frame), or no confirmation came
            return None
        if self._is_jump(off, stamp - t0):
            self._pending, self._confirmed, self._waited = (t0, P0, stamp - t0, off), 0, 0
        return None

    def _heading(self, stamp: float, v: np.ndarray) -> Optional[str]:
        h = math.atan2(v[1], v[0])
        if self._ref_heading is None:
            if self._ref_start is None:
                self._ref_start = stamp
            self._headings.append(h)
            if stamp - self._ref_start >= self.cfg.reference_s and len(self._headings) >= 5:
                self._ref_heading = math.atan2(np.median(np.sin(self._headings)), np.median(np.cos(self._headings)))
            return None
        dh = math.degrees(math.atan2(math.sin(h - self._ref_heading), math.cos(h - self._ref_heading)))
        self.last_heading_deg = dh
        self._heading_hits = self._heading_hits + 1 if abs(dh) > self.cfg.heading_deg else 0
        if self._heading_hits >= self.cfg.confirm:
            return (f"the belt's heading is {dh:+.2f} deg off the {self.cfg.reference_s:g} s after the last check (at "
                    f"most {self.cfg.heading_deg:g}): the camera may have turned")
        return None

    def _lateral(self, bottles) -> Optional[str]:
        if self._ref_heading is None or not bottles:
            return None  # across the reference heading: it must be known
        c = self.cfg
        n = np.array([-math.sin(self._ref_heading), math.cos(self._ref_heading)])
        for tid, p in bottles:
            tid = int(tid)
            if tid in self._ref_ids:
                continue
            p = np.asarray(p, float).reshape(-1)
            if not np.all(np.isfinite(p[:2])):
                continue
            e = self._bottles.setdefault(tid, [0.0, 0])
            e[0] += float(p[:2] @ n)
            e[1] += 1
        counted = [e[0] / e[1] for e in self._bottles.values() if e[1] >= c.lateral_min_frames]
        if self._ref_across is None:
            if len(counted) >= c.lateral_reference:
                self._ref_across = float(np.mean(counted))
                self._ref_spread = float(np.std(counted, ddof=1))
                self._ref_ids = set(self._bottles)
                self._bottles = {}
            return None
        while len(self._bottles) > 2 * c.lateral_bottles:  # the oldest first (insertion order)
            del self._bottles[next(iter(self._bottles))]
        if len(counted) < c.lateral_bottles:
            return None
        shift = float(np.mean(counted[-c.lateral_bottles:])) - self._ref_across
        self.last_lateral_mm = 1000 * shift
        limit = self.lateral_limit_mm / 1000.0
        if abs(shift) > limit:
            return (f"the belt's centre line moved {1000 * shift:+.1f} mm across over the last {c.lateral_bottles} bottles "
                    f"(at most {1000 * limit:.1f} mm: {c.lateral_mm:g}, or {c.lateral_sigma:g} standard errors of the "
                    f"bottles' spread across the belt, {1000 * self._ref_spread:.1f} mm): the camera may have tilted")
        return None

    @property
    def lateral_limit_mm(self) -> float:
        """The centre line's alarm threshold now (mm; nan before its reference)."""
        c = self.cfg
        if self._ref_across is None:
            return math.nan
        return 1000 * max(c.lateral_mm / 1000.0, c.lateral_sigma * self._ref_spread
                          * math.sqrt(1.0 / c.lateral_reference + 1.0 / c.lateral_bottles))

    @property
    def reference_ready(self) -> bool:
        return self._ref_heading is not None

    def describe(self) -> str:
        """What the monitor watches now, in words (~status.drift; it changes only with the state,
        not with every frame): a bump while the reference is measured becomes part of it, so a
        caller that wants the heading and the centre line watched waits for "watching ... heading"."""
        if self.alarm is not None:
            return f"alarm: {self.alarm}"
        if not self._straight:
            return "watching the lips' jumps only (the belt curves: no heading or centre line)"
        if self._ref_heading is None:
            return (f"watching the lips' jumps; measuring the belt's heading over {self.cfg.reference_s:g} s of "
                    "settled estimates")
        if not self._lateral_fed:
            return "watching the lips' jumps and the belt's heading (the centre line needs the bottles' track ids)"
        return ("watching the lips' jumps, the belt's heading" +
                (" and its centre line" if self._ref_across is not None else
                 f"; measuring the centre line over {self.cfg.lateral_reference} bottles"))
