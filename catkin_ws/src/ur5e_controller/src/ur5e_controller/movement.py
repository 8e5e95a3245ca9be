"""The movement action server's core (ROS-free): goal checks, the robot's state as the UR driver
reports it, the waiting pick's close timing, the follow's execution, and the gripper's closing
time as a saved measurement. The ROS adapter (movement_server.py) converts messages, looks up
TF, calls the arm's and the gripper's actions and feeds these with the clock's time.
"""
from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from typing import List, Optional

import yaml

STRATEGIES = ("", "wait", "follow")


class Aborted(Exception):
    """Ends a goal with success=false and this reason; `cause` says which part of the cell."""

    def __init__(self, reason: str, cause: str = ""):
        super().__init__(reason)
        self.cause = cause


class Preempted(Exception):
    """The goal was cancelled or replaced."""


@dataclass
class Goal:
    """The Movement goal's fields (ur5e_station_msgs/Movement), as plain values."""

    frame_id: str = ""
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    pick: bool = False
    max_duration: float = 0.0
    close_gripper_time: float = 0.0
    strategy: str = ""
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    point_time: float = 0.0

    @classmethod
    def of(cls, msg) -> "Goal":
        return cls(**{k: getattr(msg, k) for k in cls.__dataclass_fields__})

    @property
    def follow(self) -> bool:
        return self.pick and self.strategy == "follow"

    @property
    def timed(self) -> bool:
        """Is the goal timed to a moving bottle (a follow, or a wait with a close time)?"""
        return self.follow or (self.pick and self.close_gripper_time != 0.0)


def check_goal(g: Goal, now: float, closing_time: float, max_wait: float) -> Optional[str]:
    """Why a goal cannot be run (its fields alone: no TF, no reach), or None."""
    nums = {"x": g.x, "y": g.y, "z": g.z, "max_duration": g.max_duration}
    if g.pick and g.strategy not in STRATEGIES:
        return f"unknown strategy '{g.strategy}' (wait or follow)"
    if g.pick:
        nums["close_gripper_time"] = g.close_gripper_time
    if g.follow:
        nums.update(vx=g.vx, vy=g.vy, vz=g.vz, point_time=g.point_time)
    bad = [k for k, v in nums.items() if not math.isfinite(v)]
    if bad:
        return f"{', '.join(bad)} not finite"
    if g.follow and math.hypot(g.vx, g.vy) < 1e-3:
        return "follow needs a moving bottle (vx, vy near zero): use strategy wait"
    if g.follow and g.point_time <= 0:
        return "follow needs point_time, the sim time at which the lip is at x, y, z"
    ahead = (g.point_time if g.follow else g.close_gripper_time if g.pick else 0.0) - now
    if ahead > max_wait:
        return (f"{'point_time' if g.follow else 'close_gripper_time'} is {ahead:.6g} s from now; "
                f"at most {max_wait:g} s ahead is accepted")
    if g.max_duration <= 0:
        return f"max_duration must be positive, got {g.max_duration}"
    if not g.frame_id:
        return "frame_id is empty"
    if g.pick and not g.follow and g.close_gripper_time != 0.0 and g.close_gripper_time - closing_time < now:
        return (f"close_gripper_time {g.close_gripper_time:.3f} s is too soon: the gripper needs "
                f"{closing_time:.2f} s to close and it is {now:.3f} s now")
    return None


def wait_close_time(g: Goal, closing_time: float, t0: float, duration: float, overlap: float = 0.0) -> float:
    """The sim time the waiting pick sends its close: close_gripper_time minus the gripper's
    closing time (close_gripper_time 0: on arrival, a bottle standing still). The close may start
    up to `overlap` s before the arm reaches the point (motion.yaml grasp.close_overlap: the
    fingers still closing from open at the descent's end). Aborted where the motion is longer
    than max_duration or arrives more than `overlap` after the close must start."""
    if duration > g.max_duration:
        raise Aborted(f"the motion to the point takes {duration:.3f} s, more than max_duration {g.max_duration:.3f} s",
                      "timing")
    t_close = g.close_gripper_time - closing_time if g.close_gripper_time != 0.0 else t0 + duration
    if t0 + duration > t_close + overlap + 1e-3:
        raise Aborted(f"the arm would reach the point at {t0 + duration:.3f} s, more than {overlap:.2f} s after the "
                      f"gripper has to start closing ({t_close:.3f} s)", "timing")
    return t_close


