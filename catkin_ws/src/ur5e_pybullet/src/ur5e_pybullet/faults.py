"""Faults of the simulated plant and its sensors, scheduled in sim time (ROS-free).

Every fault changes the plant or what a sensor delivers, the way a real fault would; nothing
tells the controller side that it happens (it has to notice from its own inputs). Kinds:

    camera_dropout   no frames (image and camera_info) captured in [start, end) are published
    camera_latency   frames captured in [start, end) are published `latency` s (sim) later than
                     the camera's own latency (camera/latency), plus `jitter` (uniform in
                     [-jitter, jitter] or gaussian with sigma jitter); the stamp stays the capture
                     time, as a driver's does, and frames keep their order
    gripper_slow     the fingers move `factor` times slower (the full stroke takes factor x the
                     configured closing time) in [start, end)
    lighting         the renderer's light (ambient, diffuse, specular, direction, color; the keys
                     given replace the configured ones) for frames captured in [start, end)
    nudge            a bottle on the belt (`id`, or the one nearest world `x` at `start`) is pushed
                     `dy` m sideways (+: to the left of the direction of travel) by a force at its
                     foot over `duration` s (0: 0.5 s), against the belt's friction; never moved
                     by setting its pose. The force is at most 3 x the bottle's weight (a push
                     asked faster falls short), and a push past the belt's edge drops the bottle
                     off the belt: physics decides
    topple           a bottle on the belt (`id`, or the one nearest world `x` at `start`) is knocked
                     over: a force across the belt (`side` +1: to the left of the direction of
                     travel, -1: to the right) near its top, of TOPPLE_G x its weight, until it
                     has tipped TOPPLE_TILT_DEG (or for `duration` s, 0: 0.3 s); gravity and the
                     belt do the rest (it lies on the belt, or falls off it: physics decides)
    belt_speed       the belt ramps to `speed` (m/s) at `start` and, with a duration, back to the
                     speed it had before at the end (what sim/set_belt_speed does, on a schedule)
    camera_bump      the camera is knocked on its mount at `start`: the true optical frame turns by
                     `rpy_deg` (roll, pitch, yaw about its own axes, degrees) and shifts by `xyz_mm`
                     (in its own frame, mm), for good (duration must be 0); the calibration (camera
                     TF, camera_info) is not told: only the images change

Kinds of the `driver:=real` profile only (ur5e_pybullet.ur_driver; refused under `legacy`):

    protective_stop  the robot protective-stops at `start`: the arm stops, the External Control
                     program stops; until ur_hardware_interface/dashboard/unlock_protective_stop,
                     then dashboard/play or resend_robot_program (duration must be 0)
    program_stop     the External Control program stops at `start` (the arm stops); until play
                     or resend_robot_program (duration must be 0)
    speed_slider     the pendant's speed slider goes to `fraction` (0 to 1) at `start` and, with a
                     duration, back to where it was before at the end (sim/set_speed_slider, on a
                     schedule)

`duration` 0 means to the end of the run (nudge: 0.5 s, topple: 0.3 s). Where faults of one kind overlap, the
one that started last decides (dropouts add up; nudges and belt changes are separate events).
The detector kill (kind `kill_detector` in scenarios) is not the simulator's: the scenario
runner kills the node (ur5e_pybullet.node_faults).

:func:`make_fault` validates one fault, :func:`schedule_from_dict` a schedule (the yaml of
`~faults_file`, the same shape as a scenario's `faults:`), and :class:`FaultInjector` applies a
schedule to a :class:`~ur5e_pybullet.simulation.Simulation` at every physics step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Dict, Iterable, List, Optional, Tuple

import numpy as np
import yaml

from .bottles import ON_BELT, tilt
from .camera import Lighting
from .errors import SimError

KINDS = ("camera_dropout", "camera_latency", "gripper_slow", "lighting", "nudge", "belt_speed",
         "protective_stop", "program_stop", "speed_slider", "camera_bump", "topple")
DRIVER_KINDS = ("protective_stop", "program_stop", "speed_slider")   # driver:=real only
RUNNER_KINDS = ("kill_detector",)   # applied by scripts/station_run.py, not by the simulator
NUDGE_DURATION = 0.5                # s, a nudge's push when its duration is 0
TOPPLE_DURATION = 0.3               # s, a topple's push at most, when its duration is 0
MAX_START = 1e7                     # s of sim time
MAX_DURATION = 1e7


class FaultError(SimError, ValueError):
    """A fault request or schedule is not valid; the message says what and how to fix it."""


@dataclass
class Fault:
    """One fault: `kind`, `start` (sim s), `duration` (s, 0: to the end), validated `params`."""

    kind: str
    start: float
    duration: float = 0.0
    params: Dict[str, Any] = field(default_factory=dict)

    @property
    def end(self) -> float:
        """Sim time (s) the fault is over (inf: never); a nudge's push ends here."""
        if self.kind == "nudge":
            return self.start + (self.duration if self.duration > 0 else NUDGE_DURATION)
        if self.kind == "topple":
            return self.start + (self.duration if self.duration > 0 else TOPPLE_DURATION)
        return self.start + self.duration if self.duration > 0 else math.inf

    def active(self, t: float) -> bool:
        return self.start <= t + 1e-9 and t + 1e-9 < self.end

    def describe(self) -> str:
        span = "to the end" if math.isinf(self.end) else f"until t={self.end:.3f} s"
        p = ", ".join(f"{k}={v}" for k, v in self.params.items())
        return f"{self.kind} at t={self.start:.3f} s {span}" + (f" ({p})" if p else "")


