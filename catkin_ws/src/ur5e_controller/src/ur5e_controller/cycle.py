"""The controller's pick cycle as a state machine (ROS-free; the clock is the caller's).

Each turn the ROS adapter (controller_ros.py) tells `PickCycle.decide` what it knows now (a
`Situation`: the gripper's state, whether the arm is at the observation pose, the robot's state,
the mode, an operator's request) and carries out the `Step` it gets: wait, place a bottle that is
held, go back to the observation pose, or pick. It reports how that ended with `done`.

Rules (what a commissioning engineer expects of a cell):
- Nothing moves without an operator's intent (auto mode on, or a pick asked for), with one
  exception: a bottle the gripper is known to hold when the controller starts (a restart in the
  middle of a pick leaves one; the pick was the operator's intent) goes into the bin before
  anything else, in either mode. In
  manual mode with no request the cycle waits and says why (the gripper's state unknown, the arm
  away from the observation pose).
- With an intent, a bottle that may be held (known held, or not known) goes into the bin first,
  then the arm goes to the observation pose, then it picks.
- A robot that stops (protective stop, the program stopped, any goal ending for the robot's
  sake), a failed return to the observation pose or the operator's Stop put the cycle in STOPPED
  and turn auto mode off: nothing moves until the operator resumes (auto on, a pick request).
- A pick timed to a moving bottle waits while the robot runs slower than planned (the pendant's
  speed slider): the movement server would refuse it.
- The calibration's health check (CHECK) runs when one is due (at start, asked for, periodic, or
  the drift monitor's alarm), before any pick and never with a bottle held. The check moves the
  arm to the board: the drift monitor's (a check_due starting "drift") waits for an intent (auto
  mode, a pick request), since in manual mode nothing moves by itself. A failed check stops
  the cycle (the calibration no longer describes the camera: no pick on it); only a passing check
  lets it resume. A recalibration (RECALIBRATE, asked for, or due after a failed check when the
  station recalibrates by itself) is followed by a check.
- While the movement server runs a goal the cycle did not send (the controller restarted in the
  middle of a pick: the server goes on with it), the cycle waits for it to end; then a bottle it
  left in the gripper goes into the bin first, as above.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Optional


class State(str, enum.Enum):
    """The controller's states, mirrored as constants in ur5e_station_msgs/ControllerStatus."""

    STARTING = "starting"  # waiting for the gripper's and the robot's first state
    IDLE = "idle"          # nothing to do, or waiting (the status message says for what)
    PICKING = "picking"    # a pick goal is running
    PLACING = "placing"    # a place goal is running (after a pick, or a bottle found held)
    HOMING = "homing"      # going back to the observation pose
    CHECKING = "checking"  # the calibration's health check is running
    CALIBRATING = "calibrating"  # a recalibration is running
    STOPPED = "stopped"    # the robot stopped, or the operator pressed Stop: waits for the operator


class Step(str, enum.Enum):
    WAIT = "wait"
    PLACE_HELD = "place_held"
    GO_HOME = "go_home"
    PICK = "pick"
    CHECK = "check"
    RECALIBRATE = "recalibrate"


@dataclass
class Situation:
    """What the adapter knows at one turn.

    holding: the gripper's state (None: not known yet); at_home: the arm at the observation pose;
    robot_stopped: why the robot cannot move (None: it can); robot_known: the driver has said
    anything yet; timed_blocked: why a timed pick would miss now (speed scaling), or None;
    auto: auto mode on; request: a track the operator asked for, or None."""

    holding: Optional[bool]
    at_home: bool
    robot_stopped: Optional[str] = None
    robot_known: bool = True
    timed_blocked: Optional[str] = None
    auto: bool = False
    request: Optional[int] = None
    gripper_known: bool = True
    check_due: Optional[str] = None     # why a calibration check is due (None: none)
    recalibrate_due: bool = False
    movement_busy: bool = False         # the movement server runs a goal this cycle did not send


@dataclass
class Decision:
    step: Step
    reason: str = ""
    track: Optional[int] = None


