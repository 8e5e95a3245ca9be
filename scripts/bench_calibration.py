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
"""
import argparse
import os
import subprocess
import sys
import tempfile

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
    a = ap.parse_args(argv)
    sys.path.insert(0, HERE)
    from stationlib import Station, progress, wait_for_clock

    out = a.keep or tempfile.mkdtemp(prefix="bench_calib_")
    os.makedirs(out, exist_ok=True)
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
            progress(f"bench calibration: {launch} with {a.views} views ...")
            r = subprocess.run(["roslaunch", "ur5e_calibration", launch, f"views:={a.views}"] +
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

        return {
            "fx_err_pct": pct(0, 0), "fy_err_pct": pct(1, 1), "cx_err_pct": pct(0, 2), "cy_err_pct": pct(1, 2),
            "k1_err": round(abs(D[0] - Dt[0]), 5), "k2_err": round(abs(D[1] - Dt[1]), 5),
            "rms_px": round(rep["result"]["rms_px"], 4),
            "handeye_trans_mm": round(mm, 3), "handeye_rot_deg": round(deg, 4), "handeye_method": method,
            "nominal_trans_mm": round(n_mm, 3), "nominal_rot_deg": round(n_deg, 4),
            "true_k1": Dt[0], "views": a.views, "results_dir": out,
        }


if __name__ == "__main__":
    print(main(sys.argv[1:]))