# ------------------------------------------------------------------------------------- robot state
#: ur_dashboard_msgs/SafetyMode and RobotMode values the station acts on
SAFETY_NORMAL, SAFETY_REDUCED = 1, 2
SAFETY_NAMES = {1: "normal", 2: "reduced", 3: "protective stop", 4: "recovery", 5: "safeguard stop",
                6: "system emergency stop", 7: "robot emergency stop", 8: "violation", 9: "fault",
                10: "validate joint id", 11: "undefined safety mode", 12: "automatic mode safeguard stop",
                13: "three-position enabling stop"}
ROBOT_RUNNING = 7
ROBOT_NAMES = {-1: "no controller", 0: "disconnected", 1: "confirm safety", 2: "booting", 3: "power off",
               4: "power on", 5: "idle", 6: "backdrive", 7: "running", 8: "updating firmware"}


@dataclass
class RobotState:
    """The robot as ur_robot_driver publishes it: robot_program_running, safety_mode, robot_mode,
    speed_scaling_factor. `required`: a robot state must have been heard before anything moves
    (a real cell); otherwise (a driver that publishes none) unheard values count as fine."""

    required: bool = True
    program_running: Optional[bool] = None
    safety_mode: Optional[int] = None
    robot_mode: Optional[int] = None
    speed_scaling: Optional[float] = None
    changed: float = -math.inf   # when program_running or safety_mode last changed (clock time)
    stops: int = 0               # how often the robot stopped (program or safety)

    def update(self, now: float, program_running: Optional[bool] = None, safety_mode: Optional[int] = None,
               robot_mode: Optional[int] = None, speed_scaling: Optional[float] = None) -> Optional[str]:
        """New values; returns why the robot cannot move now if it just stopped, else None."""
        was = self.why_stopped()
        if program_running is not None and program_running != self.program_running:
            self.program_running, self.changed = bool(program_running), now
        if safety_mode is not None and safety_mode != self.safety_mode:
            self.safety_mode, self.changed = int(safety_mode), now
        if robot_mode is not None:
            self.robot_mode = int(robot_mode)
        if speed_scaling is not None and math.isfinite(speed_scaling):
            self.speed_scaling = float(speed_scaling)
        why = self.why_stopped()
        if why and not was:
            self.stops += 1
            return why
        return None

    def why_stopped(self) -> Optional[str]:
        """Why no motion can run now (protective stop, program stopped, ...), or None."""
        if self.safety_mode is not None and self.safety_mode not in (SAFETY_NORMAL, SAFETY_REDUCED):
            return f"the robot is in {SAFETY_NAMES.get(self.safety_mode, f'safety mode {self.safety_mode}')}"
        if self.program_running is False:
            return "the robot program is not running (External Control stopped: press play on the pendant)"
        if self.robot_mode is not None and self.robot_mode != ROBOT_RUNNING:
            return f"the robot is {ROBOT_NAMES.get(self.robot_mode, f'in robot mode {self.robot_mode}')}, not running"
        if self.required and self.program_running is None:
            return "no robot state from the driver yet (robot_program_running)"
        return None

    @property
    def scaling(self) -> float:
        return 1.0 if self.speed_scaling is None else self.speed_scaling

    def why_not_timed(self, tol: float = 1e-3) -> Optional[str]:
        """Why a pick timed to a moving bottle would miss (the scaled controller runs its
        trajectory slower than planned), or None."""
        if self.scaling < 1.0 - tol:
            return (f"the speed scaling is at {100 * self.scaling:.0f} % (the pendant's speed slider, or the robot "
                    "slowing itself): a pick timed to the bottle would arrive late; set it to 100 %")
        return None


