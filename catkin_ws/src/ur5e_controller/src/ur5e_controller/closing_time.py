"""Learning the gripper's closing time from its strokes (ROS-free).

The wait strategy starts the close `closing_time` before the bottle reaches the fingers, so a
gripper that has become slower (wear, a lowered speed setting) or faster makes every pick miss
until the station knows. The movement server measures the full close once at start-up; after that
every stroke the fingers make is a measurement too:

- a pick's close, in the window where the fingers move freely (wider than any lip, below fully
  open). A neighbouring bottle brushing a finger slows it there: the stroke is then not a straight
  line in time, so a close counts on its own only if its samples fit a line (`max_residual`), and
  otherwise only if the next close agrees with it;
- a place's release (opening from the lip to `release_gap`): nothing is near the fingers over the
  bin. The Robotiq 2F-85 moves its fingers at one speed setting in both directions (so does the
  simulator's model), so an opening stroke gives the closing speed too; the release comes before
  the next pick is planned, so a change is known before the next close.

The closing time is the reference time scaled by reference speed / measured speed.
"""
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np


def stroke_speed(t: Sequence[float], gap: Sequence[float], lo: float, hi: float,
                 min_samples: int = 4) -> Optional[Tuple[float, float]]:
    """(speed in m/s of gap, largest residual of the straight-line fit in m) of a stroke's samples
    (stamps `t`, finger gaps `gap`) between gaps `lo` and `hi`, closing or opening; None unless the
    stroke ran through the whole window with at least `min_samples` samples inside it (a close
    that stalled on something wider, or began part-closed, says nothing of the speed)."""
    t, gap = np.asarray(t, float), np.asarray(gap, float)
    if t.shape != gap.shape or t.ndim != 1 or len(t) == 0 or not hi > lo:
        return None
    ok = np.isfinite(t) & np.isfinite(gap)
    t, gap = t[ok], gap[ok]
    if len(t) == 0 or gap.max() < hi or gap.min() > lo:
        return None
    sel = (gap > lo) & (gap < hi)
    if sel.sum() < min_samples or np.ptp(t[sel]) <= 0:
        return None
    slope, icpt = np.polyfit(t[sel], gap[sel], 1)
    v = abs(float(slope))
    if v <= 1e-4:
        return None
    resid = float(np.max(np.abs(gap[sel] - (slope * t[sel] + icpt))))
    return v, resid


@dataclass
class ClosingTimeLearner:
    """Keeps the closing time in step with the strokes the gripper makes.

    closing_time_ref, v_ref: the start-up measurement (full close time, free closing speed).
    min_change: a new estimate within this fraction of the current closing time changes nothing.
    max_residual: m; a stroke whose samples stray further than this from a straight line was
        disturbed (touched something): it counts only when the next stroke agrees (`agree`).
    """
    closing_time_ref: float
    v_ref: float
    min_change: float = 0.035
    max_residual: float = 0.0008
    agree: float = 0.05
    lo_T: float = 0.2
    hi_T: float = 10.0

    def __post_init__(self):
        if not (self.closing_time_ref > 0 and self.v_ref > 0):
            raise ValueError(f"the reference closing time and speed must be positive, got {self.closing_time_ref}, "
                             f"{self.v_ref}")
        self.closing_time = float(self.closing_time_ref)
        self._last: Optional[float] = None  # the previous disturbed stroke's estimate

    def estimate(self, v: float) -> float:
        return float(np.clip(self.closing_time_ref * self.v_ref / v, self.lo_T, self.hi_T))

    def observe(self, speed: Optional[Tuple[float, float]]) -> Optional[str]:
        """One stroke's `stroke_speed` result. Returns a line saying why the closing time changed
        (it is then `self.closing_time`), or None if it did not."""
        if speed is None:
            return None
        v, resid = speed
        T = self.estimate(v)
        clean = resid <= self.max_residual
        last, self._last = self._last, (None if clean else T)
        if abs(T - self.closing_time) <= self.min_change * self.closing_time:
            return None
        if clean:
            why = f"a stroke at {1000 * v:.0f} mm/s ({1000 * self.v_ref:.0f} at start-up)"
        elif last is not None and abs(T - last) <= self.agree * T:
            T = 0.5 * (T + last)
            why = f"two disturbed strokes agreeing at {1000 * v:.0f} mm/s ({1000 * self.v_ref:.0f} at start-up)"
        else:
            return None
        old, self.closing_time = self.closing_time, T
        return f"{why}: closing time now {T:.3f} s (was {old:.3f})"


def full_stroke_time(t: Sequence[float], gap: Sequence[float], open_gap: float, margin: float = 0.008,
                     min_samples: int = 4) -> Optional[float]:
    """The time of a full close from open_gap to 0 (s), from one closing stroke's samples (stamps
    `t`, gaps `gap`, e.g. a gripper driver's 20-50 Hz feedback): open_gap over the speed of a
    straight-line fit to the samples between `margin` and open_gap - margin (the fingers move
    at one speed over the stroke: Robotiq's, and the simulator's). None unless the samples show
    the fingers running through that whole window (a close that began part-closed, or stalled on
    something, says nothing)."""
    s = stroke_speed(t, gap, margin, open_gap - margin, min_samples)
    if s is None:
        return None
    return float(open_gap / s[0])
