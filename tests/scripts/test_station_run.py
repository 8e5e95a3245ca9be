"""scripts/station_run.py's watch over a run (issue 25): a station whose launch stopped, or whose
simulator's clock stalled, ends the run early with why, so the report of what was recorded is
still written (the run loop would otherwise raise, or wait on sim time forever)."""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts"))

from station_run import RunWatch  # noqa: E402


def test_a_running_station_whose_clock_advances_goes_on():
    w = RunWatch(stall_s=60.0)
    for k in range(1000):  # 1000 s of wall time, the clock advancing at a real-time factor of 0.1
        assert w.check(True, 0.1 * k, float(k)) is None


def test_a_stopped_launch_ends_the_run_with_when():
    w = RunWatch()
    assert w.check(True, 10.0, 0.0) is None
    why = w.check(False, 12.5, 1.0)
    assert why and "stopped at t = 12.5 s" in why and "died" in why


def test_a_clock_that_stalls_ends_the_run_after_the_wall_deadline_only():
    w = RunWatch(stall_s=60.0)
    assert w.check(True, 30.0, 100.0) is None
    assert w.check(True, 30.0, 159.0) is None, "a pause shorter than the deadline is no stall"
    why = w.check(True, 30.0, 161.0)
    assert why and "stalled at t = 30.0 s" in why and "61 s of wall time" in why
    w = RunWatch(stall_s=60.0)  # a clock that jumps back does not reset the deadline
    assert w.check(True, 30.0, 0.0) is None
    assert w.check(True, 20.0, 30.0) is None
    assert w.check(True, 20.0, 61.0) is not None


CRASH_RUN = """
import json, os, sys
sys.path.insert(0, os.path.join(sys.argv[1], "scripts"))
from station_run import run
from ur5e_pybullet.node_faults import kill_node
killed = []
def tick(_st, t):
    if t >= 8.0 and not killed:
        killed.append(kill_node("/ur5e_sim"))
rep = run(sys.argv[2], sys.argv[3], seconds=120.0, video_seconds=0.0, quiet=True, on_tick=tick)
print(json.dumps({"killed": killed, "aborted": rep["aborted"], "sim_seconds": rep["sim_seconds"]}))
"""


def test_a_simulator_crash_ends_the_run_with_a_report_saying_why(tmp_path):
    """The whole station on short.yaml (in a process of its own: rospy stays out of pytest's);
    the simulator node is SIGKILLed 8 sim-s in (the launch has it required, so everything stops):
    the run returns, and report.json and summary.md say why."""
    import json
    import subprocess

    scenario = os.path.join(ROOT, "catkin_ws", "src", "ur5e_station_tools", "scenarios", "short.yaml")
    p = subprocess.run([sys.executable, "-c", CRASH_RUN, ROOT, scenario, str(tmp_path)], capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, f"the run raised instead of reporting:\n{p.stderr[-3000:]}"
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["killed"] and "SIGKILL" in out["killed"][0], out
    assert out["aborted"] and "the station stopped at t = " in out["aborted"], out["aborted"]
    assert out["sim_seconds"] < 60.0, "the run went on after the simulator died"
    with open(tmp_path / "report.json") as f:
        assert json.load(f)["aborted"] == out["aborted"]
    assert "The run was aborted" in (tmp_path / "summary.md").read_text()
