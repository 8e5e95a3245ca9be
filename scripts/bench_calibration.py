"""scripts/bench calibration: both calibration routines in full on a simulated camera with a
strong lens and a mount off the nominal one, scored against the simulator's truth (this script
may read the truth; the routines do not).

Truth (TRUTH below, loaded as the simulator's camera_truth_file): k1 = -0.2,
fx/fy/cx/cy off the nominal by ~1-2 %, the mount off by ~4.5 mm and ~2 degrees.
  fx_err_pct, fy_err_pct, cx_err_pct, cy_err_pct   |estimate - truth| / truth
  k1_err, k2_err                                    absolute
  rms_px                                            the intrinsic fit's reprojection RMS
  handeye_trans_mm, handeye_rot_deg                 the mount's error
  nominal_trans_mm, nominal_rot_deg                 the nominal mount's error (what calibration removes)

Then the health check (unless --no-check), on the station with the shipped calibration (a copy),
the controller in manual mode, camera bumps injected by this script (sim/inject_fault):
  check_residual_mm_p50, check_residual_deg_p50     the check's residuals with nothing changed
  check_false_alarms                                failed checks of check_repeats with nothing changed
  check_threshold_deg, check_threshold_mm           the smallest bump (0.1 degree / 0.5 mm steps about /
                                                    along the camera's x) the check flags
and the drift monitor (unless --drift-minutes 0) on a fault-free auto run at the operating point:
  drift_false_alarms, drift_minutes, drift_false_alarms_per_hour

Each part runs its own station and ROS node, so each is a worker process of its own (rospy can
join one master once per process).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

TRUTH = {
    "fx": 565.2, "fy": 563.4, "cx": 325.6, "cy": 233.1,
    "distortion": [-0.2, 0.08, 0.0008, -0.0006, 0.0],
    "mount_offset_xyz": [0.0032, -0.0028, 0.0015],
    "mount_offset_rpy": [0.0209, -0.0262, 0.0175],   # 1.2, -1.5, 1.0 degrees
}


def main(argv):
    ap = argparse.ArgumentParser(prog="bench calibration", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--views", type=int, default=20, help="views per routine")
    ap.add_argument("--keep", help="directory to keep the results and reports in")
    ap.add_argument("--no-check", dest="check", action="store_false", help="skip the health check's part")
    ap.add_argument("--repeats", type=int, default=5, help="checks with nothing changed (false alarms, noise)")
    ap.add_argument("--drift-minutes", type=float, default=10.0, help="sim minutes of the drift monitor's fault-free "
                                                                       "run (0: skip)")
    ap.add_argument("--part", choices=("routines", "check", "drift"), help=argparse.SUPPRESS)  # a worker
    a = ap.parse_args(argv)
    sys.path.insert(0, HERE)
    out = a.keep or tempfile.mkdtemp(prefix="bench_calib_")
    os.makedirs(out, exist_ok=True)
    if a.part:
        work = {"routines": lambda: _routines_bench(out, a.views), "check": lambda: _check_bench(out, a.repeats),
                "drift": lambda: _drift_bench(out, a.drift_minutes)}[a.part]
        print(json.dumps(work()))
        return None
    result = {}
    parts = ["routines"] + (["check"] if a.check else []) + (["drift"] if a.drift_minutes > 0 else [])
    for part in parts:
        res = subprocess.run([sys.executable, os.path.abspath(__file__), "--part", part, "--keep", out, "--views",
                              str(a.views), "--repeats", str(a.repeats), "--drift-minutes", str(a.drift_minutes)],
                             stdout=subprocess.PIPE, text=True)
        if res.returncode != 0:
            raise SystemExit(f"bench calibration: the {part} part failed (exit {res.returncode})")
        result.update(json.loads(res.stdout.strip().splitlines()[-1]))
    return result


def _routines_bench(out, views):
    """Both routines from scratch on the camera of TRUTH, scored against it."""
    from stationlib import Station, progress, wait_for_clock

    truth_file = os.path.join(out, "truth.yaml")
    with open(truth_file, "w") as f:
        yaml.safe_dump(TRUTH, f)
    cam, mount = os.path.join(out, "wrist_camera.yaml"), os.path.join(out, "camera_mount.yaml")
    args = {"calibrated": False, "spawn": False, "real_time_factor": 0, "camera_truth_file": truth_file}
    with Station(args) as st:
        import rospy
        import tf2_ros

        from ur5e_motion.ros.conversions import transform_matrix
        from ur5e_station_tools.evaluation import calibration_truth as truth

        rospy.init_node("bench_calibration", anonymous=True, disable_signals=True)
        wait_for_clock(st)
        tf = tf2_ros.Buffer()
        _l = tf2_ros.TransformListener(tf)
        T_nom = transform_matrix(tf.lookup_transform("tool0", "camera_optical_frame", rospy.Time(0), rospy.Duration(30)))
        params = rospy.get_param("/ur5e_sim/camera")
        env = dict(os.environ)
        for launch, extra in (("calibrate_intrinsics.launch", {"output": cam}),
                              ("calibrate_handeye.launch", {"output": mount, "intrinsics_file": cam})):
            progress(f"bench calibration: {launch} with {views} views ...")
            r = subprocess.run(["roslaunch", "ur5e_calibration", launch, f"views:={views}"] +
                               [f"{k}:={v}" for k, v in extra.items()], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
            with open(os.path.join(out, launch + ".log"), "w") as f:
                f.write(r.stdout)
            if "calibration FAILED" in r.stdout or not os.path.exists(extra["output"]):
                raise SystemExit(f"bench calibration: {launch} failed (log: {os.path.join(out, launch + '.log')})")
        K, D = truth.read_intrinsics(cam)
        Kt, Dt = truth.true_intrinsics(params)
        with open(os.path.splitext(cam)[0] + "_report.yaml") as f:
            rep = yaml.safe_load(f)
        mm, deg = truth.pose_error(truth.true_mount(T_nom, params), truth.read_mount(mount))
        n_mm, n_deg = truth.pose_error(truth.true_mount(T_nom, params), T_nom)
        with open(mount) as f:
            method = yaml.safe_load(f)["method"]

        def pct(i, j):
            return round(abs(K[i, j] - Kt[i, j]) / Kt[i, j] * 100, 4)

        result = {
            "fx_err_pct": pct(0, 0), "fy_err_pct": pct(1, 1), "cx_err_pct": pct(0, 2), "cy_err_pct": pct(1, 2),
            "k1_err": round(abs(D[0] - Dt[0]), 5), "k2_err": round(abs(D[1] - Dt[1]), 5),
            "rms_px": round(rep["result"]["rms_px"], 4),
            "handeye_trans_mm": round(mm, 3), "handeye_rot_deg": round(deg, 4), "handeye_method": method,
            "nominal_trans_mm": round(n_mm, 3), "nominal_rot_deg": round(n_deg, 4),
            "true_k1": Dt[0], "views": views, "results_dir": out,
        }
    return result


def _copy_calibration(dst):
    import shutil

    from ur5e_motion.share import share

    os.makedirs(dst, exist_ok=True)
    for n in ("camera_mount.yaml", "camera_mount_report.yaml", "camera_mount_report_data.npz", "wrist_camera.yaml"):
        shutil.copy2(share("ur5e_station_description", "calibration", n), os.path.join(dst, n))
    return {"camera_mount_file": os.path.join(dst, "camera_mount.yaml"),
            "camera_intrinsics_file": os.path.join(dst, "wrist_camera.yaml")}


def _check_bench(out, repeats):
    """The check's noise, false alarms and threshold, bumping the camera step by step."""
    import numpy as np

    from stationlib import Station, progress, wait_for_clock

    args = dict(_copy_calibration(os.path.join(out, "check_calibration")), picking=True, mode="manual", spawn=False,
                real_time_factor=0, drift_monitor=False)
    with Station(args) as st:
        import rospy
        from std_srvs.srv import Trigger
        from ur5e_station_msgs.msg import CalibrationCheck
        from ur5e_station_msgs.srv import InjectFault

        rospy.init_node("bench_calibration_check", anonymous=True, disable_signals=True)
        wait_for_clock(st)
        last = [None]
        rospy.Subscriber("/controller/calibration_check", CalibrationCheck, lambda m: last.__setitem__(0, m))
        rospy.wait_for_service("/controller/check_calibration", 300)
        check = rospy.ServiceProxy("/controller/check_calibration", Trigger)
        inject = rospy.ServiceProxy("/sim/inject_fault", InjectFault)

        def run():
            check()
            time.sleep(0.5)
            return last[0]

        def bump(rpy=(0, 0, 0), xyz=(0, 0, 0)):
            r = inject(kind="camera_bump", start=0.0, duration=0.0,
                       params_yaml=f"{{rpy_deg: {list(rpy)}, xyz_mm: {list(xyz)}}}")
            if not r.success:
                raise SystemExit(f"bench calibration: the bump was refused: {r.message}")
            time.sleep(0.5)

        base = [run() for _ in range(repeats)]
        progress(f"bench calibration: {repeats} checks, nothing changed: "
                 + ", ".join(f"{m.translation_mm:.2f} mm {m.rotation_deg:.3f} deg {'ok' if m.ok else 'FAIL'}" for m in base))
        flagged = {}
        for what, step, n in (("deg", 0.1, 10), ("mm", 0.5, 6)):
            total = 0.0
            for _ in range(n):
                total += step
                bump(rpy=(step, 0, 0)) if what == "deg" else bump(xyz=(step, 0, 0))
                m = run()
                progress(f"  camera moved {total:.1f} {what}: {m.translation_mm:.2f} mm, {m.rotation_deg:.3f} deg, "
                         f"{'ok' if m.ok else 'FLAGGED'}")
                if not m.ok:
                    flagged[what] = round(total, 2)
                    break
            bump(rpy=(-total, 0, 0)) if what == "deg" else bump(xyz=(-total, 0, 0))
    return {"check_residual_mm_p50": round(float(np.median([m.translation_mm for m in base])), 3),
            "check_residual_deg_p50": round(float(np.median([m.rotation_deg for m in base])), 4),
            "check_false_alarms": sum(not m.ok for m in base), "check_repeats": repeats,
            "check_threshold_deg": flagged.get("deg"), "check_threshold_mm": flagged.get("mm")}


def _drift_bench(out, minutes):
    """Drift alarms on a fault-free auto run (each would have cost a check): per hour."""
    from stationlib import Station, progress, wait_for_clock

    args = dict(_copy_calibration(os.path.join(out, "drift_calibration")), picking=True, mode="auto",
                bottle_spacing=0.05)
    with Station(args) as st:
        import rospy
        from ur5e_station_msgs.msg import PickEvent

        rospy.init_node("bench_calibration_drift", anonymous=True, disable_signals=True)
        wait_for_clock(st)
        alarms = []
        rospy.Subscriber("/controller/pick_events", PickEvent,
                         lambda e: e.event == "note" and e.reason.startswith("drift monitor") and alarms.append(e.reason))
        t0 = rospy.get_time()
        while rospy.get_time() - t0 < 60.0 * minutes:
            time.sleep(1.0)
        progress(f"bench calibration: {len(alarms)} drift alarms in {minutes} sim minutes: {alarms[:3]}")
    return {"drift_false_alarms": len(alarms), "drift_minutes": minutes,
            "drift_false_alarms_per_hour": round(len(alarms) * 60.0 / minutes, 2)}


if __name__ == "__main__":  # a part's worker
    main(sys.argv[1:])
