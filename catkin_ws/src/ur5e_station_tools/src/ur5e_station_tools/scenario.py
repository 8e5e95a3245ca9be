"""Scenarios: yaml files that fix a run of the station (ROS-free).

    seed: 1
    duration: 300            # sim seconds
    driver: real             # the simulator's driver profile: real (ur_robot_driver's and Robotiq's
                             # contracts) or legacy (docs/simulation.md, "Driver profiles")
    belt: {speed: 0.10, shape: straight, radius: 0.6, length: 2.0, speed_changes: []}   # [[t, speed], ...]
                                   # radius signed: > 0 turns right (towards the robot), < 0 left
    bottles: {spacing: 0.05, spacing_jitter: 0.0, lateral_jitter: 0.02, colors: random}
    camera: {width: 640, height: 480, rate: 15, mount_tilt_deg: 0, renderer: tiny}
                             # renderer: what draws the frames (station.launch's renderer): tiny or egl
    gripper: {closing_time: 0.85}
    pick: {mode: auto, strategy: auto, prediction: auto, horizon: 0, home_joints: auto,
           follow_correction: false, resume_after_stop: null}
                             # strategy auto: wait or follow from the measured belt speed (or fix it:
                             # wait | follow); prediction auto: the arc predictor when the tracks
                             # curve, else constant velocity (or fix it: constant_velocity | arc |
                             # trajectory_analog | belt_motion); home_joints auto: the observation
                             # pose the controller computes for the measured belt (or fix it:
                             # default, motion.yaml's, or 6 joint positions); follow_correction: a
                             # follow corrected in flight from the wrist camera; resume_after_stop: s
                             # after the controller stopped (a protective stop, the program stopped)
                             # that the runner, as the operator, unlocks, plays and turns auto on
                             # (null: never)
    faults:                  # none by default; t: s after the run starts, as belt.speed_changes
      camera_dropout: []     # [{t, duration}]: no camera frames
      camera_latency: []     # [{t, duration, latency, jitter: 0, distribution: uniform|gaussian}]
      gripper_slow: []       # [{t, duration, factor}]: the full stroke takes factor x closing_time
      lighting: []           # [{t, duration, ambient, diffuse, specular, direction, color}] (any of them)
      nudge: []              # [{t, x, dy, duration: 0.5}]: the bottle nearest world x pushed dy sideways
      topple: []             # [{t, x, side: 1}]: the bottle nearest world x knocked over (side 1: to the
                             # left of travel, -1: to the right)
      kill_detector: []      # [t, ...]: the lip detector crashes (SIGKILL) and respawns
      kill_movement: []      # [t, ...]: the movement server crashes (SIGKILL) and respawns, at the
                             # first moment from t on that a pick or place runs (at t + 60 s anyway)
      kill_controller: []    # [t, ...]: the same for the controller (the main node)
      protective_stop: []    # [{t}] (driver real): the robot protective-stops
      program_stop: []       # [{t}] (driver real): the robot program (External Control) stops
      speed_slider: []       # [{t, duration, fraction}] (driver real): the pendant's speed slider
      camera_bump: []        # [{t, rpy_deg: [r, p, y], xyz_mm: [x, y, z]}]: the camera knocked on its mount
    calibration:             # the calibration's health check (ur5e_calibration health.py)
      check_at_start: false  # check before the first pick
      check_every_s: 0       # sim s between checks in auto mode (0: none)
      check_every_picks: 0   # picks between checks (0: none)
      recalibrate: false     # a failed check recalibrates by itself, checks again and resumes
      drift_monitor: true    # check when the lips, the belt's heading or centre line say the camera moved

Every key is optional (the defaults above) and every unknown key is an error, named with where
it is; values are checked for type and range. `to_launch_args()` gives the arguments of the
station's launch files; `fault_requests()` and `detector_kills()` what scripts/station_run.py
applies during the run (the simulator's sim/inject_fault at the run's start, the kills at their
times). A fault's `duration` 0 means to the end of the run (nudge: the push's length, 0: 0.5 s);
docs/simulation.md ("Faults") says what each does.
"""
from __future__ import annotations

import copy
import math
from typing import Any, Dict, List, Tuple

import yaml

