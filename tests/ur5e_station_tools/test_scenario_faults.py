"""The scenario's faults section (ur5e_station_tools.scenario): shape, defaults, errors naming the
key, what the runner sends to the simulator; and the same faults pass the simulator's checks."""
import os

import pytest

from conftest import SRC
from ur5e_pybullet.faults import make_fault
from ur5e_station_tools.scenario import ScenarioError, detector_kills, fault_requests, load, node_kills, validate

FAULTS_YAML = os.path.join(SRC, "ur5e_station_tools", "scenarios", "faults.yaml")


def test_no_faults_by_default():
    s = validate({})
    assert all(v == [] for v in s["faults"].values())
    assert fault_requests(s) == [] and detector_kills(s) == [] and node_kills(s) == []


def test_faults_are_sorted_with_defaults_filled_in():
    s = validate({"faults": {
        "gripper_slow": [{"t": 30, "duration": 10, "factor": 2}],
        "camera_latency": [{"t": 0, "latency": 0.1}],
        "nudge": [{"t": 20, "x": 0.1, "dy": -0.02}, {"t": 5, "x": 0, "dy": 0.02}],
        "kill_detector": [50, 12.5],
    }})
    assert fault_requests(s) == [
        ("camera_latency", 0.0, 0.0, {"latency": 0.1, "jitter": 0.0, "distribution": "uniform"}),
        ("nudge", 5.0, 0.0, {"x": 0.0, "dy": 0.02}),
        ("nudge", 20.0, 0.0, {"x": 0.1, "dy": -0.02}),
        ("gripper_slow", 30.0, 10.0, {"factor": 2.0}),
    ]
    assert detector_kills(s) == [12.5, 50.0]


@pytest.mark.parametrize("faults, fragment", [
    ({"smoke": []}, "unknown key 'faults.smoke'"),
    ({"belt_speed": []}, "unknown key 'faults.belt_speed'"),
    ({"camera_dropout": {"t": 1}}, "'faults.camera_dropout' must be a list"),
    ({"camera_dropout": [[1, 2]]}, "'faults.camera_dropout[0]' must be a mapping"),
    ({"camera_dropout": [{"duration": 2}]}, "'faults.camera_dropout[0]' needs 't'"),
    ({"camera_dropout": [{"t": 1, "length": 2}]}, "unknown key 'faults.camera_dropout[0].length'"),
    ({"camera_dropout": [{"t": -1}]}, "'faults.camera_dropout[0].t' = -1 is out of range"),
    ({"camera_latency": [{"t": 1}]}, "'faults.camera_latency[0]' needs 'latency'"),
    ({"camera_latency": [{"t": 1, "latency": 0.1, "distribution": "pareto"}]}, "uniform or gaussian"),
    ({"gripper_slow": [{"t": 1, "factor": 0.5}]}, "'faults.gripper_slow[0].factor' = 0.5 is out of range"),
    ({"gripper_slow": [{"t": 1, "factor": "x"}]}, "must be a number"),
    ({"lighting": [{"t": 1}]}, "at least one of ambient"),
    ({"lighting": [{"t": 1, "color": [1, 1]}]}, "list of 3 numbers"),
    ({"lighting": [{"t": 1, "direction": [0, 0, 0]}]}, "zero vector"),
    ({"nudge": [{"t": 1, "dy": 0.02}]}, "'faults.nudge[0]' needs 'x'"),
    ({"nudge": [{"t": 1, "x": 0, "dy": 0.5}]}, "out of range"),
    ({"nudge": [{"t": 1, "x": 0, "dy": 0.0}]}, "too small"),
    ({"topple": [{"t": 1}]}, "'faults.topple[0]' needs 'x'"),
    ({"topple": [{"t": 1, "x": 0, "side": 0.5}]}, "must be 1 (to the left of travel) or -1"),
    ({"kill_detector": [[1]]}, "'faults.kill_detector' must be a list of times"),
    ({"kill_detector": [-3]}, ">= 0"),
    ({"kill_movement": [True]}, "'faults.kill_movement' must be a list of times"),
    ({"kill_controller": [float("inf")]}, "'faults.kill_controller': times must be finite"),
])
def test_bad_faults_say_what_is_wrong(faults, fragment):
    with pytest.raises(ScenarioError) as e:
        validate({"faults": faults})
    assert fragment in str(e.value)


def test_a_topple_goes_to_the_simulator_as_it_accepts_it():
    s = validate({"faults": {"topple": [{"t": 30, "x": -0.2}, {"t": 10, "x": -0.1, "side": -1}]}})
    reqs = [r for r in fault_requests(s) if r[0] == "topple"]
    assert reqs == [("topple", 10.0, 0.0, {"x": -0.1, "side": -1}), ("topple", 30.0, 0.0, {"x": -0.2, "side": 1})]
    for kind, t, duration, params in reqs:
        assert make_fault(kind, t, duration, params).params["side"] == params["side"]


def test_the_faults_scenario_has_every_fault_and_the_simulator_accepts_them():
    s = load(FAULTS_YAML)
    assert s["belt"]["speed"] == 0.10 and s["belt"]["speed_changes"], "a belt change belongs to the soak too"
    kinds = {k for k, _, _, _ in fault_requests(s)}
    assert kinds == {"camera_dropout", "camera_latency", "gripper_slow", "lighting", "nudge", "topple"}
    assert detector_kills(s)
    assert {node for _, node, _ in node_kills(s)} == {"/object_detect", "/movement", "/controller"}
    for kind, t, duration, params in fault_requests(s):
        make_fault(kind, t, duration, params)   # what sim/inject_fault checks


def test_node_kills_are_sorted_and_only_the_pick_crashes_wait_for_a_pick():
    s = validate({"faults": {"kill_detector": [50], "kill_movement": [70, 20], "kill_controller": [30]}})
    assert node_kills(s) == [(20.0, "/movement", True), (30.0, "/controller", True), (50.0, "/object_detect", False),
                             (70.0, "/movement", True)]
