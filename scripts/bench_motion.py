"""scripts/bench motion: kinematics, planning and the pick-and-place cycle.

  ik_us_per_call     closed-form IK incl. choosing the solution nearest a seed within the planning
                     limits, per call, over N random reachable poses (from FK of random joints)
  ik_success_rate    share of those poses solved to < 1e-6 m (round trip through FK)
  fk_max_error_m     largest difference between our FK and the URDF as PyBullet loads it, over
                     every link of 500 random configurations
  plan_ms_p50/p95    planning a pick (approach + straight descent, collision-checked) from home
                     to random lip positions on the belt
  pick_place_cycle_s the simulated station with the belt stopped, running at real time: a bottle
                     at the same spot, pick (close on arrival), place in the bin, back home;
                     median over cycles, in sim seconds, through the movement action server
  picks_per_min      60 / pick_place_cycle_s
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def kinematics(n: int) -> dict:
    import pybullet as pb

    from ur5e_motion.config import MotionConfig, PlanningLimits, default_paths
    from ur5e_motion.kinematics import JOINT_NAMES, UR5eKinematics
    from ur5e_motion.pybullet_model import LoadedBody

    P = default_paths()
    kin = UR5eKinematics.from_yaml(P["kinematics"])
    lim = PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"])
    rng = np.random.default_rng(0)
    qs = rng.uniform(lim.lower, lim.upper, (n, 6))
    poses = [kin.fk(q) for q in qs]
    seeds = qs + rng.normal(0, 0.2, qs.shape)
    t0 = time.perf_counter()
    sols = []
    for T, s in zip(poses, seeds):
        try:
            sols.append(kin.ik_best(T, s, lim))
        except Exception:
            sols.append(None)
    ik_us = (time.perf_counter() - t0) / n * 1e6
    ok = sum(1 for T, q in zip(poses, sols) if q is not None and np.abs(kin.fk(q)[:3, 3] - T[:3, 3]).max() < 1e-6)

    # FK vs the URDF in PyBullet, every link
    cfg = MotionConfig.from_yaml(P["motion"], P["gripper"])
    urdf = subprocess.check_output([os.path.join(ROOT, "catkin_ws/src/ur5e_description/scripts/xacro"),
                                    os.path.join(ROOT, "catkin_ws/src/ur5e_station_description/urdf/station.urdf.xacro")],
                                   text=True)
    import rospkg

    cid = pb.connect(pb.DIRECT)
    body = LoadedBody(cid, urdf, find_package=rospkg.RosPack().get_path)  # the boards' meshes: package://
    links = ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"]

    def M(p, q):
        T = np.eye(4)
        T[:3, :3] = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)
        T[:3, 3] = p
        return T

    worst = 0.0
    tcp = kin.with_tool(cfg.tool_transform())
    for q in rng.uniform(-math.pi, math.pi, (500, 6)):
        for j, v in zip(JOINT_NAMES, q):
            pb.resetJointState(body.id, body.joint(j), v, physicsClientId=cid)
        Tb = np.linalg.inv(M(*body.link_pose("base")))
        ours = kin.link_frames(q) + [kin.fk(q), tcp.fk(q)]
        for name, T in zip(links + ["tool0", "gripper_tcp"], ours):
            worst = max(worst, float(np.abs((Tb @ M(*body.link_pose(name)))[:3, 3] - T[:3, 3]).max()))
    pb.disconnect(cid)
    return {"ik_us_per_call": round(ik_us, 2), "ik_success_rate": ok / n, "ik_poses": n, "fk_max_error_m": worst}


def planning(n: int) -> dict:
    import rospkg

    from ur5e_motion.collision import CollisionChecker
    from ur5e_motion.config import CollisionConfig, MotionConfig, PlanningLimits, default_paths
    from ur5e_motion.kinematics import T_BASE_LINK_BASE, UR5eKinematics
    from ur5e_motion.planner import MotionPlanner

    P = default_paths()
    cfg = MotionConfig.from_yaml(P["motion"], P["gripper"])
    urdf = subprocess.check_output([os.path.join(ROOT, "catkin_ws/src/ur5e_description/scripts/xacro"),
                                    os.path.join(ROOT, "catkin_ws/src/ur5e_station_description/urdf/station.urdf.xacro")],
                                   text=True)
    chk = CollisionChecker(urdf, CollisionConfig.from_yaml(P["collision"]), rospkg.RosPack().get_path,
                           margin=cfg.collision_margin)
    T_w = np.eye(4)
    T_w[2, 3] = 0.65
    T_w = T_w @ T_BASE_LINK_BASE
    pl = MotionPlanner(UR5eKinematics.from_yaml(P["kinematics"], tool=cfg.tool_transform()),
                       PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"]), cfg, T_w, chk)
    rng = np.random.default_rng(1)
    times, durations = [], []
    for _ in range(n):
        lip = np.array([rng.uniform(-0.35, 0.45), 0.5 + rng.uniform(-0.1, 0.1), 0.90])
        p = (np.linalg.inv(T_w) @ np.r_[lip, 1.0])[:3]
        t0 = time.perf_counter()
        plan = pl.plan_pick(cfg.home_joints, p)
        times.append(time.perf_counter() - t0)
        durations.append(plan.duration)
    chk.close()
    return {"plan_ms_p50": round(1000 * float(np.percentile(times, 50)), 2),
            "plan_ms_p95": round(1000 * float(np.percentile(times, 95)), 2),
            "pick_motion_s_p50": round(float(np.median(durations)), 3)}


def cycle_worker(cycles: int) -> dict:
    sys.path.insert(0, HERE)
    from stationlib import Station, progress, sim_sleep, wait_for_clock

    # real time, as a real arm: action round trips cost wall time, which at a faster sim would
    # count as several times more sim time
    args = {"spawn": False, "real_time_factor": 1.0, "belt_speed": 0.0, "camera_enabled": False}
    with Station(args) as st:
        import actionlib
        import rospy
        import yaml
        from geometry_msgs.msg import Point, Pose, Quaternion
        from std_msgs.msg import ColorRGBA
        from ur5e_station_msgs.msg import BottleState, BottleStateArray, MovementAction, MovementGoal
        from ur5e_station_msgs.srv import SpawnBottle, SpawnBottleRequest

        from model_spawner.bottle import BottleSpec, bottle_urdf
        from ur5e_motion.config import default_paths

        mv = subprocess.Popen(["roslaunch", "ur5e_controller", "movement.launch",
                               "closing_time_file:={log_dir}/{run_id}/gripper_closing_time.yaml"], env=dict(os.environ),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            rospy.init_node("bench_motion", anonymous=True, disable_signals=True)
            wait_for_clock(st)
            client = actionlib.SimpleActionClient("movement", MovementAction)
            w0 = time.time()
            while not client.wait_for_server(rospy.Duration(1.0)):
                if time.time() - w0 > 180:
                    raise RuntimeError("no movement server")
            truth = {}
            rospy.Subscriber("sim/ground_truth", BottleStateArray, lambda m: truth.update(m=m), queue_size=1)
            spawn = rospy.ServiceProxy("sim/spawn_bottle", SpawnBottle)
            with open(default_paths()["motion"]) as f:
                place = yaml.safe_load(f)["place"]
            spec = BottleSpec()
            cycle_s, ok = [], 0
            for k in range(cycles):
                r = spawn(SpawnBottleRequest(name=f"cycle_{k}", model_xml=bottle_urdf(spec),
                                             pose=Pose(Point(0.1, 0.5, 0.7505), Quaternion(0, 0, 0, 1)),
                                             color=ColorRGBA(0.9, 0.4, 0.1, 1), lip_diameter=spec.lip_diameter,
                                             height=spec.height))
                sim_sleep(0.3, st)
                b = next(b for b in truth["m"].bottles if b.id == r.id)
                t0 = rospy.get_time()
                client.send_goal_and_wait(MovementGoal(frame_id="world", x=b.lip.x, y=b.lip.y, z=b.lip.z, pick=True,
                                                       max_duration=10.0, close_gripper_time=0.0))
                pick = client.get_result()
                client.send_goal_and_wait(MovementGoal(frame_id=place["frame_id"], x=place["xyz"][0], y=place["xyz"][1],
                                                       z=place["xyz"][2], pick=False, max_duration=10.0))
                placed = client.get_result()
                cycle_s.append(rospy.get_time() - t0)
                sim_sleep(1.0, st)
                state = next((x.state for x in truth["m"].bottles if x.id == r.id), None)
                good = pick.success and placed.success and state == BottleState.IN_BIN
                ok += good
                progress(f"  cycle {k}: {cycle_s[-1]:.3f} s sim, {'in the bin' if good else 'FAILED: ' + pick.reason}")
            return {"pick_place_cycle_s": round(float(np.median(cycle_s)), 3), "cycles": cycles, "cycles_ok": ok}
        finally:
            os.killpg(mv.pid, 2)
            mv.wait(20)


def main(argv):
    ap = argparse.ArgumentParser(prog="bench motion", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ik-poses", type=int, default=10000)
    ap.add_argument("--plans", type=int, default=200)
    ap.add_argument("--cycles", type=int, default=5)
    ap.add_argument("--cycle-worker", type=int, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.cycle_worker:
        print(json.dumps(cycle_worker(a.cycle_worker)))
        return None
    sys.path.insert(0, HERE)
    from stationlib import progress

    progress("bench motion: kinematics ...")
    out = kinematics(a.ik_poses)
    progress("bench motion: planning ...")
    out.update(planning(a.plans))
    progress("bench motion: pick-and-place cycles in the simulated station ...")
    res = subprocess.run([sys.executable, os.path.join(HERE, "bench_motion.py"), "--cycle-worker", str(a.cycles)],
                         stdout=subprocess.PIPE, text=True)
    if res.returncode != 0:
        raise SystemExit("bench motion: the cycle run failed")
    out.update(json.loads(res.stdout.strip().splitlines()[-1]))
    out["picks_per_min"] = round(60.0 / out["pick_place_cycle_s"], 2)
    return out


if __name__ == "__main__":  # the cycle worker
    main(sys.argv[1:])