# ------------------------------------------------------------------------------ validation
def _number(kind: str, params: dict, key: str, lo: float, hi: float, default=None, integer: bool = False):
    if key not in params:
        if default is None:
            raise FaultError(f"{kind}: parameter '{key}' is required")
        return default
    v = params[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and int(v) != v):
        raise FaultError(f"{kind}: '{key}' must be a{'n integer' if integer else ' number'}, got {v!r}")
    if not math.isfinite(v) or not lo <= v <= hi:
        raise FaultError(f"{kind}: '{key}' = {v} is out of range [{lo}, {hi}]")
    return int(v) if integer else float(v)


def _vector(kind: str, params: dict, key: str, lo: float, hi: float) -> Tuple[float, float, float]:
    v = params[key]
    if (not isinstance(v, (list, tuple)) or len(v) != 3
            or any(isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c) for c in v)):
        raise FaultError(f"{kind}: '{key}' must be a list of 3 finite numbers, got {v!r}")
    if any(not lo <= c <= hi for c in v):
        raise FaultError(f"{kind}: '{key}' components must be within [{lo}, {hi}], got {v}")
    return tuple(float(c) for c in v)


_KEYS = {
    "camera_dropout": (),
    "camera_latency": ("latency", "jitter", "distribution"),
    "gripper_slow": ("factor",),
    "lighting": ("ambient", "diffuse", "specular", "direction", "color"),
    "nudge": ("id", "x", "dy"),
    "topple": ("id", "x", "side"),
    "belt_speed": ("speed",),
    "protective_stop": (),
    "program_stop": (),
    "speed_slider": ("fraction",),
    "camera_bump": ("rpy_deg", "xyz_mm"),
}


