"""`scripts/bench profile [--scenario FILE] [--warmup S] [--seconds W] [--rate HZ]`: where the two
cores go while the whole station picks (issue 26).

Runs the station on the scenario (default.yaml) as `scripts/bench station` does; after `warmup`
sim seconds it samples, for `seconds` of wall time, every process of the launch (and this
recorder) with py-spy (`record --format raw --nonblocking`, idle threads left out: py-spy's own test, and
stacks whose leaf frame is a wait, IDLE_LEAVES) and reads each
process's CPU time from /proc. A process's samples are sorted into what they were doing by the
frames of their stacks (CATEGORIES, first match from the leaf up); a category's share is its
samples' part of the process's CPU time. Prints:

  cores                         the machine's cores (the shares below are of all of them)
  total_cpu_pct                 the station's processes together, % of all cores
  processes                     {name: % of all cores}, the nodes by their ROS name
  categories_pct                {category: % of all cores}: rendering, physics, image transport
                                and conversion, the detector, tracking, the annotated image, the
                                recorder, other Python, not Python (C++ nodes: not sampled)
  sim_rtf                       the real-time factor during the window
  table                         the same as a Markdown table (docs/experiments)

py-spy is a dev requirement (requirements/dev.txt); it attaches with ptrace (root, or
kernel.yama.ptrace_scope 0).
"""
import argparse
import os
import shutil
import subprocess
import tempfile
import threading
import time

# (category, substrings of a frame "function (file:line)", any of which puts a sample there)
CATEGORIES = [
    ("rendering", ("getCameraImage", "render_process", "renderer.py", "_render", "camera.py")),
    ("physics", ("stepSimulation", "belt.py", "gripper.py", "arm.py", "bottles.py", "simulation.py")),
    ("detector", ("onnxruntime", "detection/backends.py", "detection/detector", "object_detect")),
    ("image transport and conversion", ("cv_bridge", "imgmsg", "serialize", "deserialize", "tcpros", "_buff",
                                        "genpy", "topics.py", "sensor_msgs")),
    ("tracking", ("/tracking/", "perception", "reconstruct")),
    ("annotated image", ("annot", "_draw", "cv2.put", "drawMarker")),
]


# leaf frames of a thread that waits (py-spy --nonblocking cannot always tell, so these are left
# out as idle: rospy's publisher queues wait on a Condition, its receivers block in recv)
IDLE_LEAVES = ("Condition.wait (threading.py", "Event.wait (threading.py", "recv_buff (rospy/impl/tcpros_base.py:106)",
               "select (selectors.py", "SocketIO.readinto (socket.py", "_wait_for_tstate_lock (threading.py",
               "accept (socket.py", "sleep (", "poll (selectors.py", "wait (multiprocessing/connection.py")


def _idle(stack):
    """Is the leaf frame of a py-spy stack a wait (IDLE_LEAVES)?"""
    leaf = stack.rsplit(";", 1)[-1]
    return any(k in leaf for k in IDLE_LEAVES)


def _tree(root_pid):
    """root_pid and its descendants (bench_soak's /proc walk)."""
    from bench_soak import _children

    return [root_pid] + _children(root_pid)


def _cpu_s(pid):
    try:
        f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def _name(pid, recorder):
    if pid == recorder:
        return "recorder (scripts/station_run.py)"
    try:
        args = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
    except OSError:
        return str(pid)
    for a in args:
        if a.startswith(b"__name:="):
            return "/" + a[8:].decode()
    text = b" ".join(args).decode(errors="replace")
    for key, label in (("render", "render process"), ("roslaunch", "roslaunch"), ("rosmaster", "master"),
                       ("rosout", "/rosout")):
        if key in text:
            return label
    return os.path.basename(args[0].decode(errors="replace")) if args and args[0] else str(pid)


def _python(pid):
    try:
        return os.path.basename(os.readlink(f"/proc/{pid}/exe")).startswith("python")
    except OSError:
        return False


def _category(stack):
    frames = stack.split(";")[::-1]  # leaf first
    for frame in frames:
        for cat, keys in CATEGORIES:
            if any(k in frame for k in keys):
                return cat
    return "other Python"


