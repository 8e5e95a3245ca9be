"""The Robotiq 2F-85 as ros-industrial's robotiq_2f_gripper_action_server drives it (ROS-free).

Two parts, as on the real cell:

* :class:`Registers2F85`, the gripper itself seen through its registers (Robotiq's
  ``Robotiq2FGripper_robot_output`` / ``_robot_input``: rACT rGTO rPR rSP rFR in, gACT gGTO gSTA
  gOBJ gFLT gPR gPO gCU out) over the simulated fingers (:class:`~ur5e_pybullet.gripper.GripperSim`);
* :class:`ServerLogic`, the action server's translation between GripperCommand goals and
  registers, line for line after ``robotiq_2f_gripper_action_server.cpp`` (ros-industrial/robotiq):
  ``goalToRegisterState``, ``registerStateToResultT`` and ``analysisCB``.

What the real server does, and therefore this one:

* a goal whose position is outside [min_gap, max_gap] or whose max_effort is outside
  [min_effort, max_effort] is *accepted*, a warning is logged, and no command goes to the gripper;
  the goal then ends as the status of the *last command issued* says (``analysisCB`` compares the
  gripper's echo gPR with the stored goal registers, which the refused goal did not change): it
  never ends while no command was issued since start, and it succeeds with the old command's
  result once that one's motion is over;
* in range, ``rPR = uint8((max_gap - position) / dist_per_tick)`` and
  ``rFR = uint8((max_effort - min_effort) / eff_per_tick)``, with dist_per_tick =
  (max_gap - min_gap) / 255 and eff_per_tick = (max_effort - min_effort) / 255; rSP is always 128;
* the result (and feedback) is ``position = gPO * dist_per_tick + min_gap`` -- gPO the *actual*
  position register, 0 open, 255 closed -- so a gripper that reached a commanded ``p`` reports
  ``max_gap + min_gap - p``: the reported position is inverted against the gap (upstream's
  formula, emulated faithfully: a client must not read it as the gap);
  ``effort = gCU * eff_per_tick + min_effort``; ``stalled = gOBJ in (1, 2)``;
  ``reached_goal = gPO == rPR``;
* the goal succeeds at the first status with gGTO set, gOBJ non-zero and gPR equal to the goal's
  rPR; a status with a fault (gFLT) aborts it; any other status is feedback.

The simulated gripper's registers (choices where the hardware's own calibration is not known):
the position register r stands for the gap ``GAP_OPEN - r * GAP_PER_TICK`` (0.4 mm a tick: the
server's launch defaults, -0.017 to 0.085 m over 0 to 255, taken as the gripper's calibration),
clamped to the fingers' real range [0, 0.085] m (r >= 213 closes them fully); the force register
maps onto the 2F-85's 20 to 235 N; the current register gCU is the finger motors' mean force on a
scale of 255 for 235 N. The gripper starts activated (gSTA 3) with no motion requested (gGTO 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

# robotiq_2f_gripper_action_server.launch's defaults
DEFAULT_MIN_GAP = -0.017     # m
DEFAULT_MAX_GAP = 0.085      # m
DEFAULT_MIN_EFFORT = 30.0    # N
DEFAULT_MAX_EFFORT = 100.0   # N
SPEED_REGISTER = 128         # rSP the server always sends ("middle ground speed")
STATUS_RATE = 50.0           # Hz (sim time) of the gripper's status (the RTU node polls Modbus
                             # as fast as it can; ~50 Hz at 115200 baud)

# gOBJ values (Robotiq 2F-85 manual, "Gripper status")
OBJ_MOVING = 0         # fingers moving towards the requested position, no object detected
OBJ_STOPPED_OPENING = 1
OBJ_STOPPED_CLOSING = 2
OBJ_AT_POSITION = 3


@dataclass(frozen=True)
class ServerParams:
    """The action server's ~min_gap, ~max_gap (m), ~min_effort, ~max_effort (N)."""

    min_gap: float = DEFAULT_MIN_GAP
    max_gap: float = DEFAULT_MAX_GAP
    min_effort: float = DEFAULT_MIN_EFFORT
    max_effort: float = DEFAULT_MAX_EFFORT

    def __post_init__(self):
        vals = (self.min_gap, self.max_gap, self.min_effort, self.max_effort)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            raise ValueError(f"gripper server parameters must be finite numbers, got {vals}")
        if not self.max_gap > self.min_gap:
            raise ValueError(f"max_gap ({self.max_gap}) must be greater than min_gap ({self.min_gap})")
        if not self.max_effort > self.min_effort:
            raise ValueError(f"max_effort ({self.max_effort}) must be greater than min_effort ({self.min_effort})")

    @property
    def dist_per_tick(self) -> float:
        return (self.max_gap - self.min_gap) / 255

    @property
    def eff_per_tick(self) -> float:
        return (self.max_effort - self.min_effort) / 255


class GoalOutOfRange(ValueError):
    """The goal is outside the server's range; str() is the warning the real server logs."""


def _uint8(x: float) -> int:
    """C++'s static_cast<uint8_t> of a double in [0, 256): truncation towards zero."""
    return int(x) & 0xFF


def goal_to_registers(position: float, max_effort: float, p: ServerParams) -> Tuple[int, int]:
    """(rPR, rFR) of a GripperCommand, or :class:`GoalOutOfRange` with the real server's warning.

    Non-finite numbers are out of range here (C++ comparisons with NaN are false, so the real
    server would cast NaN to a register: undefined behaviour, which the simulator does not copy)."""
    if not math.isfinite(position) or position > p.max_gap or position < p.min_gap:
        raise GoalOutOfRange("Goal gripper gap size is out of range(%f to %f): %f m" % (p.min_gap, p.max_gap, position))
    if not math.isfinite(max_effort) or max_effort < p.min_effort or max_effort > p.max_effort:
        raise GoalOutOfRange("Goal gripper effort out of range (%f to %f N): %f N"
                             % (p.min_effort, p.max_effort, max_effort))
    return _uint8((p.max_gap - position) / p.dist_per_tick), _uint8((max_effort - p.min_effort) / p.eff_per_tick)


