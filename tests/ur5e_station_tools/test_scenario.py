"""Scenario files: defaults, validation, unknown keys are errors, launch arguments."""
import glob
import os

import numpy as np
import pytest

from conftest import SRC
from ur5e_station_tools.scenario import ScenarioError, load, speed_at, to_launch_args, validate

SCENARIOS = sorted(glob.glob(os.path.join(SRC, "ur5e_station_tools", "scenarios", "*.yaml")))


def test_defaults_are_the_originals_operating_point():
    s = validate({})
    assert s["belt"]["speed"] == 0.10 and s["bottles"]["spacing"] == 0.05 and s["gripper"]["closing_time"] == 0.85
    # the station sets itself up for the belt it sees (issue 24): strategy, prediction and pose auto
    assert s["pick"] == {"mode": "auto", "strategy": "auto", "prediction": "auto", "horizon": 0.0, "home_joints": "auto",
                         "follow_correction": False, "resume_after_stop": None}
    assert s["driver"] == "real" and to_launch_args(s)["driver"] == "real", "the real drivers' contracts by default"


@pytest.mark.parametrize("raw, fragment", [
    ({"driver": "ros2"}, "'driver' must be one of"),
    ({"driver": "legacy", "faults": {"protective_stop": [{"t": 10}]}}, "need 'driver: real'"),
    ({"faults": {"program_stop": [{"t": 10, "duration": 5}]}}, "a stop lasts until the operator resumes"),
    ({"faults": {"speed_slider": [{"t": 10}]}}, "needs 'fraction'"),
    ({"faults": {"speed_slider": [{"t": 10, "fraction": 1.5}]}}, "out of range"),
    ({"pick": {"resume_after_stop": -1}}, "resume_after_stop"),
])
def test_robot_faults_and_the_operator_say_what_is_wrong(raw, fragment):
    with pytest.raises(ScenarioError, match=fragment):
        validate(raw)


def test_robot_faults_become_simulator_faults():
    from ur5e_station_tools.scenario import fault_requests

    s = validate({"faults": {"protective_stop": [{"t": 30}], "speed_slider": [{"t": 5, "duration": 10, "fraction": 0.5}]},
                  "pick": {"resume_after_stop": 8}})
    assert fault_requests(s) == [("speed_slider", 5.0, 10.0, {"fraction": 0.5}), ("protective_stop", 30.0, 0.0, {})]


@pytest.mark.parametrize("path", SCENARIOS)
def test_shipped_scenarios_are_valid(path):
    s = load(path)
    args = to_launch_args(s)
    assert args["belt_speed"] == s["belt"]["speed"] and args["seed"] == s["seed"]


@pytest.mark.parametrize("raw, fragment", [
    ({"belts": {}}, "unknown key 'belts'"),
    ({"belt": {"sped": 0.1}}, "unknown key 'belt.sped'"),
    ({"belt": {"speed": "fast"}}, "'belt.speed' must be a number"),
    ({"belt": {"shape": "zigzag"}}, "belt.shape"),
    ({"duration": -5}, "'duration' = -5 is out of range"),
    ({"camera": {"width": 64.5}}, "'camera.width' must be an integer"),
    ({"pick": {"mode": "telepathy"}}, "pick.mode"),
    ({"belt": {"speed_changes": [[1, 0.2, 3]]}}, "speed_changes"),
    ({"bottles": "many"}, "'bottles' must be a mapping"),
    ([1, 2], "mapping"),
    ({"pick": {"home_joints": [1, 2]}}, "pick.home_joints"),
    ({"pick": {"follow_correction": "yes"}}, "pick.follow_correction"),
    ({"camera": {"renderer": "opengl"}}, "'camera.renderer' must be one of"),
    ({"pick": {"home_joints": "up"}}, "pick.home_joints"),
    ({"pick": {"home_joints": [0, 0, 0, 0, 0, float("nan")]}}, "pick.home_joints"),
])
def test_bad_scenarios_say_what_is_wrong(raw, fragment):
    with pytest.raises(ScenarioError, match=fragment.replace(".", r"\.").replace("(", r"\(")):
        validate(raw)


def test_speed_changes_apply_in_order():
    s = validate({"belt": {"speed": 0.1, "speed_changes": [[50, 0.3], [20, 0.2]]}})
    assert speed_at(s, 10) == 0.1 and speed_at(s, 30) == 0.2 and speed_at(s, 60) == 0.3


def test_a_broken_file_names_itself(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("belt: {speed: [\n")
    with pytest.raises(ScenarioError, match="not valid yaml"):
        load(str(p))
    p.write_text("gripper: {closing: 1}\n")
    with pytest.raises(ScenarioError, match=str(p)):
        load(str(p))


def test_an_observation_pose_goes_to_the_launch_only_when_the_scenario_names_one():
    from ur5e_station_tools.scenario import pick_launch_args

    args = pick_launch_args(validate({"pick": {"strategy": "follow"}}))
    assert args["strategy"] == "follow" and args["picking"] is True and args["home_joints"] == "auto"
    assert args["prediction"] == "auto"
    assert pick_launch_args(validate({"pick": {"home_joints": "default"}}))["home_joints"] == "", "motion.yaml's"
    assert pick_launch_args(validate({"pick": {"home_joints": None}}))["home_joints"] == "auto"
    with pytest.raises(ScenarioError, match="pick.prediction"):
        validate({"pick": {"prediction": "kalman"}})
    args = pick_launch_args(validate({"pick": {"home_joints": [1.5, -1.5, 1, -1.2, -1.3, -1.6]}}))
    from ur5e_motion.observation import parse_home_joints
    np.testing.assert_allclose(parse_home_joints(args["home_joints"]), [1.5, -1.5, 1, -1.2, -1.3, -1.6])


def test_an_arc_radius_is_signed_and_at_least_0_2_m_either_way():
    s = validate({"belt": {"shape": "arc", "radius": -0.6, "length": 2.0}})
    assert s["belt"]["radius"] == -0.6 and to_launch_args(s)["belt_radius"] == -0.6
    for bad in (0.1, -0.1, 0.0, -6.0):
        with pytest.raises(ScenarioError, match="belt.radius"):
            validate({"belt": {"shape": "arc", "radius": bad}})


def test_the_renderer_goes_to_the_launch_and_is_tinyrenderer_by_default():
    assert to_launch_args(validate({}))["renderer"] == "tiny"
    assert to_launch_args(validate({"camera": {"renderer": "egl"}}))["renderer"] == "egl"