def profile(pids, recorder, seconds, rate, work):
    """{pid: (cpu seconds in the window, {category: samples})} for the processes `pids`."""
    spy = shutil.which("py-spy")
    if spy is None:
        raise SystemExit("bench profile: py-spy not found (requirements/dev.txt; scripts/setup installs it)")
    cpu0 = {p: _cpu_s(p) for p in pids}
    procs = {}
    for p in pids:
        if _python(p):
            out = os.path.join(work, f"{p}.txt")
            procs[p] = (subprocess.Popen([spy, "record", "-p", str(p), "-d", str(int(seconds)), "-r", str(rate),
                                          "-f", "raw", "-o", out, "--nonblocking"],
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL), out)
    t0 = time.monotonic()
    for proc, _ in procs.values():
        proc.wait(timeout=seconds + 60)
    wall = time.monotonic() - t0
    res = {}
    for p in pids:
        c0, c1 = cpu0[p], _cpu_s(p)
        if c0 is None or c1 is None:
            continue
        cats = {}
        if p in procs and os.path.exists(procs[p][1]):
            for line in open(procs[p][1]):
                stack, _, n = line.rstrip("\n").rpartition(" ")
                if stack and n.isdigit() and not _idle(stack):
                    cat = "recorder" if p == recorder else _category(stack)
                    cats[cat] = cats.get(cat, 0) + int(n)
        res[p] = (c1 - c0, cats)
    return res, wall


def main(argv):
    from station_run import DEFAULT_SCENARIO, run

    ap = argparse.ArgumentParser(prog="scripts/bench profile", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=DEFAULT_SCENARIO)
    ap.add_argument("--warmup", type=float, default=40.0, help="sim seconds before sampling (default 40)")
    ap.add_argument("--seconds", type=float, default=60.0, help="wall seconds sampled (default 60)")
    ap.add_argument("--rate", type=int, default=25, help="py-spy samples per second (default 25)")
    a = ap.parse_args(argv)
    work = tempfile.mkdtemp(prefix="bench_profile_")
    recorder = os.getpid()
    state = {"thread": None, "result": None, "sim_now": 0.0}

    def sample(st):
        pids = _tree(st.proc.pid) + [recorder]
        sim0 = state["sim_now"]
        res, wall = profile(pids, recorder, a.seconds, a.rate, work)
        state["result"] = (res, wall, (state["sim_now"] - sim0) / wall, pids)

    def tick(st, t):
        state["sim_now"] = t
        if t >= a.warmup and state["thread"] is None:
            state["thread"] = threading.Thread(target=sample, args=(st,), daemon=True)
            state["thread"].start()
        return "stop" if state["result"] is not None else None

    # the run ends once the window is sampled (tick returns "stop"); 3600 s: a bound only
    run(a.scenario, work, seconds=3600.0, video_seconds=0.0, on_tick=tick)
    if state["result"] is None:
        raise SystemExit("bench profile: the run ended before the sampling did (see its log)")
    res, wall, rtf, pids = state["result"]
    cores = os.cpu_count() or 1
    names = {p: _name(p, recorder) for p in pids}
    processes, categories = {}, {}
    for p, (cpu, cats) in res.items():
        pct = 100.0 * cpu / wall / cores
        processes[names[p]] = round(processes.get(names[p], 0.0) + pct, 1)
        total = sum(cats.values())
        if total == 0:
            key = "other Python" if _python(p) else "not Python (C++ nodes)"
            categories[key] = categories.get(key, 0.0) + pct
            continue
        for cat, n in cats.items():
            categories[cat] = categories.get(cat, 0.0) + pct * n / total
    categories = {k: round(v, 1) for k, v in sorted(categories.items(), key=lambda kv: -kv[1])}
    processes = dict(sorted(processes.items(), key=lambda kv: -kv[1]))
    total = round(sum(processes.values()), 1)
    lines = [f"| what | share of the {cores} cores |", "|---|---|"]
    lines += [f"| {k} | {v} % |" for k, v in categories.items()]
    lines += ["", "| process | share of the cores |", "|---|---|"]
    lines += [f"| {k} | {v} % |" for k, v in processes.items() if v >= 0.5]
    shutil.rmtree(work, ignore_errors=True)
    return {"cores": cores, "window_wall_s": round(wall, 1), "sim_rtf": round(rtf, 3), "total_cpu_pct": total,
            "processes": processes, "categories_pct": categories, "table": "\n".join(lines)}