DEFAULTS: Dict[str, Any] = {
    "seed": 1,
    "duration": 300.0,
    "driver": "real",
    "belt": {"speed": 0.10, "shape": "straight", "radius": 0.6, "length": 2.0, "speed_changes": []},
    "bottles": {"spacing": 0.05, "spacing_jitter": 0.0, "lateral_jitter": 0.02, "colors": "random"},
    "camera": {"width": 640, "height": 480, "rate": 15.0, "mount_tilt_deg": 0.0, "renderer": "tiny"},
    "gripper": {"closing_time": 0.85},
    "pick": {"mode": "auto", "strategy": "auto", "prediction": "auto", "horizon": 0.0, "home_joints": "auto",
             "follow_correction": False, "resume_after_stop": None},
    "faults": {"camera_dropout": [], "camera_latency": [], "gripper_slow": [], "lighting": [], "nudge": [],
               "kill_detector": [], "protective_stop": [], "program_stop": [], "speed_slider": [], "camera_bump": [],
               "topple": [], "kill_movement": [], "kill_controller": []},
    "calibration": {"check_at_start": False, "check_every_s": 0.0, "check_every_picks": 0, "recalibrate": False,
                    "drift_monitor": True},
}

# each fault kind's keys besides t and duration: (lo, hi, default; None: required)
FAULT_PARAMS: Dict[str, Dict[str, tuple]] = {
    "camera_dropout": {},
    "camera_latency": {"latency": (0.0, 10.0, None), "jitter": (0.0, 10.0, 0.0)},
    "gripper_slow": {"factor": (1.0, 20.0, None)},
    "lighting": {"ambient": (0.0, 2.0, None), "diffuse": (0.0, 2.0, None), "specular": (0.0, 2.0, None)},
    "nudge": {"x": (-100.0, 100.0, None), "dy": (-0.3, 0.3, None)},
    "protective_stop": {},
    "program_stop": {},
    "speed_slider": {"fraction": (0.0, 1.0, None)},
    "camera_bump": {},
    "topple": {"x": (-100.0, 100.0, None), "side": (-1.0, 1.0, 1.0)},
}
DRIVERS = ("real", "legacy")
RENDERERS = ("tiny", "egl")  # station.launch renderer: TinyRenderer, or OpenGL through PyBullet's eglRenderer
ROBOT_FAULTS = ("protective_stop", "program_stop", "speed_slider")   # the real-driver profile's only

MODES = ("auto", "manual")
# wait: the arm waits at the grasp pose for the bottle (the original's); follow: it matches the
# bottle's velocity and grasps moving with it
STRATEGIES = ("auto", "wait", "follow")
PREDICTIONS = ("auto", "constant_velocity", "arc", "trajectory_analog", "belt_motion")


class ScenarioError(ValueError):
    """A scenario file is not valid; the message names the key."""


def _merge(base: dict, over: dict, where: str) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if k not in base:
            raise ScenarioError(f"unknown key '{where}{k}' (known: {', '.join(sorted(base))})")
        if isinstance(base[k], dict):
            if not isinstance(v, dict):
                raise ScenarioError(f"'{where}{k}' must be a mapping, got {v!r}")
            out[k] = _merge(base[k], v, f"{where}{k}.")
        else:
            out[k] = v
    return out


def _num(s: dict, path: str, lo: float = -math.inf, hi: float = math.inf, integer: bool = False) -> None:
    keys = path.split(".")
    d = s
    for k in keys[:-1]:
        d = d[k]
    v = d[keys[-1]]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and int(v) != v):
        raise ScenarioError(f"'{path}' must be a{'n integer' if integer else ' number'}, got {v!r}")
    if not (lo <= v <= hi) or not math.isfinite(v):
        raise ScenarioError(f"'{path}' = {v} is out of range [{lo}, {hi}]")
    d[keys[-1]] = int(v) if integer else float(v)


