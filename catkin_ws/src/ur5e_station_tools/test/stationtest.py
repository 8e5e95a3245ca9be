"""What the station's rostests share (imported from the test scripts' own directory)."""
import time
import xmlrpc.client

import rosgraph
import rospy


def node_pid(name: str, caller: str) -> int:
    """The pid of node `name`, asked of the node itself (a respawned node has a new one)."""
    uri = rosgraph.Master(caller).lookupNode(name)
    return xmlrpc.client.ServerProxy(uri).getPid(caller)[2]


def wait_until(test, cond, sim_seconds: float, what: str, wall_factor: float = 20.0, poll: float = 0.02):
    """Wait for cond(): a sim-time deadline, and a wall one (wall_factor x) beside it; fails `test`
    saying what did not happen."""
    t0, w0 = rospy.get_time(), time.time()
    while not cond():
        if rospy.get_time() - t0 > sim_seconds or time.time() - w0 > wall_factor * sim_seconds:
            test.fail(f"{what} not within {sim_seconds} s of sim time")
        time.sleep(poll)
