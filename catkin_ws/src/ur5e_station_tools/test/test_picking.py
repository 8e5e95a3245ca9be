#!/usr/bin/env python3
"""rostest, end to end: in auto mode the station picks and places bottles, judged from the
simulator's physics (bottles reaching the bin's IN_BIN state, /sim/bottle_events), and the
controller node reads no ground truth (its subscriptions, from the master); nothing of the
station listens beyond the loopback (scripts/env.sh binds it there: issue 25). With
~expect_prefix (an install space), every station package and Python module is found there, not
in the source or devel trees."""
import importlib
import ipaddress
import os
import socket
import time
import unittest
import xmlrpc.client

import rosgraph
import rospkg
import rospy
import rostest
from ur5e_station_msgs.msg import BottleEvent, BottleState, ControllerStatus, PickEvent


def _listening(pids):
    """[(pid, address, port)] of the TCP sockets in LISTEN state the processes `pids` hold
    (/proc/PID/fd -> socket inodes; /proc/net/tcp and tcp6)."""
    inode_pid = {}
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith("socket:["):
                    inode_pid[link[8:-1]] = pid
        except OSError:
            continue
    out = []
    for table, family in (("/proc/net/tcp", socket.AF_INET), ("/proc/net/tcp6", socket.AF_INET6)):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            local, state, inode = f[1], f[3], f[9]
            if state != "0A" or inode not in inode_pid:  # 0A: LISTEN
                continue
            hexaddr, hexport = local.split(":")
            raw = bytes.fromhex(hexaddr)
            # /proc prints the address as 32-bit words in host (little-endian) order
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
            out.append((inode_pid[inode], str(ipaddress.ip_address(socket.inet_ntop(family, raw))), int(hexport, 16)))
    return out


def _loopback(addr: str) -> bool:
    ip = ipaddress.ip_address(addr)
    return ip.is_loopback or (ip.version == 6 and ip.ipv4_mapped is not None and ip.ipv4_mapped.is_loopback)


