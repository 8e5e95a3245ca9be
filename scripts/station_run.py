"""One run of the whole station on a scenario, recorded and reported (used by scripts/demo and
`scripts/bench station`).

Brings up ur5e_pybullet/station.launch with picking:=true (the simulated station and the
controller side: movement server, lip detector, controller node) on its own ROS master,
headless, with the scenario's arguments; applies the scenario's belt speed changes at their sim
times (through the simulator's sim/set_belt_speed: the plant changes, the controller is not told)
and its faults (the simulator's through sim/inject_fault when the run starts, each at its time;
the detector kills with ur5e_pybullet.node_faults at theirs: the node crashes and respawns);
records what happened; and writes a report directory:

    report.json      the figures (ur5e_station_tools.evaluation.station_report) and the scenario
    picks.json       every pick: target, prediction error at grasp time, result, cause
    pick_log.csv     the controller's own append-only log (every attempt, result and passed bottle,
                     with why): the picks above are built from it, so a crashed controller's
                     attempts still count
    summary.md       a Markdown summary
    plots.png        picks over time, prediction errors, perception latency, belt speed
    camera.mp4       the annotated camera view (controller/annotated_image), the first
                     `video_seconds` of sim time at a quarter of the size
    grasp_frames/    the raw camera frame at each pick's predicted grasp time (the original's check
                     that the bottle sits centred under the gripper)

A run whose station stops early (a required node, the simulator most often, died) or whose
simulator's clock stalls for 60 s of wall time ends there: the report of what was recorded is
still written, with `aborted` saying why (RunWatch); `scripts/bench station` then saves nothing
and exits non-zero, and so does scripts/demo.

This recorder is the evaluation side: it reads the simulator's ground truth; the controller
does not.
"""
from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from collections import deque
from typing import Optional

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
DEFAULT_SCENARIO = os.path.join(ROOT, "catkin_ws", "src", "ur5e_station_tools", "scenarios", "default.yaml")