def validate(raw: dict) -> dict:
    """The full scenario (defaults filled in), or ScenarioError."""
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ScenarioError("a scenario is a yaml mapping")
    s = _merge(DEFAULTS, raw, "")
    _num(s, "seed", 0, 2 ** 31 - 1, integer=True)
    if s["driver"] not in DRIVERS:
        raise ScenarioError(f"'driver' must be one of {DRIVERS}, got {s['driver']!r}")
    _num(s, "duration", 1.0, 86400.0)
    _num(s, "belt.speed", -1.0, 1.0)
    _num(s, "belt.radius", -5.0, 5.0)
    if abs(s["belt"]["radius"]) < 0.2:
        raise ScenarioError(f"'belt.radius' = {s['belt']['radius']}: an arc's radius is at least 0.2 m either way "
                            "(> 0 turns right, towards the robot; < 0 left, away from it)")
    _num(s, "belt.length", 0.5, 10.0)
    if s["belt"]["shape"] not in ("straight", "arc"):
        raise ScenarioError(f"'belt.shape' must be straight or arc, got {s['belt']['shape']!r}")
    ch = s["belt"]["speed_changes"]
    if not isinstance(ch, list) or not all(isinstance(c, (list, tuple)) and len(c) == 2 for c in ch):
        raise ScenarioError("'belt.speed_changes' must be a list of [t, speed] pairs")
    s["belt"]["speed_changes"] = sorted([[float(t), float(v)] for t, v in ch])
    if any(not (0 <= t and abs(v) <= 1.0) for t, v in s["belt"]["speed_changes"]):
        raise ScenarioError("'belt.speed_changes': times must be >= 0 and speeds within +-1 m/s")
    _num(s, "bottles.spacing", 0.045, 2.0)
    _num(s, "bottles.spacing_jitter", 0.0, 2.0)
    _num(s, "bottles.lateral_jitter", 0.0, 0.1)
    c = s["bottles"]["colors"]
    if not (isinstance(c, str) or isinstance(c, list)):
        raise ScenarioError(f"'bottles.colors' must be 'random', a colour name or a list, got {c!r}")
    _num(s, "camera.width", 64, 4096, integer=True)
    _num(s, "camera.height", 48, 4096, integer=True)
    _num(s, "camera.rate", 1.0, 120.0)
    _num(s, "camera.mount_tilt_deg", -30.0, 30.0)
    if s["camera"]["renderer"] not in RENDERERS:
        raise ScenarioError(f"'camera.renderer' must be one of {RENDERERS}, got {s['camera']['renderer']!r}")
    _num(s, "gripper.closing_time", 0.05, 5.0)
    if s["pick"]["mode"] not in MODES:
        raise ScenarioError(f"'pick.mode' must be one of {MODES}, got {s['pick']['mode']!r}")
    if s["pick"]["strategy"] not in STRATEGIES:
        raise ScenarioError(f"'pick.strategy' must be one of {STRATEGIES}, got {s['pick']['strategy']!r}")
    _num(s, "pick.horizon", 0.0, 30.0)
    if not isinstance(s["pick"]["follow_correction"], bool):
        raise ScenarioError(f"'pick.follow_correction' must be true or false, got {s['pick']['follow_correction']!r}")
    if s["pick"]["prediction"] not in PREDICTIONS:
        raise ScenarioError(f"'pick.prediction' must be one of {PREDICTIONS}, got {s['pick']['prediction']!r}")
    hj = s["pick"]["home_joints"]
    if hj is None:
        s["pick"]["home_joints"] = hj = "auto"
    if hj not in ("auto", "default"):
        if not (isinstance(hj, list) and len(hj) == 6 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in hj)):
            raise ScenarioError(f"'pick.home_joints' must be auto, default or 6 joint positions (rad), got {hj!r}")
        s["pick"]["home_joints"] = [float(v) for v in hj]
    r = s["pick"]["resume_after_stop"]
    if r is not None:
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not (math.isfinite(r) and 0 <= r <= 3600):
            raise ScenarioError(f"'pick.resume_after_stop' must be null or 0-3600 s, got {r!r}")
        s["pick"]["resume_after_stop"] = float(r)
    _faults(s["faults"])
    cal = s["calibration"]
    for k in ("check_at_start", "recalibrate", "drift_monitor"):
        if not isinstance(cal[k], bool):
            raise ScenarioError(f"'calibration.{k}' must be true or false, got {cal[k]!r}")
    _num(s, "calibration.check_every_s", 0.0, 86400.0)
    _num(s, "calibration.check_every_picks", 0, 10000, integer=True)
    if s["driver"] == "legacy" and any(s["faults"][k] for k in ROBOT_FAULTS):
        raise ScenarioError(f"faults {', '.join(k for k in ROBOT_FAULTS if s['faults'][k])} need 'driver: real' "
                            "(the legacy profile has no robot state)")
    for kind in ("protective_stop", "program_stop"):
        if any(e["duration"] for e in s["faults"][kind]):
            raise ScenarioError(f"'faults.{kind}': a stop lasts until the operator resumes (duration must be 0; "
                                "see pick.resume_after_stop)")
    return s


def _fnum(e: dict, key: str, where: str, lo: float, hi: float) -> float:
    v = e[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"'{where}.{key}' must be a number, got {v!r}")
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ScenarioError(f"'{where}.{key}' = {v} is out of range [{lo}, {hi}]")
    return float(v)


