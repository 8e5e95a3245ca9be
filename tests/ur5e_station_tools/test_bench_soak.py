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
