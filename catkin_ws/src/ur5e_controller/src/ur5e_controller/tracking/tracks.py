"""Tracks and the tracker interface both trackers implement (ROS-free)."""
from __future__ import annotations

import abc
import bisect
import collections
from typing import Callable, Deque, List, NamedTuple, Optional

import numpy as np


class TrackingError(Exception):
    """Base exception of ur5e_controller.tracking."""


# track status
TENTATIVE, CONFIRMED, COASTING, OUT_OF_VIEW, DELETED = "tentative", "confirmed", "coasting", "out_of_view", "deleted"


class Observation(NamedTuple):
    """One entry of a track's history: stamp (s), position (3,) in the tracker's frame (m),
    measured (True: a detection; False: the tracker's prediction while the bottle was missed)."""

    stamp: float
    position: np.ndarray
    measured: bool


class Track:
    """A tracked bottle. id: int (assigned when the track is confirmed; -1 while tentative);
    history: list of :class:`Observation`, oldest first; velocity: (3,) m/s, the tracker's
    current estimate (NaN if unknown)."""

    def __init__(self, id: int, stamp: float, position, velocity=None):
        self.id = int(id)
        self.uid = -1                   # the tracker's internal key (tentative tracks have no id yet)
        self.history: List[Observation] = [Observation(float(stamp), np.asarray(position, float), True)]
        self._velocity = np.full(3, np.nan) if velocity is None else np.asarray(velocity, float)
        self._velocity_fn: Optional[Callable[["Track"], np.ndarray]] = None
        self.hits = 1
        self.misses = 0                 # consecutive frames missed while in view
        self.status = TENTATIVE
        self.created = float(stamp)
        self.deleted_at: Optional[float] = None
        self._last_measured = 0         # index in history
        self._mt: List[float] = [float(stamp)]                      # measured stamps (fast access)
        self._mp: List[np.ndarray] = [self.history[0].position]     # measured positions

    # -- state
    @property
    def velocity(self) -> np.ndarray:
        """(3,) m/s: the tracker's current velocity estimate of this bottle (NaN if unknown)."""
        if self._velocity_fn is not None:
            return self._velocity_fn(self)
        return self._velocity

    @velocity.setter
    def velocity(self, v) -> None:
        self._velocity = np.asarray(v, float)

    @property
    def confirmed(self) -> bool:
        return self.status in (CONFIRMED, COASTING, OUT_OF_VIEW) or (self.status == DELETED and self.id >= 0)

    @property
    def position(self) -> np.ndarray:
        """(3,) the newest history entry's position (measured or predicted)."""
        return self.history[-1].position

    @property
    def stamp(self) -> float:
        return self.history[-1].stamp

    @property
    def last_measurement(self) -> Observation:
        return self.history[self._last_measured]

    @property
    def last_seen(self) -> float:
        return self.history[self._last_measured].stamp

    @property
    def n_measured(self) -> int:
        return self.hits

    # -- history
    def add(self, stamp: float, position, measured: bool = True) -> None:
        o = Observation(float(stamp), np.asarray(position, float), bool(measured))
        self.history.append(o)
        if measured:
            self._last_measured = len(self.history) - 1
            self.hits += 1
            self._mt.append(o.stamp)
            self._mp.append(o.position)

    def measured_arrays(self, since: float = -np.inf, max_points: int = 0):
        """(stamps (n,), positions (n, 3)) of the measured entries at or after `since`, at most
        the last max_points (0: all), oldest first."""
        i = bisect.bisect_left(self._mt, since) if since > -np.inf else 0
        if max_points:
            i = max(i, len(self._mt) - max_points)
        if i >= len(self._mt):
            return np.zeros(0), np.zeros((0, 3))
        return np.array(self._mt[i:]), np.array(self._mp[i:])

    def hits_since(self, stamp: float) -> int:
        """Detections of this track at or after `stamp`."""
        return len(self._mt) - bisect.bisect_left(self._mt, stamp)

    def position_at(self, stamp: float) -> Optional[np.ndarray]:
        """History position at exactly this stamp, or None."""
        for o in reversed(self.history):
            if o.stamp == stamp:
                return o.position
            if o.stamp < stamp:
                return None
        return None

    def __repr__(self):
        p = self.position
        return (f"Track(id={self.id}, {self.status}, hits={self.hits}, at=({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}), "
                f"t={self.stamp:.3f})")


InView = Optional[Callable[[np.ndarray], np.ndarray]]


class Tracker(abc.ABC):
    """What both trackers offer.

    update(stamp, points, in_view=None) takes the lips reconstructed from one image: stamp (s,
    the image's), points (N, 3) in one fixed frame whose xy plane is the lip plane (m). A frame
    whose stamp is not newer than the last one processed is dropped (counted in
    stats['dropped_out_of_order']); empty frames are fine. in_view, if given, is a callable
    points (M, 3) -> (M,) bool telling which predicted positions the camera sees at this stamp
    (e.g. CameraModel.view_checker): tracks outside the view are kept without counting misses.
    Returns the live tracks (tentative ones included; check Track.confirmed). After each call
    `last_assignment[i]` is the track that input point i went to (None for a dropped point or
    frame, and for a MotionTracker's second detection of one lip: min_separation): e.g. to publish
    the pixel of each track's latest detection.
    """

    def __init__(self, keep_finished: int = 5000):
        self._tracks: List[Track] = []
        self.finished: Deque[Track] = collections.deque(maxlen=keep_finished)
        self.last_stamp: Optional[float] = None
        self.stats = collections.Counter()
        self.last_assignment: List[Optional[Track]] = []
        self._finite = np.zeros(0, bool)

    @abc.abstractmethod
    def update(self, stamp: float, points, in_view: InView = None) -> List[Track]:
        ...

    @property
    def tracks(self) -> List[Track]:
        """Live tracks (tentative included)."""
        return list(self._tracks)

    def confirmed_tracks(self) -> List[Track]:
        return [t for t in self._tracks if t.confirmed]

    def all_tracks(self) -> List[Track]:
        """Finished (kept) and live tracks, for evaluation."""
        return list(self.finished) + list(self._tracks)

    def track(self, track_id: int) -> Optional[Track]:
        for t in self._tracks:
            if t.id == track_id:
                return t
        return None

    # -- helpers shared by the trackers
    def _assigned(self, owners: List[Optional[Track]]) -> None:
        """Record which track each accepted point went to (aligned with the input points)."""
        idx = np.nonzero(self._finite)[0]
        for i, t in zip(idx, owners):
            self.last_assignment[int(i)] = t

    def _accept_frame(self, stamp, points) -> Optional[np.ndarray]:
        """Validated (N, 3) points, or None if the frame is to be dropped."""
        stamp = float(stamp)
        if not np.isfinite(stamp):
            raise ValueError(f"stamp must be finite, got {stamp}")
        P = np.asarray(points, dtype=np.float64)
        if P.size == 0:
            P = np.zeros((0, 3))
        if P.ndim != 2 or P.shape[1] != 3:
            raise ValueError(f"points must have shape (N, 3), got {np.shape(points)}")
        self.last_assignment = [None] * len(P)
        if self.last_stamp is not None and stamp <= self.last_stamp:
            self.stats["dropped_out_of_order"] += 1
            return None
        finite = np.all(np.isfinite(P), axis=1)
        self._finite = finite
        if not np.all(finite):
            self.stats["dropped_nonfinite_points"] += int((~finite).sum())
            P = P[finite]
        self.stats["frames"] += 1
        self.stats["detections"] += len(P)
        return P
