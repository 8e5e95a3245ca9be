"""The soak benchmark's helpers: the fault schedule repeated over the run, deaths from the launch log."""
import os
import sys

import yaml

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))
import bench_soak as B  # noqa: E402

from ur5e_station_tools import scenario as scn  # noqa: E402


def test_the_schedule_repeats_every_period_and_stays_a_valid_scenario(tmp_path):
    with open(B.FAULTS) as f:
        s = yaml.safe_load(f)
    e = B.extended(s, 3 * s["duration"] - 10)
    n = len(s["faults"]["nudge"])
    assert len(e["faults"]["nudge"]) == 3 * n
    assert [f["t"] for f in e["faults"]["nudge"]][n] == s["faults"]["nudge"][0]["t"] + s["duration"]
    assert len(e["faults"]["camera_latency"]) == 1, "a whole-run fault stays one"
    assert all(t < e["duration"] for t in e["faults"]["kill_detector"])
    assert len(e["belt"]["speed_changes"]) == 3 * len(s["belt"]["speed_changes"])
    p = tmp_path / "soak.yaml"
    p.write_text(yaml.safe_dump(e))
    assert scn.load(str(p))["duration"] == e["duration"]


def test_deaths_are_read_from_the_launch_log(tmp_path):
    log = tmp_path / "roslaunch.out"
    log.write_text("[object_detect-7] process has died [pid 12, exit code -9, cmd ...]\n"
                   "[object_detect-7] restarting process\n"
                   "[controller-9] process has died [pid 13, exit code 1, cmd ...]\n"
                   "[object_detect-7] process has died [pid 14, exit code -9, cmd ...]\n"
                   "\x1b[31m[object_detect-7] process has died [pid 15, exit code -9, cmd ...]\x1b[0m\n")
    assert B.deaths(str(log)) == {"object_detect": 3, "controller": 1}  # colour codes stripped
    assert B.deaths(str(tmp_path / "missing")) == {}


def test_no_kill_is_scheduled_too_near_the_end_to_show_a_recovery():
    with open(B.FAULTS) as f:
        s = yaml.safe_load(f)
    assert s["faults"]["kill_movement"] and s["faults"]["kill_controller"], "the soak crashes every node"
    e = B.extended(s, 3600.0)
    for key in ("kill_detector", "kill_movement", "kill_controller"):
        assert e["faults"][key], key
        assert max(e["faults"][key]) < 3600.0 - B.KILL_MARGIN_S, key


def _crash(node, state="picking", done=True, after=5.0, holding=False):
    return {"t": 100.0, "node": node, "state": state, "progress": 3, "holding": holding, "done": done,
            "next_placed_after_s": after}


def test_kills_explain_their_deaths_and_a_late_recovery_counts_as_unrecovered():
    crashes = [_crash("/object_detect", state="idle"), _crash("/movement", holding=True), _crash("/controller")]
    f = B.crash_figures({"object_detect": 1, "movement": 1, "controller": 1}, crashes)
    assert f["crashes"] == 0 and f["crashes_unrecovered"] == 0
    assert f["node_kills"] == {"object_detect": 1, "movement": 1, "controller": 1}
    assert f["node_kills_while_busy"] == 2 and f["node_kills_holding"] == 1
    assert f["next_placed_after_kill_s_max"] == 5.0
    # a death no kill explains is a crash; a kill never followed by a placed bottle is unrecovered
    f = B.crash_figures({"movement": 2, "controller": 1}, [_crash("/movement"), _crash("/controller", after=None)])
    assert f["crashes"] == 1 and f["crashes_unrecovered"] == 2
    # a kill that failed explains no death
    f = B.crash_figures({"movement": 1}, [_crash("/movement", done=False)])
    assert f["crashes"] == 1 and f["node_kills"] == {}
    f = B.crash_figures({}, [_crash("/controller", after=B.RECOVERED_S + 1)])
    assert f["crashes_unrecovered"] == 1 and f["next_placed_after_kill_s_max"] == B.RECOVERED_S + 1
