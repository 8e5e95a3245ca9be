"""`scripts/bench soak [--minutes M] [--scenario FILE]`: the station in auto mode for M sim-minutes
(default 30) with faults on (scenarios/faults.yaml: a jittery camera link, dropouts, a slow
gripper, a lighting change, nudged and toppled bottles, a belt speed change, the detector, the
movement server and the controller killed (SIGKILL) and respawned, the last two while a pick or
place runs), its schedule repeated for the whole run. Prints:

    crashes              node deaths in the launch log that no scheduled kill explains
    crashes_unrecovered  crashes, plus the kills after which no goal sent placed a bottle within
                         30 sim-s (next_placed_after_kill_s_max: the longest wait)
    deaths_by_node       every death the launch log reports, by node (the kills included)
    detector_kills, node_kills (by node), node_kills_while_busy, node_kills_holding
    rss_growth_pct       total resident memory of the station's processes: the mean of the last
                         5 sampled minutes against the mean of minutes 2 to 7 (after warm-up)
    rss_mb_start, rss_mb_end, rss_growth_pct_by_process (the largest growths, same windows)
    bottles_unaccounted  spawned bottles the simulator lost track of (the report's audit)
    dropped_outside_bin  bottles once held that ended anywhere but the bin
    success_rate         the report's (placed in the bin / attempts), picks_per_min, attempts
    controller_restarts  from the controller's pick log
    controller_stops     times the controller stopped for the operator (a robot stop, an aborted
                         motion); operator_resumes: the runner, as the operator, resumed it
                         (faults.yaml: 30 s after each stop, pick.resume_after_stop)
    pick_log_rows_lost   pick events heard on ~pick_events whose row is not in the pick log (the
                         controller logs before it publishes: acknowledged rows lost);
                         pick_log_rows_skipped: lines the reader could not parse
    toppled              bottles lying on the belt (ground truth), picks sent at them, grasped

The report directory (report.json, pick_log.csv, ...) is kept (`report_dir`).
"""
import argparse
import json
import math
import os
import re
import shutil
import tempfile

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
FAULTS = os.path.join(os.path.dirname(HERE), "catkin_ws", "src", "ur5e_station_tools", "scenarios", "faults.yaml")


KILL_MARGIN_S = 90.0  # no scheduled kill in the last 90 s of a run (60 s busy wait + 30 s to recover)
RECOVERED_S = 30.0  # sim s from a node kill to the next bottle placed, for the kill to count as recovered


def extended(s: dict, duration: float) -> dict:
    """The scenario with its fault and belt schedules repeated every `s['duration']` s up to
    `duration` (a fault that starts at 0 and lasts the whole run stays one)."""
    period = float(s["duration"])
    reps = max(1, math.ceil(duration / period))
    out = dict(s, duration=duration)
    faults = {}
    for kind, entries in (s.get("faults") or {}).items():
        if kind.startswith("kill_"):  # kill_detector, kill_movement, kill_controller: lists of times, none so
            # near the end that the station could not show it recovered (a busy kill waits up to 60 s)
            end = duration - KILL_MARGIN_S if duration > 2 * KILL_MARGIN_S else duration
            faults[kind] = sorted(t + k * period for k in range(reps) for t in entries if t + k * period < end)
            continue
        rep = []
        for e in entries:
            if e.get("t", 0) == 0 and not e.get("duration"):
                rep.append(e)
                continue
            rep += [dict(e, t=e["t"] + k * period) for k in range(reps) if e["t"] + k * period < duration]
        faults[kind] = sorted(rep, key=lambda e: e.get("t", 0))
    out["faults"] = faults
    belt = dict(s["belt"])
    belt["speed_changes"] = [[t + k * period, v] for k in range(reps) for t, v in s["belt"].get("speed_changes", [])
                             if t + k * period < duration]
    out["belt"] = belt
    return out


def _children(root: int):
    """Pids of every process below root (from /proc)."""
    kids = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        kids.setdefault(ppid, []).append(int(d))
    out, todo = [], [root]
    while todo:
        p = todo.pop()
        for c in kids.get(p, []):
            out.append(c)
            todo.append(c)
    return out


