"""The original's tracker, kept as a faithful baseline (ROS-free).

As the original (its chapter 3.3) describes it: an ``Object`` is an id and a history of
(position, stamp); for every new detection the tracker finds the closest saved object, keeps only
pairs that are each other's closest (mutual nearest neighbours), appends the detection to the
matched object's history, and gives every unmatched detection a new object with a new id.

"With time awareness" is read here as:
  * an object can only be matched by a detection newer than its last entry, and objects not seen
    for ``max_age`` seconds are forgotten;
  * with ``extrapolate`` (default), "closest" is measured to where the object is at the
    detection's stamp, extrapolated from its last two entries (its own velocity); without, to
    its last position.
There is no gate, no motion model shared by the bottles, no confirmation and no coasting: the
limit it is known for (the original's equation 4.3, v_max = FPS x spacing) comes from this.
"""
from __future__ import annotations

from typing import List

import numpy as np

from .tracks import CONFIRMED, DELETED, InView, Track, Tracker


class Object(Track):
    """The original's tracked object: ``id`` and ``history`` (a list of Observation(stamp,
    position, measured); the original's (position, stamp) pairs are ``(o.position, o.stamp)``)."""

    def __init__(self, id: int, stamp: float, position):
        super().__init__(id, stamp, position)
        self.status = CONFIRMED

    @property
    def positions_and_stamps(self):
        """The history as the original kept it: [(position (3,), stamp), ...]."""
        return [(o.position, o.stamp) for o in self.history]


class OriginalTracker(Tracker):
    """Mutual-nearest-neighbour tracker of the original.

    Args:
        max_age: s an object is kept without being seen.
        extrapolate: measure distances to the object's position extrapolated to the detection's
            stamp from its last two entries (see the module docstring).
        max_distance: optional gate (m); None (the original) matches at any distance.
    """

    def __init__(self, max_age: float = 1.0, extrapolate: bool = True, max_distance=None, keep_finished: int = 5000):
        super().__init__(keep_finished)
        self.max_age = float(max_age)
        self.extrapolate = bool(extrapolate)
        self.max_distance = None if max_distance is None else float(max_distance)
        self._next_id = 0

    def _expected(self, o: Object, stamp: float) -> np.ndarray:
        h = o.history
        p = h[-1].position
        if self.extrapolate and len(h) >= 2:
            dt = h[-1].stamp - h[-2].stamp
            if dt > 0:
                return p + (p - h[-2].position) * ((stamp - h[-1].stamp) / dt)
        return p

    def update(self, stamp: float, points, in_view: InView = None) -> List[Track]:
        P = self._accept_frame(stamp, points)
        if P is None:
            return self.tracks
        stamp = float(stamp)
        # forget objects not seen for max_age
        keep = []
        for o in self._tracks:
            if stamp - o.last_seen > self.max_age:
                o.status, o.deleted_at = DELETED, stamp
                self.finished.append(o)
            else:
                keep.append(o)
        self._tracks = keep
        objs = [o for o in self._tracks if o.last_seen < stamp]
        matched_det = np.zeros(len(P), bool)
        owners = [None] * len(P)
        if objs and len(P):
            E = np.array([self._expected(o, stamp) for o in objs])
            D = np.linalg.norm(P[:, None, :2] - E[None, :, :2], axis=2)
            closest_obj = np.argmin(D, axis=1)        # per detection
            closest_det = np.argmin(D, axis=0)        # per object
            for i, j in enumerate(closest_obj):
                if closest_det[j] != i:
                    continue
                if self.max_distance is not None and D[i, j] > self.max_distance:
                    continue
                objs[j].add(stamp, P[i], True)
                matched_det[i] = True
                owners[i] = objs[j]
        for i in np.nonzero(~matched_det)[0]:
            o = Object(self._next_id, stamp, P[i])
            self._tracks.append(o)
            owners[i] = o
            self._next_id += 1
        self._assigned(owners)
        for o in self._tracks:
            h = o.history
            if len(h) >= 2 and h[-1].stamp > h[-2].stamp:
                o.velocity = (h[-1].position - h[-2].position) / (h[-1].stamp - h[-2].stamp)
        self.last_stamp = stamp
        return self.tracks