def _params(kind: str, params: dict) -> dict:
    unknown = sorted(set(params) - set(_KEYS[kind]))
    if unknown:
        known = ", ".join(_KEYS[kind]) or "none"
        raise FaultError(f"{kind}: unknown parameter(s) {', '.join(map(str, unknown))} (known: {known})")
    if kind in ("camera_dropout", "protective_stop", "program_stop"):
        return {}
    if kind == "speed_slider":
        return {"fraction": _number(kind, params, "fraction", 0.0, 1.0)}
    if kind == "camera_bump":
        if not params:
            raise FaultError("camera_bump: give rpy_deg (degrees) and/or xyz_mm (mm): how the camera moved")
        out = {"rpy_deg": _vector(kind, params, "rpy_deg", -20.0, 20.0) if "rpy_deg" in params else (0.0, 0.0, 0.0),
               "xyz_mm": _vector(kind, params, "xyz_mm", -50.0, 50.0) if "xyz_mm" in params else (0.0, 0.0, 0.0)}
        if max(map(abs, out["rpy_deg"] + out["xyz_mm"])) < 1e-6:
            raise FaultError("camera_bump: a bump of zero moves nothing")
        return out
    if kind == "camera_latency":
        out = {"latency": _number(kind, params, "latency", 0.0, 10.0),
               "jitter": _number(kind, params, "jitter", 0.0, 10.0, default=0.0),
               "distribution": params.get("distribution", "uniform")}
        if out["distribution"] not in ("uniform", "gaussian"):
            raise FaultError(f"camera_latency: 'distribution' must be uniform or gaussian, got {out['distribution']!r}")
        return out
    if kind == "gripper_slow":
        return {"factor": _number(kind, params, "factor", 1.0, 20.0)}
    if kind == "lighting":
        if not params:
            raise FaultError("lighting: give at least one of ambient, diffuse, specular, direction, color")
        out = {}
        for k in ("ambient", "diffuse", "specular"):
            if k in params:
                out[k] = _number(kind, params, k, 0.0, 2.0)
        if "direction" in params:
            out["direction"] = _vector(kind, params, "direction", -1e3, 1e3)
            if max(abs(c) for c in out["direction"]) < 1e-6:
                raise FaultError("lighting: 'direction' must not be the zero vector")
        if "color" in params:
            out["color"] = _vector(kind, params, "color", 0.0, 1.0)
        return out
    if kind == "nudge":
        if ("id" in params) == ("x" in params):
            raise FaultError("nudge: give exactly one of 'id' (a bottle id) or 'x' (world x, m: the bottle "
                             "on the belt nearest it is pushed)")
        out = {"dy": _number(kind, params, "dy", -0.3, 0.3)}
        if abs(out["dy"]) < 1e-3:
            raise FaultError(f"nudge: 'dy' = {out['dy']} m is too small to be a push (at least 1 mm)")
        if "id" in params:
            out["id"] = _number(kind, params, "id", 1, 2 ** 31 - 1, integer=True)
        else:
            out["x"] = _number(kind, params, "x", -100.0, 100.0)
        return out
    if kind == "topple":
        if ("id" in params) == ("x" in params):
            raise FaultError("topple: give exactly one of 'id' (a bottle id) or 'x' (world x, m: the bottle "
                             "on the belt nearest it is knocked over)")
        side = params.get("side", 1)
        if isinstance(side, bool) or side not in (1, -1):
            raise FaultError(f"topple: 'side' must be 1 (to the left of travel) or -1 (to the right), got {side!r}")
        out = {"side": int(side)}
        if "id" in params:
            out["id"] = _number(kind, params, "id", 1, 2 ** 31 - 1, integer=True)
        else:
            out["x"] = _number(kind, params, "x", -100.0, 100.0)
        return out
    # belt_speed
    return {"speed": _number(kind, params, "speed", -2.0, 2.0)}


def make_fault(kind: str, start: float, duration: float = 0.0, params: Optional[dict] = None) -> Fault:
    """A validated :class:`Fault`, or :class:`FaultError` saying what is wrong."""
    if kind in RUNNER_KINDS:
        raise FaultError(f"'{kind}' is not a simulator fault: the scenario runner (scripts/station_run.py) "
                         "kills the node (ur5e_pybullet.node_faults.kill_node)")
    if kind not in KINDS:
        raise FaultError(f"unknown fault kind {kind!r} (known: {', '.join(KINDS)})")
    for name, v, hi in (("start", start, MAX_START), ("duration", duration, MAX_DURATION)):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise FaultError(f"{kind}: '{name}' must be a number, got {v!r}")
        if not math.isfinite(v):
            raise FaultError(f"{kind}: '{name}' must be finite, got {v}")
        if not 0.0 <= v <= hi:
            raise FaultError(f"{kind}: '{name}' = {v} s must be within [0, {hi:g}] s"
                             + (" (0: to the end of the run)" if name == "duration" else ""))
    if kind == "camera_bump" and duration != 0:
        raise FaultError("camera_bump: 'duration' must be 0: a knocked camera stays where it went (recalibrate)")
    if kind in ("protective_stop", "program_stop") and duration != 0:
        raise FaultError(f"{kind}: 'duration' must be 0: it lasts until "
                         + ("unlock_protective_stop and play" if kind == "protective_stop" else "play")
                         + " (ur_hardware_interface/dashboard/...)")
    if params is None:
        params = {}
    if not isinstance(params, dict):
        raise FaultError(f"{kind}: parameters must be a mapping, got {params!r}")
    return Fault(kind, float(start), float(duration), _params(kind, params))