# --------------------------------------------------------------------------------- follow execution
@dataclass
class FollowExecution:
    """A follow being executed: when the close is sent and when the TCP reaches the grasp pose,
    for a plan (ur5e_motion.follow's, with t_grasp and t_follow_start in sim time) started at
    `start`; a corrected plan may take over before the descent (take_over)."""

    plan: object
    start: float
    send: float                 # s after t_grasp the close is sent (negative: before)
    sent: bool = False
    reached: bool = False
    reached_time: float = math.nan
    events: List[str] = field(default_factory=list)

    def tick(self, now: float) -> List[str]:
        """What is due at sim time `now`: "close" (send the gripper's close), "reached" (the TCP
        at the grasp pose); each once, in that order when both fall due together."""
        due = []
        if not self.sent and now >= self.plan.t_grasp + self.send:
            self.sent = True
            due.append("close")
        if not self.reached and now >= self.plan.t_grasp:
            self.reached, self.reached_time = True, now
            due.append("reached")
        self.events += due
        return due

    def can_take_over(self, t_switch: float, lead: float = 0.1) -> bool:
        """May a corrected plan take over at t_switch (before the close, and lead s before the
        descent starts)?"""
        return not self.sent and t_switch <= self.plan.t_follow_start - lead

    def take_over(self, plan, start: float):
        if self.sent:
            raise ValueError("the close was sent: the follow can no longer be replaced")
        self.plan, self.start = plan, float(start)


# ---------------------------------------------------------------------------------- closing time
@dataclass
class ClosingTimeRecord:
    """The gripper's closing time as it was measured, saved between runs (a restarted server must
    not move the gripper to learn it again). closing_time: s of a full stroke; free_speed: m/s of
    gap where the fingers move freely (None: not measured); source: parameter, file, measured,
    nominal; when: wall-clock time of the measurement (s since the epoch)."""

    closing_time: float
    free_speed: Optional[float] = None
    source: str = "measured"
    when: float = 0.0

    def __post_init__(self):
        if not (isinstance(self.closing_time, (int, float)) and math.isfinite(self.closing_time)
                and 0.05 <= self.closing_time <= 20.0):
            raise ValueError(f"a gripper closing time must be 0.05-20 s, got {self.closing_time!r}")
        if self.free_speed is not None and not (math.isfinite(self.free_speed) and self.free_speed > 0):
            raise ValueError(f"the gripper's free speed must be positive, got {self.free_speed!r}")

    @classmethod
    def load(cls, path: str) -> "ClosingTimeRecord":
        """The record in a yaml file; ValueError (with the path) when it is missing or wrong."""
        try:
            with open(path) as f:
                d = yaml.safe_load(f)
        except OSError as e:
            raise ValueError(f"no saved closing time at {path}: {e.strerror}") from e
        except yaml.YAMLError as e:
            raise ValueError(f"{path} is not yaml: {e}") from e
        if not isinstance(d, dict) or "closing_time" not in d:
            raise ValueError(f"{path} holds no closing_time")
        try:
            return cls(float(d["closing_time"]), None if d.get("free_speed") is None else float(d["free_speed"]),
                       "file", float(d.get("when", 0.0)))
        except (TypeError, ValueError) as e:
            raise ValueError(f"{path}: {e}") from e

    def save(self, path: str):
        """Written atomically (a temporary file renamed over it)."""
        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=d, prefix=".closing_time.", suffix=".yaml")
        try:
            with os.fdopen(fd, "w") as f:
                yaml.safe_dump({"closing_time": round(float(self.closing_time), 4),
                                "free_speed": None if self.free_speed is None else round(float(self.free_speed), 5),
                                "when": float(self.when or time.time()),
                                "note": "the gripper's measured full-stroke time (movement server)"}, f, sort_keys=False)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