_FAULT_OTHER = {"camera_latency": ("distribution",), "lighting": ("direction", "color"),
                "camera_bump": ("rpy_deg", "xyz_mm")}   # not numbers


def _vec3(e: dict, key: str, where: str, lo: float, hi: float) -> List[float]:
    v = e[key]
    if not (isinstance(v, list) and len(v) == 3
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
        raise ScenarioError(f"'{where}.{key}' must be a list of 3 numbers, got {v!r}")
    if not all(lo <= x <= hi for x in v):
        raise ScenarioError(f"'{where}.{key}' components must be within [{lo}, {hi}], got {v}")
    return [float(x) for x in v]


def _fault_entry(kind: str, e: Any, where: str) -> dict:
    """One fault of the faults section, checked, with its defaults filled in."""
    if not isinstance(e, dict):
        raise ScenarioError(f"'{where}' must be a mapping such as {{t: 10, ...}}, got {e!r}")
    known = ("t", "duration") + tuple(FAULT_PARAMS[kind]) + _FAULT_OTHER.get(kind, ())
    unknown = sorted(set(e) - set(known))
    if unknown:
        raise ScenarioError(f"unknown key '{where}.{unknown[0]}' (known: {', '.join(known)})")
    if "t" not in e:
        raise ScenarioError(f"'{where}' needs 't' (s after the run starts)")
    c = {"t": _fnum(e, "t", where, 0.0, 1e7), "duration": _fnum(e, "duration", where, 0.0, 1e7) if "duration" in e else 0.0}
    for k, (lo, hi, default) in FAULT_PARAMS[kind].items():
        if k in e:
            c[k] = _fnum(e, k, where, lo, hi)
        elif default is not None:
            c[k] = default
        elif kind != "lighting":   # lighting: any of its keys
            raise ScenarioError(f"'{where}' needs '{k}'")
    if kind == "camera_latency":
        c["distribution"] = e.get("distribution", "uniform")
        if c["distribution"] not in ("uniform", "gaussian"):
            raise ScenarioError(f"'{where}.distribution' must be uniform or gaussian, got {c['distribution']!r}")
    if kind == "lighting":
        if "direction" in e:
            c["direction"] = _vec3(e, "direction", where, -1e3, 1e3)
            if not any(abs(x) > 1e-6 for x in c["direction"]):
                raise ScenarioError(f"'{where}.direction' must not be the zero vector")
        if "color" in e:
            c["color"] = _vec3(e, "color", where, 0.0, 1.0)
        if len(c) == 2:
            raise ScenarioError(f"'{where}' needs at least one of ambient, diffuse, specular, direction, color")
    if kind == "camera_bump":
        for k, lim in (("rpy_deg", 20.0), ("xyz_mm", 50.0)):
            c[k] = _vec3(e, k, where, -lim, lim) if k in e else [0.0, 0.0, 0.0]
        if max(map(abs, c["rpy_deg"] + c["xyz_mm"])) < 1e-6:
            raise ScenarioError(f"'{where}' needs rpy_deg and/or xyz_mm (how the camera moved)")
        if c["duration"]:
            raise ScenarioError(f"'{where}.duration' must be 0: a knocked camera stays where it went")
    if kind == "topple":
        if c["side"] not in (1.0, -1.0):
            raise ScenarioError(f"'{where}.side' must be 1 (to the left of travel) or -1 (to the right), got {c['side']}")
        c["side"] = int(c["side"])
    if kind == "nudge" and abs(c["dy"]) < 1e-3:
        raise ScenarioError(f"'{where}.dy' = {c['dy']} m is too small to be a push (at least 0.001)")
    return c


def _faults(f: dict) -> None:
    """Check the faults section in place: entries sorted by t, defaults filled in."""
    for key in KILLS:
        kills = f[key]
        if not isinstance(kills, list) or any(isinstance(t, bool) or not isinstance(t, (int, float)) for t in kills):
            raise ScenarioError(f"'faults.{key}' must be a list of times (s), got {kills!r}")
        if any(not (math.isfinite(t) and t >= 0) for t in kills):
            raise ScenarioError(f"'faults.{key}': times must be finite and >= 0")
        f[key] = sorted(float(t) for t in kills)
    for kind in FAULT_PARAMS:
        entries = f[kind]
        if not isinstance(entries, list):
            raise ScenarioError(f"'faults.{kind}' must be a list of {{t: ..., ...}} mappings, got {entries!r}")
        f[kind] = sorted((_fault_entry(kind, e, f"faults.{kind}[{i}]") for i, e in enumerate(entries)),
                         key=lambda c: c["t"])


def load(path: str) -> dict:
    try:
        with open(path) as f:
            raw = yaml.safe_load(f)
    except OSError as e:
        raise ScenarioError(f"cannot read scenario {path}: {e}") from e
    except yaml.YAMLError as e:
        raise ScenarioError(f"{path} is not valid yaml: {e}") from e
    try:
        return validate(raw)
    except ScenarioError as e:
        raise ScenarioError(f"{path}: {e}") from e


def speed_at(s: dict, t: float) -> float:
    """The belt speed the scenario sets at sim time t."""
    v = s["belt"]["speed"]
    for tc, vc in s["belt"]["speed_changes"]:
        if t >= tc:
            v = vc
    return v


def to_launch_args(s: dict) -> Dict[str, Any]:
    """Arguments of ur5e_pybullet/launch/station.launch for this scenario."""
    b, bt, cam = s["belt"], s["bottles"], s["camera"]
    colors = bt["colors"]
    return {
        "seed": s["seed"],
        "driver": s["driver"],
        "belt_speed": b["speed"], "belt_shape": b["shape"], "belt_radius": b["radius"], "belt_length": b["length"],
        "bottle_spacing": bt["spacing"], "spacing_jitter": bt["spacing_jitter"], "lateral_jitter": bt["lateral_jitter"],
        "bottle_colors": colors if isinstance(colors, str) else "[" + ", ".join(map(str, colors)) + "]",
        "camera_width": cam["width"], "camera_height": cam["height"], "camera_rate": cam["rate"],
        "camera_tilt": math.radians(cam["mount_tilt_deg"]), "renderer": cam["renderer"],
        "gripper_closing_time": s["gripper"]["closing_time"],
    }


def pick_launch_args(s: dict) -> Dict[str, Any]:
    """The picking arguments of station.launch (the controller side) for this scenario."""
    cal = s["calibration"]
    args = {"picking": True, "mode": s["pick"]["mode"], "strategy": s["pick"]["strategy"],
            "prediction": s["pick"]["prediction"],
            "horizon": s["pick"]["horizon"], "controller_seed": s["seed"],
            "follow_correction": s["pick"]["follow_correction"],
            "check_at_start": cal["check_at_start"], "check_every_s": cal["check_every_s"],
            "check_every_picks": cal["check_every_picks"], "recalibrate_on_failure": cal["recalibrate"],
            "drift_monitor": cal["drift_monitor"]}
    hj = s["pick"]["home_joints"]
    args["home_joints"] = {"auto": "auto", "default": ""}.get(hj) if isinstance(hj, str) else \
        "[" + ", ".join(repr(v) for v in hj) + "]"
    return args


def dump(s: dict) -> str:
    return yaml.safe_dump(s, sort_keys=False)


def changes(s: dict) -> List[List[float]]:
    return s["belt"]["speed_changes"]


def fault_requests(s: dict) -> List[Tuple[str, float, float, dict]]:
    """The simulator faults of the scenario as (kind, t, duration, params), t in s after the run
    starts, sorted by t: what scripts/station_run.py sends to sim/inject_fault (start = run start
    + t, params as yaml)."""
    out = []
    for kind in FAULT_PARAMS:
        for e in s["faults"][kind]:
            out.append((kind, e["t"], e["duration"], {k: v for k, v in e.items() if k not in ("t", "duration")}))
    return sorted(out, key=lambda r: r[1])


def detector_kills(s: dict) -> List[float]:
    """Times (s after the run starts) at which the runner kills the lip detector."""
    return list(s["faults"]["kill_detector"])


# the node crashes the runner makes: scenario key -> (node, wait for a running pick or place)
KILLS = {"kill_detector": ("/object_detect", False), "kill_movement": ("/movement", True),
         "kill_controller": ("/controller", True)}
BUSY_WAIT_S = 60.0  # a busy kill waits at most this long after its t for a pick or place


def node_kills(s: dict) -> List[Tuple[float, str, bool]]:
    """Every node crash of the scenario as (t, node, busy), sorted by t: the runner kills `node`
    (SIGKILL; roslaunch respawns it) at t s after the run starts, or, when `busy`, at the first
    moment from t on that the controller says a pick or place runs (at t + BUSY_WAIT_S anyway)."""
    return sorted(((t, node, busy) for key, (node, busy) in KILLS.items() for t in s["faults"][key]),
                  key=lambda k: k[0])
