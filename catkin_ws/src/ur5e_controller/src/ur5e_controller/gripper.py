"""The gripper as its driver speaks it (ROS-free): the GripperCommand contract, and what the station
knows of the gripper from that action's feedback and results alone.

ros-industrial's robotiq_2f_gripper_action_server (robotiq_2f_gripper_action_server.cpp), which a
real Robotiq 2F-85 cell runs:
- ``command.position`` is the gap between the pads in m, within [min_gap, max_gap] (its launch
  file: -0.017 .. 0.085; the fingers can push past closed), ``command.max_effort`` within
  [min_effort, max_effort] (30 .. 100 N). A goal outside either is accepted and then never run
  nor finished: the client would wait for ever, so this module never makes one
  (`GripperContract.goal` raises instead).
- The result's and feedback's ``position`` come from the gripper's position register gPO (0 open,
  255 closed): ``gPO * (max_gap - min_gap) / 255 + min_gap``, which is max_gap + min_gap - gap,
  not the gap (``position: register``); a driver that reports the gap itself is ``position: gap``.
  ``stalled`` is true when an object stopped the fingers (gOBJ 1 or 2).
- No finger joints on /joint_states: the gap, whether something is held and the stroke's timing
  all come from here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np

POSITION_MEANINGS = ("register", "gap")


class GripperError(ValueError):
    """A gripper command the driver would not run, or a contract that cannot be right."""


@dataclass(frozen=True)
class GripperContract:
    """How the gripper's driver takes GripperCommand goals and reports positions.

    min_gap, max_gap: m, the command positions it accepts; min_effort, max_effort: N, the
    max_effort it accepts; position: what the result's and feedback's position mean ("register":
    ros-industrial's, max_gap + min_gap - gap; "gap": the gap itself)."""

    min_gap: float = -0.017
    max_gap: float = 0.085
    min_effort: float = 30.0
    max_effort: float = 100.0
    position: str = "register"

    def __post_init__(self):
        nums = (self.min_gap, self.max_gap, self.min_effort, self.max_effort)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in nums):
            raise GripperError(f"the gripper's gap and effort bounds must be finite numbers, got {nums}")
        if not self.max_gap > self.min_gap:
            raise GripperError(f"gripper max_gap {self.max_gap} must be above min_gap {self.min_gap}")
        if not 0 <= self.min_effort <= self.max_effort:
            raise GripperError(f"gripper effort bounds [{self.min_effort}, {self.max_effort}] N: need 0 <= min <= max")
        if self.position not in POSITION_MEANINGS:
            raise GripperError(f"gripper position meaning must be one of {POSITION_MEANINGS}, got {self.position!r}")

    def gap(self, position: float) -> float:
        """The gap between the pads (m) that a result's or feedback's `position` reports."""
        p = float(position)
        return self.max_gap + self.min_gap - p if self.position == "register" else p

    def goal(self, gap: float, effort: float) -> Tuple[float, float]:
        """(command.position, command.max_effort) for a wanted gap and effort; GripperError where
        the driver would take the goal and never run it (outside its bounds)."""
        gap, effort = float(gap), float(effort)
        if not (math.isfinite(gap) and math.isfinite(effort)):
            raise GripperError(f"gripper command not finite: gap {gap}, effort {effort}")
        if not self.min_gap - 1e-9 <= gap <= self.max_gap + 1e-9:
            raise GripperError(f"gripper gap {1000 * gap:.1f} mm outside the driver's "
                               f"[{1000 * self.min_gap:.1f}, {1000 * self.max_gap:.1f}] mm: it would never run it")
        if not self.min_effort - 1e-9 <= effort <= self.max_effort + 1e-9:
            raise GripperError(f"gripper effort {effort:.1f} N outside the driver's [{self.min_effort:.1f}, "
                               f"{self.max_effort:.1f}] N: it would never run it")
        return min(max(gap, self.min_gap), self.max_gap), min(max(effort, self.min_effort), self.max_effort)

    @property
    def gentle_effort(self) -> float:
        """The effort for opening and for a probing close: the smallest the driver takes."""
        return self.min_effort


@dataclass
class GripperState:
    """What is known of the gripper, from its action's feedback and results only (no finger joints).

    gap: m, the last reported (None: nothing heard yet); stalled: the last result's;
    holding: whether something is between the fingers (None: unknown, e.g. after a restart
    before the first stroke). A stroke's (stamp, gap) samples are kept from `begin` to `end`
    for its timing."""

    contract: GripperContract
    hold_min_gap: float = 0.005
    hold_max_gap: float = 0.045
    gap: Optional[float] = None
    stalled: bool = False
    holding: Optional[bool] = None
    stamp: float = -math.inf
    samples: List[Tuple[float, float]] = field(default_factory=list)
    _logging: bool = False
    target: Optional[float] = None  # m, the running stroke's

    def begin(self, target_gap: float, stamp: Optional[float] = None):
        """A stroke towards target_gap starts: its samples are collected from now on."""
        self.target = float(target_gap)
        self.samples = [] if self.gap is None or stamp is None else [(float(stamp), float(self.gap))]
        self._logging = True

    def feedback(self, stamp: float, position: float):
        gap = self.contract.gap(position)
        if not (math.isfinite(stamp) and math.isfinite(gap)):
            return
        self.gap, self.stamp = gap, float(stamp)
        if self._logging:
            self.samples.append((float(stamp), gap))

    def result(self, stamp: float, position: float, stalled: bool) -> bool:
        """The stroke's result; returns whether something is held now: the fingers were stopped
        (stalled) with the pads between hold_min_gap and hold_max_gap (on a lip). A stroke that ran
        to its target, closed on nothing, or ended wider than any lip holds nothing (a driver may
        keep reporting the last close's stall while opening)."""
        self._logging = False
        self.feedback(stamp, position)
        self.stalled = bool(stalled)
        self.holding = bool(self.stalled and self.gap is not None and self.hold_min_gap < self.gap <= self.hold_max_gap)
        return self.holding

    def stroke(self) -> Tuple[np.ndarray, np.ndarray]:
        """(stamps (N,), gaps (N,)) of the last stroke's samples."""
        if not self.samples:
            return np.zeros(0), np.zeros(0)
        a = np.array(self.samples, float)
        return a[:, 0], a[:, 1]

    def may_hold(self) -> bool:
        """Could something be held (held, or not known)? Opening then would drop it."""
        return self.holding is not False