def params_from_yaml(text: str) -> dict:
    """The parameters of a request (a yaml mapping; empty text: none)."""
    if text is None or not text.strip():
        return {}
    try:
        p = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise FaultError(f"params_yaml is not valid yaml: {e}") from e
    if p is None:
        return {}
    if not isinstance(p, dict):
        raise FaultError(f"params_yaml must be a yaml mapping such as '{{factor: 2.0}}', got {p!r}")
    return p


def schedule_from_dict(data: Any, where: str = "faults") -> List[Fault]:
    """Faults of a schedule mapping ``{kind: [{t: s, duration: s, <params>}, ...], ...}``
    (sorted by start). Every key but `t` is optional; unknown keys are errors."""
    if data is None:
        return []
    if not isinstance(data, dict):
        raise FaultError(f"{where}: a fault schedule is a mapping of kind -> list of faults, got {data!r}")
    out: List[Fault] = []
    for kind, entries in data.items():
        if kind in RUNNER_KINDS:
            raise FaultError(f"{where}.{kind}: applied by the scenario runner (scripts/station_run.py), "
                             "not by the simulator; leave it out of the simulator's schedule")
        if kind not in KINDS:
            raise FaultError(f"{where}: unknown fault kind {kind!r} (known: {', '.join(KINDS)})")
        if entries is None:
            continue
        if not isinstance(entries, list):
            raise FaultError(f"{where}.{kind} must be a list of {{t: ..., ...}} mappings, got {entries!r}")
        for i, e in enumerate(entries):
            if not isinstance(e, dict) or "t" not in e:
                raise FaultError(f"{where}.{kind}[{i}] must be a mapping with at least 't' (sim s), got {e!r}")
            p = {k: v for k, v in e.items() if k not in ("t", "duration")}
            try:
                out.append(make_fault(kind, e["t"], e.get("duration", 0.0), p))
            except FaultError as err:
                raise FaultError(f"{where}.{kind}[{i}]: {err}") from err
    return sorted(out, key=lambda f: f.start)


def load_schedule(path: str) -> List[Fault]:
    """Faults of a yaml file (the mapping of :func:`schedule_from_dict`, optionally under a
    top-level `faults:` key)."""
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except OSError as e:
        raise FaultError(f"cannot read the fault schedule {path}: {e}") from e
    except yaml.YAMLError as e:
        raise FaultError(f"{path} is not valid yaml: {e}") from e
    if isinstance(data, dict) and set(data) == {"faults"}:
        data = data["faults"]
    try:
        return schedule_from_dict(data)
    except FaultError as e:
        raise FaultError(f"{path}: {e}") from e


def lighting_with(base: Lighting, params: dict) -> Lighting:
    """`base` with the keys of a lighting fault's params replaced."""
    return replace(base, **params)


def min_jerk(tau: float) -> Tuple[float, float, float]:
    """Minimum-jerk profile from 0 to 1 over tau in [0, 1]: (position, d/dtau, d2/dtau2)."""
    t = min(max(tau, 0.0), 1.0)
    return (10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5, 30 * t ** 2 - 60 * t ** 3 + 30 * t ** 4,
            60 * t - 180 * t ** 2 + 120 * t ** 3)


# ------------------------------------------------------------------------------ applying
@dataclass
class _Push:
    """A nudge in progress: the body, its lateral start and the push's profile."""

    fault: Fault
    bottle: Any = None       # bottles.Bottle, None until resolved
    lat0: float = 0.0
    done: bool = False


