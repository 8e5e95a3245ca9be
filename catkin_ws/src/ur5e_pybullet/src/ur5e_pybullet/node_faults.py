"""Faults of the nodes themselves: a node crashes (ROS side, no rospy node needed).

The scenario runner (scripts/station_run.py) uses :func:`kill_node` for the scenario key
`faults.kill_detector`: the lip detector dies the way a crash kills it (SIGKILL, no clean
shutdown), and roslaunch starts it again (detection.launch has ``respawn="true"``). Nothing
tells the controller: it sees the detections stop and the service vanish, then come back.
"""
from __future__ import annotations

import os
import signal
from xmlrpc.client import ServerProxy

from .errors import SimError

CALLER = "/fault_injector"


def node_pid(name: str, caller: str = CALLER) -> int:
    """Process id of a running node (its XML-RPC getPid), or SimError."""
    import rosgraph

    try:
        uri = rosgraph.Master(caller).lookupNode(name)
        code, msg, pid = ServerProxy(uri).getPid(caller)
    except Exception as e:  # master or node unreachable, node unknown
        raise SimError(f"cannot reach node {name}: {e}") from e
    if code != 1:
        raise SimError(f"node {name} did not give its pid: {msg}")
    return int(pid)


def _launched_here(pid: int, name: str) -> bool:
    """Is pid a process of this machine that roslaunch started as node `name`?"""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            args = f.read().split(b"\0")
    except OSError:
        return False
    return f"__name:={name.rsplit('/', 1)[-1]}".encode() in args


def kill_node(name: str, caller: str = CALLER) -> str:
    """Kill a node as a crash would: SIGKILL to its process when roslaunch started it on this
    machine, else a shutdown request through the master (`rosnode kill`). Returns what was done;
    SimError if the node cannot be reached."""
    pid = node_pid(name, caller)
    if _launched_here(pid, name):
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError as e:
            raise SimError(f"cannot kill {name} (pid {pid}): {e}") from e
        return f"killed {name} (pid {pid}) with SIGKILL"
    import rosnode

    ok, failed = rosnode.kill_nodes([name])
    if failed:
        raise SimError(f"rosnode kill {name} failed")
    return f"asked {name} to shut down (rosnode kill): not a local process of this machine"
