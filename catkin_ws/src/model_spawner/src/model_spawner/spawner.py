"""When and where to put the next bottle on the belt (ROS-free, seeded).

Bottles enter near path position ``spawn_s`` with a random lateral offset in
[-lateral_jitter, lateral_jitter], a random colour and a random turn about their axis. A new one
is due when the nearest bottle downstream of the entry point is at least the next gap away, and
is then placed exactly that gap behind it (so the spacing does not depend on how often the
spawner looks); gaps are ``spacing`` (the minimum centre-to-centre distance along the path)
plus a random extra in [0, spacing_jitter]. This is the simulator's side: it may look at the
ground truth.
"""
from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass
from typing import Iterable, Optional, Sequence, Tuple, Union

import numpy as np

# named colours for `colors: [...]` lists
NAMED_COLORS = {
    "red": (0.85, 0.12, 0.10, 1.0), "green": (0.10, 0.65, 0.20, 1.0), "blue": (0.10, 0.35, 0.85, 1.0),
    "yellow": (0.95, 0.85, 0.10, 1.0), "orange": (0.95, 0.50, 0.05, 1.0), "white": (0.92, 0.92, 0.92, 1.0),
    "brown": (0.45, 0.25, 0.10, 1.0), "purple": (0.50, 0.15, 0.65, 1.0), "clear": (0.75, 0.85, 0.90, 1.0),
}


@dataclass
class SpawnConfig:
    spacing: float = 0.10
    spacing_jitter: float = 0.0
    lateral_jitter: float = 0.02
    colors: Union[str, Sequence] = "random"
    seed: int = 1
    spawn_s: Optional[float] = None  # default: 0.08 m after the belt's start
    max_bottles: int = 0              # 0: no limit

    def __post_init__(self):
        if not self.spacing > 0:
            raise ValueError(f"spacing must be positive, got {self.spacing}")
        if self.spacing_jitter < 0 or self.lateral_jitter < 0:
            raise ValueError("jitters must not be negative")
        if isinstance(self.colors, str):
            if self.colors != "random" and self.colors not in NAMED_COLORS:
                raise ValueError(f"colors must be 'random', a colour name {sorted(NAMED_COLORS)} or a list")
        else:
            self.colors = [parse_color(c) for c in self.colors]
            if not self.colors:
                raise ValueError("colors list is empty")


def parse_color(c) -> Tuple[float, float, float, float]:
    if isinstance(c, str):
        try:
            return NAMED_COLORS[c]
        except KeyError:
            raise ValueError(f"unknown colour {c!r}; known: {sorted(NAMED_COLORS)}") from None
    v = [float(x) for x in c]
    if len(v) == 3:
        v.append(1.0)
    if len(v) != 4 or not all(0.0 <= x <= 1.0 for x in v):
        raise ValueError(f"a colour is a name or 3-4 numbers in [0, 1], got {c!r}")
    return tuple(v)


class SpawnPlanner:
    """Decides spawns along a belt path (an object with ``point``, ``heading``, ``locate``,
    ``length`` and ``width``, e.g. ur5e_pybullet.belt.BeltPath)."""

    def __init__(self, cfg: SpawnConfig, path):
        self.cfg, self.path = cfg, path
        self.rng = np.random.default_rng(cfg.seed)
        self.spawn_s = -path.length / 2 + 0.08 if cfg.spawn_s is None else float(cfg.spawn_s)
        if abs(self.spawn_s) > path.length / 2:
            raise ValueError(f"spawn position s={self.spawn_s} is off the belt (length {path.length})")
        self.count = 0
        self.next_gap = self._draw_gap()

    def _draw_gap(self) -> float:
        return self.cfg.spacing + (self.rng.uniform(0.0, self.cfg.spacing_jitter) if self.cfg.spacing_jitter > 0 else 0.0)

    def due(self, bottle_positions: Iterable) -> Optional[float]:
        """Path position at which a bottle should enter now, or None, given the world positions
        of the bottles on the belt."""
        if self.cfg.max_bottles and self.count >= self.cfg.max_bottles:
            return None
        nearest = math.inf
        for p in bottle_positions:
            s, _ = self.path.locate(p)
            d = s - self.spawn_s
            if d > -self.cfg.spacing:  # downstream, or close upstream (pushed back)
                nearest = min(nearest, abs(d))
        if nearest < self.next_gap:
            return None
        if math.isinf(nearest):
            return self.spawn_s
        return min(self.spawn_s + (nearest - self.next_gap), self.path.length / 2)

    def make(self, s: Optional[float] = None):
        """(position (3,), quaternion xyzw (4,), rgba (4,)) of the next bottle at path position s
        (default: the entry point); counts it."""
        j = self.cfg.lateral_jitter
        lat = self.rng.uniform(-j, j) if j > 0 else 0.0
        lat = float(np.clip(lat, -self.path.width / 2 + 0.025, self.path.width / 2 - 0.025))
        p = self.path.point(self.spawn_s if s is None else s, lat)
        p[2] += 0.0005
        yaw = self.rng.uniform(-math.pi, math.pi)
        q = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        self.count += 1
        self.next_gap = self._draw_gap()
        return p, q, self._color()

    def _color(self):
        c = self.cfg.colors
        if c == "random":
            h = self.rng.uniform(0, 1)
            s = self.rng.uniform(0.45, 1.0)
            v = self.rng.uniform(0.35, 1.0)
            return (*colorsys.hsv_to_rgb(h, s, v), 1.0)
        if isinstance(c, str):
            return NAMED_COLORS[c]
        return c[int(self.rng.integers(len(c)))]


class TruthGate:
    """Which ground-truth messages a spawn may be planned from (stamps and clock in sim s).

    Truth taken at or before the last spawn would not show that bottle yet: it is skipped. Truth
    older than `max_age` or ahead of the clock by more than a second is not the simulator's
    current picture: skipped too. The last spawn is stamped with the clock when the spawn call
    returned; a clock that read far ahead just then (one /clock message from the future: every
    node's time jumps there until the simulator's next tick) would make every later message look
    older than that spawn, and no bottle would come again. Truth more than `max_age` older than
    the last spawn is therefore taken as a jump of the clock: the spawn's stamp is forgotten."""

    def __init__(self, max_age: float = 5.0):
        if not max_age > 0:
            raise ValueError(f"max_age must be > 0 s, got {max_age}")
        self.max_age = float(max_age)
        self.last_spawn = 0.0
        self.jumps = 0  # spawn stamps forgotten because the clock had jumped

    def spawned(self, now: float) -> None:
        self.last_spawn = float(now)

    def check(self, stamp: float, now: float) -> Tuple[bool, str]:
        """(use it, why not / what happened): use is False with an empty text for truth taken
        before the last spawn (the normal case, not worth a log), False with a reason for truth
        that is not current, True with a note when the last spawn's stamp was dropped."""
        note = ""
        if stamp <= self.last_spawn:
            if self.last_spawn - stamp <= self.max_age:
                return False, ""
            note = (f"the last spawn was stamped {self.last_spawn:.3f} s, {self.last_spawn - stamp:.1f} s after "
                    f"this ground truth: the clock had jumped ahead; spawning on")
            self.last_spawn = 0.0
            self.jumps += 1
        if not now - self.max_age <= stamp <= now + 1.0:
            return False, f"ground truth stamped {stamp:.3f} s with the clock at {now:.3f} s"
        return True, note