class TestPicking(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_picking")
        cls.binned, cls.results, cls.status = [], [], None
        rospy.Subscriber("sim/bottle_events", BottleEvent,
                         lambda e: e.event == "state" and e.new_state == BottleState.IN_BIN and cls.binned.append(e.id),
                         queue_size=100)
        rospy.Subscriber("controller/pick_events", PickEvent,
                         lambda e: e.event == "result" and cls.results.append(e), queue_size=100)
        rospy.Subscriber("controller/status", ControllerStatus, lambda m: setattr(cls, "status", m), queue_size=5)
        w0 = time.time()
        while cls.status is None and time.time() - w0 < 300:
            time.sleep(0.2)

    def test_0_nothing_listens_beyond_the_loopback(self):
        """Every node of the station (and the master, and roslaunch) listens on the loopback only:
        nobody on the network can send goals, kill nodes or publish /clock. roscpp's XML-RPC
        server (xmlrpcpp) binds every interface whatever ROS_IP says; scripts/env.sh preloads
        scripts/loopback_bind.c's shim for it, and this names such a server apart."""
        master = rosgraph.Master("/test_picking")
        pubs, subs, srvs = master.getSystemState()
        nodes = sorted({n for _, ns in pubs + subs + srvs for n in ns} - {"/test_picking"})
        pids, names, roscpp_xmlrpc = set(), {}, set()
        for n in nodes:
            try:
                uri = master.lookupNode(n)
                code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/test_picking")
            except Exception:  # noqa: BLE001  (a node gone meanwhile: nothing of it listens)
                continue
            if code != 1:
                continue
            pids.add(pid)
            names[pid] = n
            try:
                exe = os.path.basename(os.readlink(f"/proc/{pid}/exe"))
                if not exe.startswith("python"):
                    roscpp_xmlrpc.add((pid, int(uri.rstrip("/").rsplit(":", 1)[1])))
                ppid = int(open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[1])
                pids.add(ppid)  # its parent: roslaunch
                names.setdefault(ppid, "roslaunch")
            except (OSError, ValueError, IndexError):
                pass
        code, _, mpid = xmlrpc.client.ServerProxy(rosgraph.get_master_uri()).getPid("/test_picking")
        pids.add(mpid)
        names[mpid] = "the master"
        socks = _listening(pids)
        self.assertTrue(socks, "found no listening socket of the station at all: the check itself is broken")
        bad = sorted(f"{names.get(pid, pid)} on {addr}:{port}" + (
            " (roscpp's XML-RPC server: is scripts/env.sh's LD_PRELOAD shim, .venv/lib/loopback_bind.so, in place?)"
            if (pid, port) in roscpp_xmlrpc else "") for pid, addr, port in socks if not _loopback(addr))
        self.assertEqual(bad, [], f"listening beyond the loopback: {bad}")

    def test_1_controller_reads_no_ground_truth(self):
        self.assertIsNotNone(self.status, "the controller never published its status")
        pubs, subs, _ = rosgraph.Master("/test_picking").getSystemState()
        mine = sorted(topic for topic, nodes in subs if "/controller" in nodes)
        self.assertIn("/object_detect/detections", mine, f"the controller's subscriptions: {mine}")
        truth = [t for t in mine if t.startswith("/sim/")]
        self.assertEqual(truth, [], f"the controller subscribes to ground truth: {truth}")
        for node in ("/movement", "/object_detect"):
            theirs = sorted(topic for topic, nodes in subs if node in nodes and topic.startswith("/sim/"))
            self.assertEqual(theirs, [], f"{node} subscribes to ground truth: {theirs}")

    def test_0_everything_comes_from_the_expected_prefix(self):
        prefix = rospy.get_param("~expect_prefix", "")
        if not prefix:
            self.skipTest("no ~expect_prefix: run from the workspace (scripts/run_tests runs it from an install)")
        prefix = os.path.realpath(prefix)
        rp, outside = rospkg.RosPack(), []
        for pkg in ("ur5e_controller", "ur5e_motion", "ur5e_pybullet", "model_spawner", "ur5e_station_description",
                    "ur5e_description", "ur5e_calibration", "ur5e_station_tools", "conveyor_belt_description"):
            path = os.path.realpath(rp.get_path(pkg))
            mod = importlib.import_module(pkg) if pkg not in ("ur5e_station_description", "ur5e_description") else None
            for what in [path] + ([os.path.realpath(mod.__file__)] if mod is not None else []):
                if not what.startswith(prefix + os.sep):
                    outside.append(f"{pkg}: {what}")
        self.assertEqual(outside, [], f"found outside the install space {prefix}")
        for var in ("ROS_PACKAGE_PATH", "PYTHONPATH"):
            src = [p for p in os.environ.get(var, "").split(os.pathsep) if "/catkin_ws/src" in p or "/catkin_ws/devel" in p]
            self.assertEqual(src, [], f"{var} names the source or devel tree: {src}")

    def test_2_auto_mode_picks_and_places(self):
        self.assertIsNotNone(self.status, "the controller never published its status")
        need = rospy.get_param("~placed_needed", 3)
        limit = rospy.get_param("~sim_seconds", 150.0)
        t0 = rospy.get_time()
        while len(set(self.binned)) < need and rospy.get_time() - t0 < limit and not rospy.is_shutdown():
            time.sleep(0.5)
        results = [(r.track_id, r.success, r.cause, r.reason[:90]) for r in self.results]
        self.assertGreaterEqual(len(set(self.binned)), need,
                                f"{len(set(self.binned))} bottles in the bin after {rospy.get_time() - t0:.0f} s of sim "
                                f"time; the controller's results: {results}")
        self.assertGreaterEqual(sum(r.success for r in self.results), need - 1,
                                f"the controller reports fewer successes than the bin holds: {results}")


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_picking", TestPicking)