class PickCycle:
    """The state and its transitions; `now` is the caller's clock (sim time) for the records."""

    def __init__(self):
        self.state = State.STARTING
        self.stop_reason = ""
        self.since = 0.0           # clock time of the last state change
        self.stops = 0
        self.started = False       # the first decision with the robot's and gripper's states known is made
        self.calibration_bad = False  # the last check failed: only a passing one lets the cycle resume

    def _set(self, state: State, now: float):
        if state != self.state:
            self.state, self.since = state, now

    # ---------------------------------------------------------------- decisions
    def decide(self, s: Situation, now: float) -> Decision:
        """The next step. Leaves the state as the step begins it (PLACING, HOMING, PICKING,
        CHECKING, CALIBRATING)."""
        drift_waits = bool(s.check_due) and s.check_due.startswith("drift") and not (s.auto or s.request is not None)
        calibration = s.recalibrate_due or (s.check_due and not drift_waits)
        if calibration and s.robot_known and s.gripper_known and not s.robot_stopped and s.holding is False:
            # asked for (or due after a failed check): it runs even while stopped, never with a bottle held
            if s.recalibrate_due:
                self._set(State.CALIBRATING, now)
                return Decision(Step.RECALIBRATE, "recalibrating the camera")
            if self.state != State.STOPPED or self.calibration_bad or s.check_due in ("service", "after recalibration"):
                self._set(State.CHECKING, now)
                return Decision(Step.CHECK, f"checking the calibration ({s.check_due})")
        if self.state == State.STOPPED:
            return Decision(Step.WAIT, self.stop_reason)
        if not s.robot_known or not s.gripper_known:
            self._set(State.STARTING, now)
            return Decision(Step.WAIT, "waiting for the " + ("robot's state (the arm driver)" if not s.robot_known
                                                              else "gripper's state (the movement server)"))
        if s.robot_stopped:
            self.stop(f"robot: {s.robot_stopped}", now)
            return Decision(Step.WAIT, self.stop_reason)
        if s.movement_busy:
            # a goal sent before this controller started (it restarted mid-pick): the movement
            # server finishes it (a bottle it grasps is then placed, below); a go home or a pick now
            # would be refused as busy, and a refused go home stops the cycle
            self._set(State.STARTING, now)
            return Decision(Step.WAIT, "the movement server is finishing a goal sent before this controller "
                                       "started (a restart mid-pick): waiting for it to end")
        intent = s.auto or s.request is not None
        first, self.started = not self.started, True
        if not intent and s.holding is True and first:
            self._set(State.PLACING, now)
            return Decision(Step.PLACE_HELD, "the gripper holds a bottle (a restart during a pick): placing it in the "
                                             "bin before anything else")
        if not intent:
            self._set(State.IDLE, now)
            if s.holding is not False:
                return Decision(Step.WAIT, "the gripper may hold a bottle: it goes to the bin first, as soon as auto "
                                           "mode is on or a pick is asked for")
            if not s.at_home:
                return Decision(Step.WAIT, "the arm is away from the observation pose (the camera's frames are not "
                                           "used there): turn auto on, ask for a pick, or call go_home")
            if drift_waits:
                return Decision(Step.WAIT, "manual mode: the drift monitor asks for a calibration check (the arm moves to "
                                           "the board): turn auto on, ask for a pick, or call check_calibration")
            return Decision(Step.WAIT, "manual mode: choose a bottle (panel, rviz Publish Point, pick_track)")
        if s.holding is not False:
            self._set(State.PLACING, now)
            return Decision(Step.PLACE_HELD, "the gripper may hold a bottle: placing it in the bin first")
        if not s.at_home:
            self._set(State.HOMING, now)
            return Decision(Step.GO_HOME, "back to the observation pose")
        if s.timed_blocked:
            self._set(State.IDLE, now)
            return Decision(Step.WAIT, s.timed_blocked)
        self._set(State.PICKING, now)
        return Decision(Step.PICK, "picking", s.request)

    # ---------------------------------------------------------------- outcomes
    def done(self, step: Step, ok: bool, cause: str, reason: str, now: float):
        """How a step ended. A step that ended for the robot's sake, a failed return home or a
        failed place of a held bottle stop the cycle (nothing moves by itself after them)."""
        if step == Step.CHECK:
            self.calibration_bad = not ok
            if ok:
                self._set(State.IDLE, now)
                self.stop_reason = ""
            else:
                self.stop(f"calibration: {reason}", now)
            return
        if step == Step.RECALIBRATE:
            if ok:
                self._set(State.IDLE, now)   # the check that follows decides whether picking may resume
            else:
                self.stop(f"recalibration failed: {reason}", now)
            return
        if self.state == State.STOPPED:
            return
        if not ok and (cause == "robot" or step in (Step.GO_HOME, Step.PLACE_HELD)):
            what = {Step.GO_HOME: "could not get back to the observation pose",
                    Step.PLACE_HELD: "could not place the bottle held in the gripper"}.get(step, "the pick stopped")
            self.stop(f"{what}: {reason}", now)
            return
        self._set(State.IDLE, now)

    def placing(self, now: float):
        """A pick succeeded: its place runs."""
        self._set(State.PLACING, now)

    def stop(self, reason: str, now: float):
        """STOPPED with a reason (auto mode goes off: the adapter's part)."""
        if self.state != State.STOPPED:
            self.stops += 1
        self._set(State.STOPPED, now)
        self.stop_reason = f"stopped: {reason}. Nothing moves until the operator resumes (auto on, or a pick)"

    def restarted(self):
        """The movement server restarted: the next decision is a first one again (a bottle held
        is placed before anything else, in manual mode too)."""
        self.started = False

    def resume(self, now: float, robot_stopped: Optional[str] = None) -> Optional[str]:
        """The operator resumes (auto on, a pick asked for): None if the cycle may go on, else why
        not (the robot is still stopped)."""
        if robot_stopped:
            return f"robot: {robot_stopped}"
        if self.calibration_bad:
            return ("the last calibration check failed: recalibrate (controller/recalibrate) or check again "
                    "(controller/check_calibration); picking resumes only when a check passes")
        if self.state == State.STOPPED:
            self._set(State.IDLE, now)
            self.stop_reason = ""
        return None
