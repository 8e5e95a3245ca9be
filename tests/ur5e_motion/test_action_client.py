"""The SimpleActionClient wrapper keeps a transition that comes in before send_goal returns."""
import threading
import time

import actionlib
import pytest
from actionlib.action_client import CommState
from actionlib_msgs.msg import GoalStatus

from ur5e_motion.ros.action_client import SimpleActionClient


class _FastHandle:
    def get_comm_state(self):
        return CommState.DONE

    def get_goal_status(self):
        return GoalStatus.REJECTED


class _FastServer:
    """An ActionClient whose server answers (rejects) before send_goal has returned."""

    ns = "fast"

    def send_goal(self, goal, transition_cb=None, feedback_cb=None):
        gh = _FastHandle()
        threading.Thread(target=transition_cb, args=(gh,), daemon=True).start()
        time.sleep(0.1)  # the publishing thread is descheduled: the answer is processed meanwhile
        return gh


def _client(cls):
    c = cls.__new__(cls)  # no ROS master: skip the subscribers of __init__
    if cls is SimpleActionClient:
        c._send_lock = threading.RLock()
    c.action_client = _FastServer()
    c.simple_state = actionlib.SimpleGoalState.DONE
    c.gh = None
    c.done_condition = threading.Condition()
    return c


def _ends(client, timeout=2.0):
    client.send_goal(object())
    t0 = time.time()
    while client.simple_state != actionlib.SimpleGoalState.DONE and time.time() - t0 < timeout:
        time.sleep(0.01)
    return client.simple_state == actionlib.SimpleGoalState.DONE


def test_a_goal_answered_before_send_goal_returns_ends():
    assert _ends(_client(SimpleActionClient)), "the fast answer was dropped: the goal never ends"


def test_actionlibs_own_client_drops_it():
    """The race this wrapper exists for (if actionlib fixes it, the wrapper can go)."""
    if _ends(_client(actionlib.SimpleActionClient)):
        pytest.skip("this actionlib no longer drops an early transition")