@dataclass
class GripperInput:
    """The gripper's status registers (Robotiq2FGripper_robot_input)."""

    gACT: int = 1
    gGTO: int = 0
    gSTA: int = 3
    gOBJ: int = 0
    gFLT: int = 0
    gPR: int = 0
    gPO: int = 0
    gCU: int = 0


@dataclass
class Result:
    """The fields of GripperCommandResult / GripperCommandFeedback."""

    position: float
    effort: float
    stalled: bool
    reached_goal: bool


def registers_to_result(status: GripperInput, goal_rpr: int, p: ServerParams) -> Result:
    """upstream's registerStateToResultT: note the position is gPO's, 0 open (see module doc)."""
    return Result(position=status.gPO * p.dist_per_tick + p.min_gap,
                  effort=status.gCU * p.eff_per_tick + p.min_effort,
                  stalled=status.gOBJ in (OBJ_STOPPED_OPENING, OBJ_STOPPED_CLOSING),
                  reached_goal=status.gPO == goal_rpr)


class ServerLogic:
    """The action server's state: the goal registers it last sent (goal_reg_state_)."""

    def __init__(self, params: ServerParams):
        self.params = params
        self.goal_rpr = 0      # rPR of the last command sent (0 before any: the activation's)

    def goal(self, position: float, max_effort: float) -> Tuple[Optional[Tuple[int, int]], str]:
        """A new goal (already accepted): ((rPR, rFR) to send, info) or (None, warning)."""
        try:
            rpr, rfr = goal_to_registers(position, max_effort, self.params)
        except GoalOutOfRange as e:
            return None, str(e)
        self.goal_rpr = rpr
        return (rpr, rfr), "Setting goal position register to %d" % rpr

    def status(self, st: GripperInput) -> Tuple[str, Result]:
        """What analysisCB does with a status while a goal is active: ('aborted' | 'succeeded' |
        'feedback', the result/feedback fields)."""
        res = registers_to_result(st, self.goal_rpr, self.params)
        if st.gFLT:
            return "aborted", res
        if st.gGTO and st.gOBJ and st.gPR == self.goal_rpr:
            return "succeeded", res
        return "feedback", res


class Registers2F85:
    """The simulated 2F-85 behind its registers.

    Args:
        gripper: the fingers (:class:`~ur5e_pybullet.gripper.GripperSim`; uses command, status,
            stroke, min_force, max_force).
    """

    GAP_OPEN = DEFAULT_MAX_GAP                                  # m at register 0
    GAP_PER_TICK = (DEFAULT_MAX_GAP - DEFAULT_MIN_GAP) / 255    # m per register tick
    SETTLE_TOL = 0.5 * (DEFAULT_MAX_GAP - DEFAULT_MIN_GAP) / 255  # m: within half a tick is "there"
    SETTLE_TIME = 0.1          # s at rest after which the fingers count as at the position anyway
    CURRENT_FULL_SCALE = 235.0  # N of finger force read as gCU 255

    def __init__(self, gripper):
        self.gripper = gripper
        self.gGTO = 0
        self.gPR = 0
        self.closing = False
        self._rest_since: Optional[float] = None

    # ------------------------------------------------------------ mapping
    def gap_of(self, reg: int) -> float:
        """Gap (m) the fingers go to for a position register (clamped to the real range)."""
        return min(max(self.GAP_OPEN - reg * self.GAP_PER_TICK, 0.0), self.gripper.stroke)

    def register_of(self, gap: float) -> int:
        """Position register (0..255) of a gap (m)."""
        return int(min(max(round((self.GAP_OPEN - gap) / self.GAP_PER_TICK), 0), 255))

    def force_of(self, rfr: int) -> float:
        """Grip force (N) of a force register: 0 -> min_force, 255 -> max_force."""
        g = self.gripper
        return g.min_force + (g.max_force - g.min_force) * min(max(rfr, 0), 255) / 255.0

    # ------------------------------------------------------------ registers
    def command(self, rpr: int, rfr: int, rsp: int = SPEED_REGISTER) -> None:
        """rACT=1, rGTO=1 with these registers (the speed is the configured closing time's)."""
        st = self.gripper.status()
        target = self.gap_of(rpr)
        self.closing = target < st.gap
        self.gripper.command(target, self.force_of(rfr))
        self.gGTO, self.gPR = 1, int(rpr)
        self._rest_since = None

    def status(self, t: float) -> GripperInput:
        """The status registers at sim time t (call at the status rate)."""
        st = self.gripper.status()
        obj = OBJ_MOVING
        if self.gGTO and not st.moving:
            if st.stalled:
                obj = OBJ_STOPPED_CLOSING if self.closing else OBJ_STOPPED_OPENING
            else:
                if self._rest_since is None:
                    self._rest_since = t
                if abs(st.gap - st.target) <= self.SETTLE_TOL or t - self._rest_since >= self.SETTLE_TIME:
                    obj = OBJ_AT_POSITION
        cu = int(min(max(round(255.0 * st.effort / self.CURRENT_FULL_SCALE), 0), 255))
        return GripperInput(gACT=1, gGTO=self.gGTO, gSTA=3, gOBJ=obj, gFLT=0, gPR=self.gPR,
                            gPO=self.register_of(st.gap), gCU=cu)
