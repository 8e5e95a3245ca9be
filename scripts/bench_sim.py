"""scripts/bench sim: how fast the simulator runs, with the camera off and on.

Each case brings the whole simulated station up (simulator, robot_state_publisher, bottle
spawner with bottles streaming along the belt) at real_time_factor 0 (as fast as it can), lets it
warm up, then measures over S seconds of sim time:
  rtf_*            sim seconds per wall second (from /clock)
  camera_hz        frames per sim second (from the image stamps)
  render_ms_p50/99 the renderer's time per frame (the simulator's /diagnostics)
  physics_step_ms  wall time of one physics step (belt, arm, gripper, PyBullet)
Cases: camera off; camera on at 640x480 and the default rate (render process on, the default);
the same rendering in the physics process; 320x240, to show the render cost per pixel; and the
640x480 camera drawn by the EGL renderer (`renderer:=egl`, OpenGL through PyBullet's eglRenderer
plugin), run right after TinyRenderer's case: *_egl, and render_ms_ratio_tiny_to_egl (the render
time per frame of TinyRenderer over EGL's, both medians of this run). The cases run one after
another, so compare the two renderers within one run.
"""
import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def worker(args: dict, seconds: float, warmup: float) -> dict:
    from stationlib import Station, progress, sim_sleep, wait_for_clock

    with Station(dict(args, real_time_factor=0)) as st:
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import Image

        rospy.init_node("bench_sim", anonymous=True, disable_signals=True)
        wait_for_clock(st)
        stamps, diag = [], {}
        rospy.Subscriber("/ur5e/camera/image_raw", Image, lambda m: stamps.append(m.header.stamp.to_sec()),
                         queue_size=50, buff_size=2 ** 24)

        def on_diag(m):
            for s in m.status:
                if s.name.startswith("ur5e_sim"):
                    diag.update({kv.key: kv.value for kv in s.values})
        rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag, queue_size=5)
        sim_sleep(warmup, st)
        stamps.clear()
        w0, s0 = time.monotonic(), rospy.get_time()
        sim_sleep(seconds, st)
        w1, s1 = time.monotonic(), rospy.get_time()
        frames = [t for t in stamps if s0 <= t <= s1]
        out = {
            "rtf": (s1 - s0) / (w1 - w0),
            "camera_hz": (len(frames) - 1) / (frames[-1] - frames[0]) if len(frames) > 2 else 0.0,
            "render_ms_p50": float(diag.get("render_ms_p50", "nan")),
            "render_ms_p99": float(diag.get("render_ms_p99", "nan")),
            "physics_step_ms": float(diag.get("physics_step_ms", "nan")),
            "bottles_live": int(diag.get("bottles_live", "0")),
            "renderer": diag.get("renderer", "?"),
        }
        progress(f"  {args}: {json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in out.items()})}")
        return out


def run_case(args: dict, seconds: float, warmup: float) -> dict:
    cmd = [sys.executable, os.path.join(HERE, "bench_sim.py"), "--worker", json.dumps(args),
           "--seconds", str(seconds), "--warmup", str(warmup)]
    res = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    if res.returncode != 0:
        raise SystemExit(f"bench sim: case {args} failed (exit {res.returncode})")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv):
    ap = argparse.ArgumentParser(prog="bench sim", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=30.0, help="sim seconds measured per case")
    ap.add_argument("--warmup", type=float, default=5.0, help="sim seconds before measuring")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        sys.path.insert(0, HERE)
        print(json.dumps(worker(json.loads(a.worker), a.seconds, a.warmup)))
        return None
    from stationlib import progress

    rate, w, h = 15, 640, 480
    progress(f"bench sim: {a.seconds:.0f} sim s per case, {os.cpu_count()} CPU cores")
    off = run_case({"camera_enabled": False}, a.seconds, a.warmup)
    on = run_case({"camera_enabled": True, "camera_width": w, "camera_height": h, "camera_rate": rate}, a.seconds, a.warmup)
    inproc = run_case({"camera_enabled": True, "camera_width": w, "camera_height": h, "camera_rate": rate,
                       "render_process": False}, a.seconds, a.warmup)
    egl = run_case({"camera_enabled": True, "camera_width": w, "camera_height": h, "camera_rate": rate,
                    "renderer": "egl"}, a.seconds, a.warmup)
    small = run_case({"camera_enabled": True, "camera_width": 320, "camera_height": 240, "camera_rate": rate,
                      "camera_info_url": "package://wrist_camera_description/config/nominal_640x480.yaml"},
                     a.seconds, a.warmup)
    result = {
        "rtf_camera_off": round(off["rtf"], 3),
        "rtf_camera_on": round(on["rtf"], 3),
        "render_ms_p50": round(on["render_ms_p50"], 2),
        "render_ms_p99": round(on["render_ms_p99"], 2),
        "camera_hz": round(on["camera_hz"], 3),
        "camera_width": w,
        "camera_height": h,
        "camera_rate": rate,
        "rtf_camera_on_in_process": round(inproc["rtf"], 3),
        "render_ms_p50_in_process": round(inproc["render_ms_p50"], 2),
        "rtf_camera_on_egl": round(egl["rtf"], 3),
        "render_ms_p50_egl": round(egl["render_ms_p50"], 2),
        "render_ms_p99_egl": round(egl["render_ms_p99"], 2),
        "renderer_egl": egl["renderer"],             # what drew the EGL case (tiny where EGL does not draw)
        "render_ms_ratio_tiny_to_egl": round(on["render_ms_p50"] / egl["render_ms_p50"], 3)
        if egl["render_ms_p50"] > 0 else None,
        "rtf_camera_on_320x240": round(small["rtf"], 3),
        "render_ms_p50_320x240": round(small["render_ms_p50"], 2),
        "physics_step_ms": round(off["physics_step_ms"], 4),
        "bottles_live": off["bottles_live"],
        "sim_seconds": a.seconds,
        "cpu_cores": os.cpu_count(),
    }
    return result


if __name__ == "__main__":  # the per-case worker
    main(sys.argv[1:])