class FaultInjector:
    """Applies a fault schedule to a simulation. :meth:`step` runs before every physics step
    (the simulation calls it); the camera asks :meth:`camera_dropped` and :meth:`camera_delay`
    when it captures a frame.

    Args:
        sim: the Simulation (uses its gripper, belt, belt_path, bottles, renderer, cfg).
        faults: an initial schedule.
        seed: seed of the latency jitter.
    """

    TOPPLE_G = 0.7         # a topple's force, times the bottle's weight
    TOPPLE_AT = 0.8        # of the bottle's height above the belt, where it acts
    TOPPLE_TILT_DEG = 30.0  # tipped this far, the push stops (gravity does the rest)
    PUSH_KP = 400.0        # 1/s^2: lateral position gain of the push
    PUSH_KV = 40.0         # 1/s: lateral velocity gain
    PUSH_MAX_G = 3.0       # the push force is at most this many times the bottle's weight
    FOOT = 0.005           # m above the belt where the push acts

    def __init__(self, sim, faults: Iterable[Fault] = (), seed: int = 0):
        self.sim = sim
        self.faults: List[Fault] = []
        self.rng = np.random.default_rng(int(seed) + 104729)
        self.base_closing_time = float(sim.cfg.closing_time)
        self.base_lighting: Lighting = sim.cfg.lighting
        self._factor = 1.0
        self._lighting = self.base_lighting
        self._next_change = math.inf
        self._pushes: List[_Push] = []
        self._belt_events: List[Tuple[float, int, Fault]] = []   # (time, 0 start / 1 end, fault)
        self._belt_before: Dict[int, float] = {}
        self._driver_events: List[Tuple[float, int, Fault]] = []   # (time, 0 start / 1 end, fault)
        self._slider_before: Dict[int, float] = {}
        self._bumps: List[Fault] = []
        self.driver = None   # the ur_driver.URRobot of driver:=real (attach_driver)
        self.log: List[Tuple[float, str]] = []   # (sim t, what happened), for the bridge to log
        for f in faults:
            self.add(f, 0.0)

    def attach_driver(self, driver) -> None:
        """The robot's driver state (ur_driver.URRobot) the driver kinds act on."""
        self.driver = driver

    @property
    def pending(self) -> bool:
        """True while anything is scheduled (step() is a no-op otherwise)."""
        return bool(self.faults)

    def add(self, fault: Fault, now: float) -> Fault:
        """Schedule a validated fault; one starting in the past starts now. Returns it as scheduled."""
        if fault.start < now:
            fault = replace(fault, start=float(now))
        self.faults.append(fault)
        if fault.kind in ("nudge", "topple"):
            self._pushes.append(_Push(fault))
        elif fault.kind == "belt_speed":
            self._belt_events.append((fault.start, 0, fault))
            if not math.isinf(fault.end):
                self._belt_events.append((fault.end, 1, fault))
            self._belt_events.sort(key=lambda e: (e[0], e[1]))
        elif fault.kind == "camera_bump":
            self._bumps.append(fault)
        elif fault.kind in DRIVER_KINDS:
            self._driver_events.append((fault.start, 0, fault))
            if fault.kind == "speed_slider" and not math.isinf(fault.end):
                self._driver_events.append((fault.end, 1, fault))
            self._driver_events.sort(key=lambda e: (e[0], e[1]))
        self._next_change = min(self._next_change, fault.start)
        return fault

    def _last_active(self, kind: str, t: float) -> Optional[Fault]:
        best = None
        for f in self.faults:
            if f.kind == kind and f.active(t) and (best is None or f.start >= best.start):
                best = f
        return best

    # ---------------------------------------------------------------- camera
    def camera_dropped(self, t: float) -> bool:
        """Is a frame captured at sim time t lost?"""
        return any(f.kind == "camera_dropout" and f.active(t) for f in self.faults)

    def camera_delay(self, t: float) -> float:
        """Extra publication delay (s, >= 0) of a frame captured at t."""
        f = self._last_active("camera_latency", t)
        if f is None:
            return 0.0
        lat, jit = f.params["latency"], f.params["jitter"]
        if jit <= 0:
            return lat
        if f.params["distribution"] == "gaussian":
            return max(0.0, lat + float(self.rng.normal(0.0, jit)))
        return max(0.0, lat + float(self.rng.uniform(-jit, jit)))

    # ---------------------------------------------------------------- stepping
    def step(self, t: float, dt: float) -> None:
        """Apply what is due at sim time t (before the physics step from t to t + dt)."""
        if not self.faults:
            return
        if t + 1e-9 >= self._next_change:
            self._update(t)
        while self._belt_events and self._belt_events[0][0] <= t + 1e-9:
            _, what, f = self._belt_events.pop(0)
            belt = self.sim.belt
            if what == 0:
                self._belt_before[id(f)] = belt.setpoint
                belt.set_speed(f.params["speed"])
                self.log.append((t, f"fault {f.kind}: belt to {f.params['speed']:.3f} m/s"))
            else:
                v = self._belt_before.pop(id(f), belt.setpoint)
                belt.set_speed(v)
                self.log.append((t, f"fault {f.kind} over: belt back to {v:.3f} m/s"))
        while self._driver_events and self._driver_events[0][0] <= t + 1e-9:
            self._driver_event(t, *self._driver_events.pop(0)[1:])
        for f in [f for f in self._bumps if f.start <= t + 1e-9]:
            self._bumps.remove(f)
            r, x = f.params["rpy_deg"], f.params["xyz_mm"]
            self.sim.bump_camera([v / 1000.0 for v in x], [math.radians(v) for v in r])
            self.log.append((t, f"fault camera_bump: the camera turned {list(r)} deg and moved {list(x)} mm on its mount"))
        for p in self._pushes:
            if not p.done and p.fault.start <= t + 1e-9:
                self._push(p, t)
        if any(p.done for p in self._pushes):
            self._pushes = [p for p in self._pushes if not p.done]

    def _driver_event(self, t: float, what: int, f: Fault) -> None:
        d = self.driver
        if d is None:
            self.log.append((t, f"fault {f.kind}: needs the driver:=real profile; ignored"))
            return
        if f.kind == "protective_stop":
            self.log.append((t, f"fault protective_stop: {d.protective_stop(t)}"))
        elif f.kind == "program_stop":
            self.log.append((t, f"fault program_stop: {d.program_stop(t)}"))
        elif what == 0:
            self._slider_before[id(f)] = d.slider
            self.log.append((t, f"fault speed_slider: {d.set_speed_slider(f.params['fraction'], t)}"))
        else:
            v = self._slider_before.pop(id(f), d.slider)
            self.log.append((t, f"fault speed_slider over: {d.set_speed_slider(v, t)} again"))

    def _update(self, t: float) -> None:
        """Re-evaluate the state faults (gripper, lighting) at a start or end time."""
        f = self._last_active("gripper_slow", t)
        factor = f.params["factor"] if f is not None else 1.0
        if factor != self._factor:
            self._factor = factor
            self.sim.gripper.set_closing_time(self.base_closing_time * factor)
            self.log.append((t, f"fault gripper_slow: closing time {self.base_closing_time * factor:.3f} s"
                                + ("" if f is not None else " (restored)")))
        f = self._last_active("lighting", t)
        light = lighting_with(self.base_lighting, f.params) if f is not None else self.base_lighting
        if light != self._lighting:
            self._lighting = light
            if self.sim.renderer is not None:
                self.sim.renderer.set_lighting(light)
            self.log.append((t, f"fault lighting: {light}" + ("" if f is not None else " (restored)")))
        for f in self.faults:
            if f.kind in ("camera_dropout", "camera_latency") and f.start <= t + 1e-9 < f.start + self.sim.dt:
                self.log.append((t, f"fault {f.describe()}"))
        self.faults = [f for f in self.faults if f.end > t + 1e-9]   # what is over is dropped
        later = [b for f in self.faults for b in (f.start, f.end) if b > t + 1e-9 and not math.isinf(b)]
        self._next_change = min(later) if later else math.inf

    def _resolve(self, p: _Push, t: float) -> bool:
        sim = self.sim
        params, kind = p.fault.params, p.fault.kind
        if "id" in params:
            b = sim.bottles.bottles.get(params["id"])
            if b is None or b.removed:
                self.log.append((t, f"fault {kind}: no live bottle with id {params['id']}; nothing pushed"))
                return False
        else:
            on_belt = [b for b in sim.bottles.live() if b.state == ON_BELT]
            if not on_belt:
                self.log.append((t, f"fault {kind}: no bottle on the belt; nothing pushed"))
                return False
            b = min(on_belt, key=lambda b: abs(self._com(b)[0] - params["x"]))
        p.bottle = b
        p.lat0 = sim.belt_path.locate(self._com(b))[1]
        if kind == "topple":
            self.log.append((t, f"fault topple: knocking {b.name} (id {b.id}) over to the "
                                f"{'left' if params['side'] > 0 else 'right'} of the belt's travel"))
        else:
            self.log.append((t, f"fault nudge: pushing {b.name} (id {b.id}) {params['dy']:+.3f} m sideways over "
                                f"{p.fault.end - p.fault.start:.2f} s"))
        return True

    def _com(self, b):
        return self.sim.bottles.pb.getBasePositionAndOrientation(b.body, physicsClientId=self.sim.client)[0]

    def _push(self, p: _Push, t: float) -> None:
        """One step of a nudge: a lateral force at the bottle's foot that makes its offset across
        the belt follow a minimum-jerk profile, the belt's sliding friction compensated."""
        sim = self.sim
        pb, cid = sim.bottles.pb, sim.client
        if p.bottle is None and not self._resolve(p, t):
            p.done = True
            return
        b = p.bottle
        T = p.fault.end - p.fault.start
        if t + 1e-9 >= p.fault.end or b.removed or sim.gripper.attached == b.body:
            p.done = True
            return
        if p.fault.kind == "topple":
            self._topple(p, t)
            return
        com = pb.getBasePositionAndOrientation(b.body, physicsClientId=cid)[0]
        vel = pb.getBaseVelocity(b.body, physicsClientId=cid)[0]
        s, lat = sim.belt_path.locate(com)
        tan = sim.belt_path.tangent(s)
        n = (-tan[1], tan[0])                      # horizontal, to the left of travel
        dy = p.fault.params["dy"]
        x, xd, xdd = min_jerk((t - p.fault.start) / T)
        lat_des, v_des, a_des = p.lat0 + dy * x, dy * xd / T, dy * xdd / T ** 2
        v_lat = vel[0] * n[0] + vel[1] * n[1]
        g = 9.81
        friction = sim.belt.mu * g * max(-1.0, min(1.0, v_des / 0.02))
        acc = a_des + friction + self.PUSH_KV * (v_des - v_lat) + self.PUSH_KP * (lat_des - lat)
        f = b.mass * max(-self.PUSH_MAX_G * g, min(self.PUSH_MAX_G * g, acc))
        pb.applyExternalForce(b.body, -1, (f * n[0], f * n[1], 0.0), (com[0], com[1], sim.belt_path.top_z + self.FOOT),
                              pb.WORLD_FRAME, physicsClientId=cid)

    def _topple(self, p: _Push, t: float) -> None:
        """One step of a topple: a force across the belt near the bottle's top until it has tipped
        TOPPLE_TILT_DEG; then gravity and the belt decide where it lies."""
        sim, b = self.sim, p.bottle
        pb, cid = sim.bottles.pb, sim.client
        com, q = pb.getBasePositionAndOrientation(b.body, physicsClientId=cid)
        if math.degrees(tilt(q)) >= self.TOPPLE_TILT_DEG:
            p.done = True
            self.log.append((t, f"fault topple: {b.name} (id {b.id}) tipped {self.TOPPLE_TILT_DEG:g} degrees; "
                                "it falls by itself"))
            return
        lip = pb.multiplyTransforms(com, q, b.lip_offset, (0, 0, 0, 1))[0]
        s, _ = sim.belt_path.locate(com)
        tan = sim.belt_path.tangent(s)
        side = p.fault.params["side"]
        n = (-side * tan[1], side * tan[0])       # horizontal, across the belt
        f = self.TOPPLE_G * b.mass * 9.81
        z = sim.belt_path.top_z + self.TOPPLE_AT * (lip[2] - sim.belt_path.top_z)
        pb.applyExternalForce(b.body, -1, (f * n[0], f * n[1], 0.0), (com[0], com[1], z), pb.WORLD_FRAME,
                              physicsClientId=cid)