def run(scenario_path: str, out_dir: str, seconds: float = 0.0, video_seconds: float = 60.0,
        extra_args: dict = None, quiet: bool = False, on_tick=None) -> dict:
    """One run; on_tick(station, sim seconds since the start), if given, is called about every
    50 ms of wall time while it runs (the soak benchmark samples memory with it); the run ends
    early when it returns "stop"."""
    import numpy as np

    from stationlib import Station, progress, wait_for_clock
    from ur5e_controller import picklog
    from ur5e_station_tools import scenario as scn
    from ur5e_station_tools.evaluation import station_report as sr

    say = (lambda m: None) if quiet else progress
    s = scn.load(scenario_path)
    duration = float(seconds) if seconds > 0 else s["duration"]
    args = scn.to_launch_args(s)
    args.update(scn.pick_launch_args(s))
    args.update(extra_args or {})
    os.makedirs(os.path.join(out_dir, "grasp_frames"), exist_ok=True)
    # the controller's own log of every attempt and passed bottle: the report's picks come from it
    pick_log = os.path.join(os.path.abspath(out_dir), "pick_log.csv")
    if os.path.exists(pick_log):
        os.remove(pick_log)
    args["pick_log"] = pick_log
    # the calibration the station starts from, copied: a recalibration during the run writes the
    # copy, never the shipped files
    import shutil

    from ur5e_motion.share import share

    cal_dir = os.path.join(os.path.abspath(out_dir), "calibration")
    os.makedirs(cal_dir, exist_ok=True)
    for name in ("camera_mount.yaml", "camera_mount_report.yaml", "camera_mount_report_data.npz", "wrist_camera.yaml",
                 "wrist_camera_report.yaml", "wrist_camera_report_data.npz"):
        src = share("ur5e_station_description", "calibration", name)
        if os.path.exists(src):
            shutil.copy2(src, os.path.join(cal_dir, name))
    args.setdefault("camera_mount_file", os.path.join(cal_dir, "camera_mount.yaml"))
    args.setdefault("camera_intrinsics_file", os.path.join(cal_dir, "wrist_camera.yaml"))
    say(f"station: {os.path.basename(scenario_path)}: belt {s['belt']['speed']} m/s {s['belt']['shape']}, "
        f"spacing {s['bottles']['spacing']} m, {duration:.0f} s of sim time; starting (headless) ...")
    with Station(args) as st:
        import cv2
        import rospy
        import tf2_ros
        import yaml
        from cv_bridge import CvBridge
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TransformStamped
        from sensor_msgs.msg import CameraInfo, Image, TimeReference
        from std_srvs.srv import SetBool, Trigger
        from ur5e_station_msgs.msg import (
            BeltVelocity,
            BottleEvent,
            BottleStateArray,
            CalibrationCheck,
            ControllerStatus,
            PickEvent,
            TrackedBottleArray,
        )
        from ur5e_station_msgs.srv import InjectFault, SetBeltSpeed

        from ur5e_controller.tracking import CameraModel
        from ur5e_motion.ros import conversions as cv
        from ur5e_pybullet.errors import SimError
        from ur5e_pybullet.node_faults import kill_node

        rospy.init_node("station_recorder", anonymous=True, disable_signals=True)
        wait_for_clock(st)
        tfb = tf2_ros.Buffer(rospy.Duration(60))
        tf2_ros.TransformListener(tfb)
        T_world_base = cv.transform_matrix(tfb.lookup_transform("world", "base", rospy.Time(0), rospy.Duration(60)))
        info = rospy.wait_for_message("/ur5e/camera/camera_info", CameraInfo, timeout=120)
        camera = CameraModel.from_camera_info(info.width, info.height, info.K, info.D)
        # the simulator publishes a frame this long (sim s) after its stamp (tooling side: its parameter)
        camera_latency = float(rospy.get_param("/ur5e_sim/camera/latency", 0.05))
        bridge = CvBridge()
        rec = sr.Recording()
        lock = threading.Lock()
        images = deque(maxlen=90)        # (stamp, Image) raw frames: about 6 s at 15 Hz
        pending_frames = []              # (predicted_time, name)
        status = [None]
        video = {"writer": None, "frames": 0, "t0": None}
        sim_latency = []
        stage_samples = []               # per tracks message: the stages' wall clocks (sr.perception_stages)
        published = {}                   # image stamp key -> the wall clock the simulator published it at

        def on_truth(m):
            ids = np.array([b.id for b in m.bottles], int)
            lips = np.array([[b.lip.x, b.lip.y, b.lip.z] for b in m.bottles], float).reshape(-1, 3)
            states = np.array([b.state for b in m.bottles], int)
            with lock:
                rec.truth.append(sr.TruthSample(m.header.stamp.to_sec(), ids, lips, states))

        def on_event(e):
            with lock:
                rec.events.append(sr.BottleEvent(e.header.stamp.to_sec(), int(e.id), e.event, int(e.new_state), e.by))

        def world(p):
            return (T_world_base @ np.array([p.x, p.y, p.z, 1.0]))[:3]

        def world_xyz(p):  # the pick log's predictions are in the tracking (base) frame
            return (T_world_base @ np.array([p[0], p[1], p[2], 1.0]))[:3]

        heard = []                       # every pick event heard: (kind, attempt, track, stamp), to check the log

        def on_pick(e):  # the grasp-time camera frames and the log check; the picks come from the pick log
            heard.append((e.event, int(e.attempt), int(e.track_id), e.header.stamp.to_sec()))
            if e.event == "attempt":
                with lock:
                    pending_frames.append((e.predicted_time, f"attempt{e.attempt:03d}_track{e.track_id}"))

        def on_tracks(m):
            stamp = m.header.stamp.to_sec()
            try:
                T_base_cam = cv.transform_matrix(tfb.lookup_transform("base", info.header.frame_id, m.header.stamp,
                                                                      rospy.Duration(0.5)))
            except tf2_ros.TransformException:
                return
            seen = [b for b in m.bottles if b.confirmed and b.last_seen == stamp]
            pts = np.array([world(b.position) for b in seen], float).reshape(-1, 3)
            with lock:
                rec.frames.append(sr.Frame(stamp, T_world_base @ T_base_cam, [int(b.id) for b in seen], pts,
                                           float(m.perception_latency)))
                now_sim = rospy.get_time()
                sim_latency.append(now_sim - stamp)
                stage_samples.append((stamp, now_sim, time.time(), m.image_received, m.detections_sent,
                                      m.detections_received, m.sent))

        def on_belt(m):
            with lock:
                rec.belt_estimates.append((m.header.stamp.to_sec(), float(m.speed), bool(m.valid)))

        def on_image(m):
            with lock:
                images.append((m.header.stamp.to_sec(), m))

        def on_annotated(m):
            t = m.header.stamp.to_sec()
            if video["t0"] is None:
                video["t0"] = t
            if t - video["t0"] > video_seconds:
                return
            img = cv2.cvtColor(bridge.imgmsg_to_cv2(m, "rgb8"), cv2.COLOR_RGB2BGR)
            img = cv2.resize(img, (img.shape[1] // 2, img.shape[0] // 2), interpolation=cv2.INTER_AREA)
            if video["writer"] is None:
                video["writer"] = cv2.VideoWriter(os.path.join(out_dir, "camera.mp4"), cv2.VideoWriter_fourcc(*"mp4v"),
                                                  15.0, (img.shape[1], img.shape[0]))
            video["writer"].write(img)
            video["frames"] += 1

        rospy.Subscriber("/sim/ground_truth", BottleStateArray, on_truth, queue_size=50)
        rospy.Subscriber("/sim/bottle_events", BottleEvent, on_event, queue_size=500)
        rospy.Subscriber("/controller/pick_events", PickEvent, on_pick, queue_size=100)
        rospy.Subscriber("/controller/tracks", TrackedBottleArray, on_tracks, queue_size=50)
        rospy.Subscriber("/sim/camera_published", TimeReference,
                         lambda m: published.__setitem__(sr.stamp_key(m.header.stamp.to_sec()), m.time_ref.to_sec()),
                         queue_size=50)
        rospy.Subscriber("/controller/belt_velocity", BeltVelocity, on_belt, queue_size=50)
        rospy.Subscriber("/controller/status", ControllerStatus, lambda m: status.__setitem__(0, m), queue_size=5)
        # the camera's images only while a grasp frame is awaited, the annotated ones only for the
        # video's first video_seconds: each subscriber of a 640x480 image costs the simulator (and
        # the controller) a 0.92 MB serialisation and write per frame (docs/experiments/
        # 2026-12-24-station-profile.md), which a real cell's controller would not pay
        subs = {"image": None, "annotated": None}
        if video_seconds > 0:
            subs["annotated"] = rospy.Subscriber("/controller/annotated_image", Image, on_annotated, queue_size=5,
                                                 buff_size=2 ** 24)
        sim_diag = {}                    # the simulator's last /diagnostics values

        def on_diag(m):
            for st_ in m.status:
                if st_.name.startswith("ur5e_sim"):
                    sim_diag.update({kv.key: kv.value for kv in st_.values})
        rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag, queue_size=5)
        checks, mount_truth = [], [None]
        rospy.Subscriber("/controller/calibration_check", CalibrationCheck, lambda m: checks.append(m), queue_size=20)
        rospy.Subscriber("/sim/camera_mount_truth", TransformStamped, lambda m: mount_truth.__setitem__(0, m),
                         queue_size=2)
        set_speed = rospy.ServiceProxy("/sim/set_belt_speed", SetBeltSpeed)
        resume_after = s["pick"]["resume_after_stop"]
        operator = {"stopped_at": None, "resumes": 0, "stops": [], "in_stop": False}
        node_crashes = []                # the scenario's node kills as made (kill_movement, ...)

        def resume():
            """The operator after a robot stop: unlock, play, auto on (the controller waits for it)."""
            for srv in ("/ur_hardware_interface/dashboard/unlock_protective_stop", "/ur_hardware_interface/dashboard/play"):
                try:
                    rospy.ServiceProxy(srv, Trigger)()
                except rospy.ServiceException as e:
                    say(f"  operator: {srv} failed: {e}")
            time.sleep(0.5)
            try:
                r = rospy.ServiceProxy("/controller/auto", SetBool)(True)
                return r.success, r.message
            except rospy.ServiceException as e:
                return False, str(e)
        inject_fault = rospy.ServiceProxy("/sim/inject_fault", InjectFault)

        # the controller is up when it publishes its status
        w0 = time.time()
        while status[0] is None:
            if not st.alive():
                raise RuntimeError("the station stopped during start-up:\n" + st.tail())
            if time.time() - w0 > 300:
                raise RuntimeError("the controller did not come up within 300 s:\n" + st.tail())
            time.sleep(0.2)
        t_start, w_start = rospy.get_time(), time.monotonic()
        rec.t_start = t_start
        changes = list(scn.changes(s))
        # the scenario's faults: the simulator's scheduled now (times from the run's start), the
        # detector kills applied below; the controller is told nothing
        for kind, tf, dur, params in scn.fault_requests(s):
            r = inject_fault(kind=kind, start=t_start + tf, duration=dur,
                             params_yaml=yaml.safe_dump(params, default_flow_style=True))
            if not r.success:
                raise RuntimeError(f"the simulator refused the scenario's {kind} fault at t = {tf} s: {r.message}")
        kills = scn.node_kills(s)
        if scn.fault_requests(s) or kills:
            say(f"station: {len(scn.fault_requests(s))} faults scheduled in the simulator, {len(kills)} node kills")
        say(f"station: controller up at sim t = {t_start:.1f} s; running {duration:.0f} s")
        last_print = t_start
        watch, aborted = RunWatch(), None
        while True:
            now = rospy.get_time()
            if now - t_start >= duration:
                break
            aborted = watch.check(st.alive(), now - t_start, time.monotonic())
            if aborted:  # the run ends here, with the report of what was recorded, saying why
                aborted += ". The launch's last lines:\n" + st.tail(12)
                say(f"station: ABORTED: {aborted}")
                break
            while changes and now - t_start >= changes[0][0]:
                tc, vc = changes.pop(0)
                set_speed(speed=vc)
                say(f"  t = {now - t_start:5.1f} s  belt speed set to {vc} m/s (scenario)")
            c = status[0]
            if c is not None:  # every stop of the controller, with its words (report: controller_stops)
                if c.state == "stopped" and not operator["in_stop"]:
                    operator["stops"].append({"t": round(now - t_start, 2), "message": c.message[:200]})
                operator["in_stop"] = c.state == "stopped"
            if resume_after is not None and c is not None:
                if c.state == "stopped" and operator["stopped_at"] is None:
                    operator["stopped_at"] = now
                    say(f"  t = {now - t_start:5.1f} s  the controller stopped: {c.message[:100]}")
                elif c.state == "stopped" and now - operator["stopped_at"] >= resume_after:
                    ok, msg = resume()
                    operator["resumes"] += ok
                    say(f"  t = {now - t_start:5.1f} s  operator: unlocked, played, auto on: {msg}")
                    operator["stopped_at"] = None if ok else now
                elif c.state != "stopped":
                    operator["stopped_at"] = None
            while kills and now - t_start >= kills[0][0]:
                tk, node, busy = kills[0]
                c = status[0]
                if busy and now - t_start < tk + scn.BUSY_WAIT_S and not (c is not None and c.state in ("picking", "placing")):
                    break  # wait for a pick or place to be running
                kills.pop(0)
                try:
                    what = kill_node(node)
                except SimError as e:
                    what = f"could not kill {node}: {e}"
                phase = f" while {c.state} (feedback {c.progress})" if busy and c is not None else ""
                node_crashes.append({"t": round(now - t_start, 2), "node": node, "state": c.state if c else "",
                                     "progress": int(c.progress) if c else 0, "holding": bool(c and c.holding),
                                     "done": what.startswith(("killed", "asked"))})
                say(f"  t = {now - t_start:5.1f} s  {what}{phase} (scenario fault)")
            if subs["annotated"] is not None and video["t0"] is not None and now - video["t0"] > video_seconds + 1.0:
                subs["annotated"].unregister()
                subs["annotated"] = None
            with lock:
                waiting = bool(pending_frames)
            if waiting and subs["image"] is None:
                subs["image"] = rospy.Subscriber("/ur5e/camera/image_raw", Image, on_image, queue_size=5,
                                                 buff_size=2 ** 24)
            elif not waiting and subs["image"] is not None:
                subs["image"].unregister()
                subs["image"] = None
                with lock:
                    images.clear()
            with lock:
                for pt, name in list(pending_frames):
                    if images and images[-1][0] >= pt:
                        stamp, m = min(images, key=lambda x: abs(x[0] - pt))
                        img = cv2.cvtColor(bridge.imgmsg_to_cv2(m, "rgb8"), cv2.COLOR_RGB2BGR)
                        h, w = img.shape[:2]
                        cv2.drawMarker(img, (w // 2, h // 2), (0, 0, 255), cv2.MARKER_CROSS, 30, 1)
                        cv2.imwrite(os.path.join(out_dir, "grasp_frames", f"{name}_t{pt:.2f}.jpg"), img)
                        pending_frames.remove((pt, name))
            if on_tick is not None and on_tick(st, now - t_start) == "stop":
                break  # the caller has what it needs (bench profile)
            if now - last_print >= 10.0:
                last_print = now
                c = status[0]
                rtf = (now - t_start) / max(time.monotonic() - w_start, 1e-6)
                say(f"  t = {now - t_start:5.1f} / {duration:.0f} s  picks: {c.successes} placed of {c.attempts} "
                    f"attempts (controller's count)  | {c.state}  | real-time factor {rtf:.2f}")
            time.sleep(0.05)
        rec.t_end = rospy.get_time()
        rec.wall_seconds = time.monotonic() - w_start
        calibration = _calibration_report(s, checks, t_start, tfb, mount_truth[0], cv)
        time.sleep(0.5)
        heard_now = list(heard)          # before the log is read: each of these has its row by then
        rows, log_skipped = picklog.read_log(pick_log) if os.path.exists(pick_log) else ([], 0)
        lost_rows = picklog.unlogged(heard_now, rows)
        for q in picklog.pair_attempts(rows, running=True):  # picks still running at the end are left out
            if q["result"] > rec.t_end:
                continue
            sent = q["sent"] is not None
            rec.picks.append(sr.Pick(
                attempt=int(q["attempt"]), track_id=int(q["track_id"]), sent=q["sent"], result=q["result"],
                success_reported=q["success"], cause=q["cause"], reason=q["reason"],
                predicted=world_xyz(q["predicted"]) if sent else None,
                predicted_time=q["predicted_time"] if sent else math.nan, horizon=q["horizon"] if sent else math.nan,
                close_gripper_time=q["close_gripper_time"] if sent else math.nan,
                track_age=q["track_age"], fresh_hits=q["fresh_hits"],
                goal_predicted=world_xyz(q["goal_predicted"]) if sent and q["goal_predicted"] else None,
                predictor=q["predictor"] if sent else "", target_reached=q["target_reached"]))
        rec.passed = [(r["stamp"], r["track_id"], r["reason"]) for r in rows if r["kind"] == "passed"]
        rec.controller_starts = sum(r["kind"] == "start" for r in rows)
        with lock:
            result = sr.build(rec, camera)
        if video["writer"] is not None:
            video["writer"].release()
        launch_log = st.log_path
    rep = result["report"]
    rep["perception_stamp_to_tracks_ms_p50"] = round(float(np.percentile(sim_latency, 50)) * 1e3, 1) if sim_latency else None
    # each stage's wall time: image transport, detector, detections transport, tracking, total
    rep["perception_stages_ms"] = sr.perception_stages(stage_samples, camera_latency, published)
    rep["scenario"] = os.path.relpath(scenario_path, ROOT) if scenario_path.startswith(ROOT) else scenario_path
    rep["scenario_values"] = s
    rep["driver"] = s["driver"]
    rep["pick_log_rows_skipped"] = log_skipped  # lines of the pick log cut or garbled (picklog.read_log)
    # the controller logs a row before it publishes its event: an event heard without its row is
    # an acknowledged row the log lost
    rep["pick_log_rows_lost"] = len(lost_rows)
    rep["pick_log_events_heard"] = len(heard_now)
    # the simulator's own account: its pacing (how often it fell behind a target real-time factor)
    # and what drew the camera's frames
    rep["simulator"] = {k: sim_diag.get(k) for k in ("real_time_factor_target", "fell_behind", "behind_s",
                                                      "renderer", "frames_by_renderer", "render_ms_p50",
                                                      "render_ms_p99")}
    rep["node_crashes"] = node_crashes  # the scenario's node kills as the runner made them
    for c in node_crashes:  # recovered: the next bottle placed (the physics' verdict) of a goal sent after it
        placed = [row["result"] - t_start for row in result["picks"]
                  if row["success"] and row["sent"] is not None and row["sent"] - t_start >= c["t"]]
        c["next_placed_after_s"] = round(min(placed) - c["t"], 2) if placed else None
    rep["aborted"] = aborted  # None: the run lasted its duration; else why it ended early
    if calibration:
        rep["calibration"] = calibration
        bumps = [e["t"] for e in s["faults"]["camera_bump"]]
        if bumps:  # what happened to the picks around each bump (the pick log's times)
            failed = [c["t"] for c in calibration["checks"] if not c["ok"]]
            passed = [c["t"] for c in calibration["checks"] if c["ok"]]
            for b, entry in zip(bumps, calibration.setdefault("bumps", [{} for _ in bumps])):
                det = next((f for f in failed if f >= b), None)
                ok_after = next((p for p in passed if det is not None and p > det), None)
                # (sent, placed) of every goal, placed as the simulator's physics judged it
                sent = [(row["sent"] - t_start, row["success"]) for row in result["picks"] if row["sent"] is not None]
                entry.update({"t": b, "detected_after_s": None if det is None else round(det - b, 2),
                              "failed_picks_after_bump": sum(1 for t, ok in sent if t >= b and not ok),
                              "picks_sent_before_detection": sum(1 for t, _ in sent if t >= b and (det is None or t < det)),
                              "picks_sent_on_the_bad_calibration": sum(1 for t, _ in sent if det is not None and det <= t
                                                                       and (ok_after is None or t < ok_after))})
            first = calibration["bumps"][0]  # the first bump's figures at the top, for the results table
            rep["bump_detected_after_s"] = first["detected_after_s"]
            rep["failed_picks_after_bump"] = first["failed_picks_after_bump"]
        rep["calibration_checks_failed"] = sum(1 for c in calibration["checks"] if not c["ok"])
    rep["controller_stops"] = operator["stops"]  # when the controller stopped for the operator, and why
    if resume_after is not None:
        rep["operator_resumes"] = operator["resumes"]
    files = {"report": "report.json", "picks": "picks.json", "pick_log": "pick_log.csv", "summary": "summary.md",
             "plots": "plots.png",
             "video": "camera.mp4" if video["frames"] else None, "grasp_frames": "grasp_frames/"}
    files = {k: v for k, v in files.items() if v}
    sr.plots(result, rec, out_dir, speed_of=lambda t: scn.speed_at(s, t))
    # written whole or not at all: a crash while writing leaves the previous file or none
    _write_atomic(os.path.join(out_dir, "report.json"), json.dumps(rep, indent=2, default=float))
    _write_atomic(os.path.join(out_dir, "picks.json"), json.dumps(result["picks"], indent=1, default=float))
    _write_atomic(os.path.join(out_dir, "summary.md"), sr.markdown(rep, s, files))
    say(f"station: report in {out_dir} (launch log {launch_log})")
    return rep


class RunWatch:
    """Whether a run must end early: the station's launch stopped (a required node died: the
    simulator, most often), or the sim clock stopped advancing for `stall_s` s of wall time while
    the launch still runs (a hung simulator: a sim-time wait alone would never end)."""

    def __init__(self, stall_s: float = 60.0):
        self.stall_s = float(stall_s)
        self._sim, self._wall = None, None

    def check(self, alive: bool, sim_t: float, wall_t: float) -> Optional[str]:
        """None while the run may go on, else why it must end (sim_t: s since the start)."""
        if not alive:
            return f"the station stopped at t = {sim_t:.1f} s (sim): a required node died"
        if self._sim is None or sim_t > self._sim:
            self._sim, self._wall = sim_t, wall_t
        elif wall_t - self._wall > self.stall_s:
            return (f"the simulator's clock stalled at t = {sim_t:.1f} s (sim) for {wall_t - self._wall:.0f} s of "
                    "wall time")
        return None


def _write_atomic(path: str, text: str) -> None:
    """`text` to `path` through a temporary file in the same directory and a rename."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _calibration_report(s, checks, t_start, tfb, truth, cv):
    """The run's calibration checks and recalibrations, and the mount in use at the end against
    the simulator's truth (the tooling side may read it)."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    if not checks and not s["calibration"]["recalibrate"]:
        return None
    out = {"checks": [{"t": round(m.header.stamp.to_sec() - t_start, 2), "trigger": m.trigger, "ok": m.ok,
                       "verdict": m.verdict, "translation_mm": round(m.translation_mm, 3),
                       "rotation_deg": round(m.rotation_deg, 4), "reproj_px": round(m.reproj_px, 3), "reason": m.reason}
                      for m in checks],
           "recalibrations": max((m.recalibrations for m in checks), default=0)}
    try:
        import rospy

        calibrated = cv.transform_matrix(tfb.lookup_transform("tool0", "camera_optical_frame_calibrated", rospy.Time(0),
                                                              rospy.Duration(2)))
        nominal = cv.transform_matrix(tfb.lookup_transform("tool0", "camera_optical_frame", rospy.Time(0),
                                                           rospy.Duration(2)))
        if truth is not None:
            off = cv.transform_matrix(truth)
            E = np.linalg.inv(calibrated) @ (nominal @ off)
            out["mount_error_mm"] = round(float(np.linalg.norm(E[:3, 3]) * 1000), 3)
            out["mount_error_deg"] = round(float(np.degrees(np.linalg.norm(Rotation.from_matrix(E[:3, :3]).as_rotvec()))), 4)
    except Exception as e:  # noqa: BLE001  (the report says what it could not compute)
        out["mount_error"] = f"not computed: {e}"
    return out
