#!/usr/bin/env python3
"""rostest (two_hosts.launch, through scripts/run_tests --two-hosts): the detector on a second
host, a network namespace reached over one veth link, and the station picking with it."""
import ipaddress
import os
import socket
import time
import unittest
import xmlrpc.client
from urllib.parse import urlparse

import rosgraph
import rospy
import rostest
from stationtest import node_pid, wait_until
from ur5e_station_msgs.msg import BottleEvent, BottleState, ControllerStatus

CALLER = "/test_two_hosts"


def listening(pid: int):
    """[(address, port)] of the TCP sockets in LISTEN state process `pid` holds, from its own
    network namespace's tables (/proc/PID/net/tcp*)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = []
    for table, family in (("tcp", socket.AF_INET), ("tcp6", socket.AF_INET6)):
        try:
            lines = open(f"/proc/{pid}/net/{table}").read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if f[3] != "0A" or f[9] not in inodes:
                continue
            hexaddr, port = f[1].split(":")
            raw = bytes.fromhex(hexaddr)
            raw = raw[::-1] if family == socket.AF_INET else b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
            out.append((socket.inet_ntop(family, raw), int(port, 16)))
    return out


class TestTwoHosts(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_two_hosts")
        cls.host_ip, cls.ns_ip, cls.veth = (rospy.get_param(f"~{k}") for k in ("host_ip", "ns_ip", "veth"))
        assert cls.host_ip and cls.ns_ip and cls.veth, "run through scripts/run_tests --two-hosts (it makes the namespace)"
        cls.binned, cls.status = [], None
        rospy.Subscriber("sim/bottle_events", BottleEvent,
                         lambda e: e.event == "state" and e.new_state == BottleState.IN_BIN and cls.binned.append(e.id),
                         queue_size=100)
        rospy.Subscriber("controller/status", ControllerStatus, lambda m: setattr(cls, "status", m), queue_size=5)
        w0 = time.time()
        while cls.status is None and time.time() - w0 < 300:
            time.sleep(0.2)
        assert cls.status is not None, "the controller never published its status"

    def detector(self):
        w0 = time.time()
        while True:
            try:
                return node_pid("/object_detect", CALLER), rosgraph.Master(CALLER).lookupNode("/object_detect")
            except Exception as e:  # noqa: BLE001  (not registered yet)
                if time.time() - w0 > 120:
                    self.fail(f"the detector never registered with the master: {e}")
                time.sleep(0.5)

    def test_0_the_detector_runs_on_the_other_host_and_publishes_from_there(self):
        pid, uri = self.detector()
        self.assertNotEqual(os.readlink(f"/proc/{pid}/ns/net"), os.readlink("/proc/self/ns/net"),
                            "the detector runs in this test's network namespace, not the second host's")
        ifaces = sorted(line.split(":")[0].strip() for line in open(f"/proc/{pid}/net/dev").read().splitlines()[2:])
        self.assertEqual(ifaces, sorted(["lo", self.veth]), "the second host reaches more than its link")
        self.assertEqual(urlparse(uri).hostname, self.ns_ip, f"the detector's XML-RPC URI {uri}")
        pubs, _, _ = rosgraph.Master(CALLER).getSystemState()
        det = dict(pubs).get("/object_detect/detections", [])
        self.assertEqual(det, ["/object_detect"], f"who publishes the detections: {det}")
        # the controller takes them from there (their only publisher): it is connected for them
        _, _, info = xmlrpc.client.ServerProxy(rosgraph.Master(CALLER).lookupNode("/controller")).getBusInfo(CALLER)
        peers = [c for c in info if c[4] == "/object_detect/detections" and c[2] == "i"]
        self.assertTrue(peers, f"the controller has no inbound connection for the detections: {info}")

    def test_1_every_node_listens_on_its_hosts_link_or_loopback_only(self):
        pid, _ = self.detector()
        det = listening(pid)
        self.assertTrue(det, "the detector holds no listening socket: the check itself is broken")
        bad = [f"{a}:{p}" for a, p in det if a not in (self.ns_ip, "127.0.0.1")]
        self.assertEqual(bad, [], f"the detector listens beyond its link: {bad}")
        master = rosgraph.Master(CALLER)
        pubs, subs, srvs = master.getSystemState()
        nodes = sorted({n for _, ns in pubs + subs + srvs for n in ns} - {CALLER, "/object_detect"})
        bad, seen = [], 0
        for n in nodes:
            try:
                p = xmlrpc.client.ServerProxy(master.lookupNode(n)).getPid(CALLER)[2]
                socks = listening(p)
            except Exception:  # noqa: BLE001  (gone meanwhile)
                continue
            seen += len(socks)
            bad += [f"{n} on {a}:{port}" for a, port in socks
                    if not (a == self.host_ip or ipaddress.ip_address(a).is_loopback)]
        self.assertGreater(seen, 0, "no listening socket found on this host: the check itself is broken")
        self.assertEqual(bad, [], f"listening beyond the link and the loopback: {bad}")

    def test_2_the_station_picks_with_the_detector_there(self):
        need = rospy.get_param("~placed_needed", 3)
        wait_until(self, lambda: len(set(self.binned)) >= need, rospy.get_param("~sim_seconds", 200.0),
                   f"{need} bottles placed with the detector on the other host "
                   f"(status {self.status.state}: {self.status.message[:150]!r})", poll=0.5)


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_two_hosts", TestTwoHosts)
