"""The UR e-Series controller and ur_robot_driver around the simulated arm (ROS-free).

What `driver:=real` adds to the arm (docs/simulation.md, "Driver profiles"):

* the **speed slider** (the pendant's target speed fraction, in [0, 1]) and the speed scaling the
  driver publishes (``speed_scaling_factor`` = the robot's scaling x the slider, 0 while the
  External Control program does not run); the scaled_pos_joint_traj_controller's time advances at
  dt x that scaling (:class:`~ur5e_pybullet.arm.ArmController` in scaled mode);
* the **program state** (External Control running or not), **robot mode** (always RUNNING: the
  simulated robot is powered and its brakes released) and **safety mode** (NORMAL or
  PROTECTIVE_STOP);
* a **protective stop**: the arm stops within ``stop_time`` (a controlled stop from its state),
  the program stops, and it stays so until ``unlock()`` (refused until ``UNLOCK_DELAY`` s after the
  stop, as PolyScope refuses it); the program then runs again only after ``play()`` or
  ``resend_program()``, ``start_delay`` s later (the External Control program connecting back);
* a **program stop** (the program stops, e.g. the pendant's stop button or a dropped connection):
  the same stop and recovery, without the unlock.

While the program is not running the trajectory controller is stopped: what ur_robot_driver's
controller_stopper does (it stops every controller but the consistent ones when
``robot_program_running`` goes false, and the joint_trajectory_controller's ``stopping()``
cancels the active goal: PREEMPTED with an empty result), and new goals are refused as the
stopped controller refuses them (INVALID_GOAL). With ``goal_outcome="aborted"`` the active goal is
aborted instead, with a reason.

:class:`JointStateResampler` gives the joint states at the driver's 500 Hz on a physics that steps
at another rate: each message at k / rate s of sim time, linearly interpolated between the two
physics states around it (published once the later one exists).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from .arm import ArmController, GoalOutcome

# ur_dashboard_msgs/RobotMode and SafetyMode values
ROBOT_MODE_RUNNING = 7
SAFETY_NORMAL = 1
SAFETY_PROTECTIVE_STOP = 3

UNLOCK_DELAY = 5.0      # s: PolyScope refuses to unlock a protective stop earlier
NOT_RUNNING = "Can't accept new action goals. Controller is not running."   # the JTC's words

# the dashboard server's answers (ur_robot_driver's dashboard_client_ros checks them)
ANSWER_UNLOCK = "Protective stop releasing"
ANSWER_UNLOCK_EARLY = ("Cannot unlock protective stop until 5s after occurrence. Always inspect cause of "
                       "protective stop before unlocking")
ANSWER_PLAY = "Starting program"
ANSWER_PLAY_FAILED = "Failed to execute: play"
ANSWER_RESENT = "Successfully resent robot program"
ANSWER_RESEND_FAILED = "Could not resend robot program"


class DriverError(ValueError):
    """A request the driver refuses (the message says why)."""


@dataclass
class DriverEvent:
    """What changed, for the bridge to publish: t (sim s) and the new values."""

    t: float
    program_running: bool
    safety_mode: int
    robot_mode: int
    message: str


class URRobot:
    """The robot's state machine and its hold on the arm controller.

    Args:
        arm: the ArmController; it is switched to scaled time here.
        stop_time: s, a protective or program stop brings the arm to rest in this time.
        start_delay: s from play()/resend_program() to the program running.
        stop_trajectory_duration: s of the controller's own stop on a cancel (the JTC's
            stop_trajectory_duration; ur5e_controllers.yaml: 0.5), in controller (scaled) time.
        goal_outcome: "preempted" (what the real stack does) or "aborted" for the goal running when
            the program stops.
    """

    def __init__(self, arm: ArmController, stop_time: float = 0.25, start_delay: float = 0.5,
                 stop_trajectory_duration: float = 0.5, goal_outcome: str = "preempted",
                 unlock_delay: float = UNLOCK_DELAY):
        if goal_outcome not in ("preempted", "aborted"):
            raise DriverError(f"goal outcome on a program stop must be 'preempted' or 'aborted', got {goal_outcome!r}")
        for name, v in (("stop_time", stop_time), ("start_delay", start_delay),
                        ("stop_trajectory_duration", stop_trajectory_duration), ("unlock_delay", unlock_delay)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise DriverError(f"{name} must be a finite number >= 0, got {v!r}")
        self.arm = arm
        self.stop_time = max(float(stop_time), 1e-3)
        self.start_delay = float(start_delay)
        self.goal_outcome = goal_outcome
        self.unlock_delay = float(unlock_delay)
        self.slider = 1.0
        self.program_running = True
        self.safety_mode = SAFETY_NORMAL
        self.robot_mode = ROBOT_MODE_RUNNING
        self.stopped_at: Optional[float] = None      # sim t of the protective stop
        self.start_at: Optional[float] = None        # sim t the program will be running
        self.events: List[DriverEvent] = []          # for the bridge to publish
        self.outcomes: List[Tuple[GoalOutcome, bool]] = []   # ended goals: (outcome, canceled?)
        arm.use_scaled_time(stop_trajectory_duration)
        self._apply_scaling()

    # ------------------------------------------------------------ state
    @property
    def speed_scaling(self) -> float:
        """What speed_scaling_factor says: the slider while the program runs, else 0."""
        return self.slider if self.program_running else 0.0

    @property
    def accepts_goals(self) -> bool:
        return self.program_running

    def _apply_scaling(self) -> None:
        # while the program does not run no trajectory of the controller advances; the stop and
        # the hold are the robot's own, in sim time
        self.arm.scaling = self.slider if self.program_running else 1.0

    def _event(self, t: float, message: str) -> None:
        self.events.append(DriverEvent(t, self.program_running, self.safety_mode, self.robot_mode, message))

    # ------------------------------------------------------------ the pendant
    def set_speed_slider(self, fraction: float, t: float) -> str:
        """Set the slider (0..1); DriverError for anything else."""
        if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not math.isfinite(fraction):
            raise DriverError(f"speed slider fraction must be a finite number in [0, 1], got {fraction!r}")
        if not 0.0 <= fraction <= 1.0:
            raise DriverError(f"speed slider fraction {fraction} is outside [0, 1]")
        self.slider = float(fraction)
        self._apply_scaling()
        return f"speed slider at {self.slider:.3f}"

    # ------------------------------------------------------------ stops
    def _stop_program(self, t: float, why: str) -> None:
        out = self.arm.halt(t, self.stop_time, why)
        if out is not None:
            if self.goal_outcome == "preempted":
                self.outcomes.append((GoalOutcome(out.goal_id, 0, "", preempted=True), True))
            else:
                self.outcomes.append((GoalOutcome(out.goal_id, out.code, why), False))
        self.program_running = False
        self.start_at = None
        self._apply_scaling()

    def protective_stop(self, t: float) -> str:
        """A protective stop at sim time t (what a collision or a safety limit causes)."""
        if self.safety_mode == SAFETY_PROTECTIVE_STOP:
            return "already in a protective stop"
        self.safety_mode = SAFETY_PROTECTIVE_STOP
        self.stopped_at = float(t)
        self._stop_program(t, "protective stop: the robot stopped, the External Control program is not running "
                              "(unlock the protective stop, then play)")
        self._event(t, "protective stop")
        return "protective stop"

    def program_stop(self, t: float) -> str:
        """The External Control program stops at sim time t."""
        if not self.program_running and self.start_at is None:
            return "the program was not running"
        self._stop_program(t, "program stopped: the External Control program is not running (play to restart it)")
        self._event(t, "program stopped")
        return "program stopped"

    # ------------------------------------------------------------ dashboard / driver services
    def unlock(self, t: float) -> Tuple[bool, str]:
        """dashboard/unlock_protective_stop."""
        if self.safety_mode == SAFETY_PROTECTIVE_STOP:
            if t - self.stopped_at < self.unlock_delay - 1e-9:
                return False, ANSWER_UNLOCK_EARLY
            self.safety_mode = SAFETY_NORMAL
            self.stopped_at = None
            self._event(t, "protective stop unlocked")
        return True, ANSWER_UNLOCK

    def _start(self, t: float) -> None:
        if self.program_running:
            return
        self.start_at = float(t) + self.start_delay
        if self.start_delay <= 0:
            self.step(t)

    def play(self, t: float) -> Tuple[bool, str]:
        """dashboard/play: refused during a protective stop."""
        if self.safety_mode == SAFETY_PROTECTIVE_STOP:
            return False, ANSWER_PLAY_FAILED
        self._start(t)
        return True, ANSWER_PLAY

    def resend_program(self, t: float) -> Tuple[bool, str]:
        """resend_robot_program: refused during a protective stop."""
        if self.safety_mode == SAFETY_PROTECTIVE_STOP:
            return False, ANSWER_RESEND_FAILED
        self._start(t)
        return True, ANSWER_RESENT

    # ------------------------------------------------------------ stepping
    def step(self, t: float) -> None:
        """Run what is due at sim time t (the program connecting back)."""
        if self.start_at is not None and t + 1e-9 >= self.start_at:
            self.start_at = None
            self.program_running = True
            self.arm.hold(t)        # the controller restarts holding where the arm is
            self._apply_scaling()
            self._event(t, "program running")


class JointStateResampler:
    """Joint states at `rate` Hz of sim time from physics states at another rate.

    :meth:`add` takes each physics state (t, q, qd, effort) and returns the samples due in
    (t_prev, t]: (stamp, q, qd, effort), stamps k / rate, q and qd interpolated linearly, effort
    the later state's."""

    def __init__(self, rate: float):
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"joint state rate must be positive, got {rate}")
        self.rate = float(rate)
        self._prev = None
        self._k = 0        # next sample index

    def add(self, t: float, q: np.ndarray, qd: np.ndarray, effort: np.ndarray):
        k_end = int(math.floor(t * self.rate + 1e-6))     # the last sample index due at t
        if self._prev is None:
            self._k = int(math.ceil(t * self.rate - 1e-6))
            self._prev = (t, q, qd)
            if self._k <= k_end:
                self._k += 1
                return [(t, q, qd, effort)]
            return []
        t0, q0, qd0 = self._prev
        self._prev = (t, q, qd)
        if k_end < self._k:
            return []
        ts = [k / self.rate for k in range(self._k, k_end + 1)]
        self._k = k_end + 1
        if t <= t0:
            return [(ts_i, q, qd, effort) for ts_i in ts]
        a = ((np.array(ts) - t0) / (t - t0))[:, None]       # (m, 1): all samples at once
        Q, QD = q0 + a * (q - q0), qd0 + a * (qd - qd0)
        return [(ts[i], Q[i], QD[i], effort) for i in range(len(ts))]