def _rss_kb(pid: int):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def _name(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline") as f:
            args = f.read().split("\0")
    except OSError:
        return "?"
    for a in args:
        if a.startswith("__name:="):
            return a.split("=", 1)[1]
    for a in args:  # render workers, roslaunch, the master
        if "ur5e_pybullet.render" in a or "rosmaster" in a or "roslaunch" in a:
            return os.path.basename(a)
    return os.path.basename(args[0]) if args and args[0] else "?"


def main(argv):
    from station_run import run

    ap = argparse.ArgumentParser(prog="scripts/bench soak", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=30.0, help="sim minutes")
    ap.add_argument("--scenario", default=FAULTS)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    out = a.out or tempfile.mkdtemp(prefix="soak_")
    os.makedirs(out, exist_ok=True)
    with open(a.scenario) as f:
        s = yaml.safe_load(f)
    s = extended(s, a.minutes * 60.0)
    path = os.path.join(out, "scenario.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(s, f, sort_keys=False)
    samples = []                     # (sim s, total kB, {name: kB})
    state = {"next": 0.0, "log": None, "deaths": {}}

    def tick(st, t):
        if t < state["next"]:
            return
        state["next"] = t + 30.0
        per = {}
        for pid in _children(st.proc.pid):
            kb = _rss_kb(pid)
            if kb:
                n = _name(pid)
                per[n] = per.get(n, 0) + kb
        samples.append((t, sum(per.values()), per))
        state["log"] = st.log_path
        state["deaths"] = deaths(st.log_path)

    rep = run(path, out, video_seconds=30.0, on_tick=tick)
    # keep what the figures come from: the launch log (deaths) and the memory samples
    if state["log"] and os.path.exists(state["log"]):
        shutil.copy(state["log"], os.path.join(out, "roslaunch.out"))
    with open(os.path.join(out, "rss_samples.json"), "w") as f:
        json.dump([{"t": t, "total_kb": tot, "by_process_kb": per} for t, tot, per in samples], f)
    by_node = state["deaths"]
    cf = crash_figures(by_node, rep.get("node_crashes", []))
    def window(lo, hi):
        w = [x for x in samples if lo <= x[0] < hi]
        return w or samples[:1]

    dur = a.minutes * 60.0
    first, last = window(120.0, 420.0), window(dur - 300.0, dur + 1.0)
    mean = lambda w: sum(x[1] for x in w) / len(w)  # noqa: E731
    growth = 100.0 * (mean(last) - mean(first)) / mean(first) if samples else math.nan
    names = set().union(*(x[2] for x in samples)) if samples else set()
    by_proc = {}
    for n in names:
        f_ = [x[2].get(n, 0) for x in first]
        l_ = [x[2].get(n, 0) for x in last]
        if sum(f_) > 0:
            by_proc[n] = round(100.0 * (sum(l_) / len(l_) - sum(f_) / len(f_)) / (sum(f_) / len(f_)), 2)
    top = dict(sorted(by_proc.items(), key=lambda kv: -abs(kv[1]))[:6])
    return {
        **cf,
        "rss_growth_pct": round(growth, 2),
        "rss_mb_start": round(mean(first) / 1024, 1) if samples else None,
        "rss_mb_end": round(mean(last) / 1024, 1) if samples else None,
        "rss_growth_pct_by_process": top,
        "bottles_unaccounted": rep["bottles_unaccounted"],
        "dropped_outside_bin": rep["dropped_outside_bin"],
        "success_rate": rep["success_rate"],
        "attempts": rep["attempts"],
        "successes": rep["successes"],
        "picks_per_min": rep["picks_per_min"],
        "misses_by_cause": rep["misses_by_cause"],
        "controller_restarts": rep["controller_restarts"],
        "controller_stops": len(rep.get("controller_stops", [])),
        "operator_resumes": rep.get("operator_resumes", 0),
        "pick_log_rows_lost": rep["pick_log_rows_lost"],
        "pick_log_rows_skipped": rep["pick_log_rows_skipped"],
        "pick_log_events_heard": rep["pick_log_events_heard"],
        "toppled": {k: v for k, v in rep["toppled"].items() if k in ("bottles", "grasped", "attempts")},
        "sim_minutes": a.minutes,
        "sim_seconds_run": rep["sim_seconds"],    # less than sim_minutes * 60 when the run ended early
        "aborted": rep["aborted"],                # why it ended early (then scripts/bench saves nothing)
        "real_time_factor": rep["real_time_factor"],
        "report_dir": out,
        "_save_name": "soak",
    }


def crash_figures(by_node: dict, node_crashes: list) -> dict:
    """The crash figures of a run from the deaths roslaunch reported ({node: count}) and the
    scenario's kills as the runner made them (report.json's node_crashes)."""
    made = {}                        # by roslaunch's node name
    for c in node_crashes:
        if c["done"]:
            made[c["node"].strip("/")] = made.get(c["node"].strip("/"), 0) + 1
    crashes = sum(max(0, n - made.get(k, 0)) for k, n in by_node.items())  # no kill explains them
    after = [c["next_placed_after_s"] for c in node_crashes if c["done"]]
    late = sum(1 for a in after if a is None or a > RECOVERED_S)
    return {
        "crashes": int(crashes),
        "crashes_unrecovered": int(crashes) + late,
        "deaths_by_node": by_node,
        "detector_kills": made.get("object_detect", 0),
        "node_kills": made,
        "node_kills_while_busy": sum(1 for c in node_crashes if c["done"] and c["state"] in ("picking", "placing")),
        "node_kills_holding": sum(1 for c in node_crashes if c["done"] and c["holding"]),
        "next_placed_after_kill_s_max": max((a for a in after if a is not None), default=None),
    }


def deaths(log_path: str) -> dict:
    """Node deaths roslaunch reported: {node name: count} ("[name-N] process has died")."""
    out = {}
    ansi = re.compile(r"\x1b\[[0-9;]*m")  # roslaunch colours its messages
    try:
        with open(log_path) as f:
            for line in f:
                m = re.search(r"\[([^\[\]]+?)-\d+\] process has died", ansi.sub("", line))
                if m:
                    out[m.group(1)] = out.get(m.group(1), 0) + 1
    except OSError:
        pass
    return out


if __name__ == "__main__":
    import sys

    sys.path.insert(0, HERE)
    print(json.dumps(main(sys.argv[1:]), indent=2))
