#!/usr/bin/env python3
"""rostest: a node killed (SIGKILL) at each phase of a pick while the station picks in auto mode
(issue 25, item 2; see crash_*.test). For each phase in turn (the approach, the descent and close,
the lift, the way to the bin, the release) the test waits until the movement action's feedback
says the pick is in that phase, kills ~node, and then asserts, judged from the simulator's
ground truth:

- the launch respawned the node;
- a bottle the gripper held at the kill ends in the bin, and no bottle the gripper ever held lies
  anywhere but the bin (nothing dropped outside);
- picking resumes: a new pick goal is sent within ~resume_s sim-s of the kill (the arm back at the
  observation pose first: picks start only there).
"""
import os
import signal
import time
import unittest

import rospy
import rostest
import stationtest
from ur5e_station_msgs.msg import (
    BottleEvent,
    BottleState,
    BottleStateArray,
    ControllerStatus,
    MovementActionFeedback,
    MovementActionGoal,
    MovementFeedback,
)

# (name, pick goal or place goal, the feedback's progress that marks the phase)
PHASES = [
    ("approach", True, MovementFeedback.EXECUTING),
    ("descent and close", True, MovementFeedback.TARGET_REACHED),
    ("lift", True, MovementFeedback.MOVING_HOME),   # a pick's GRIPPER_DONE is an instant: then lift and home
    ("on the way to the bin", False, MovementFeedback.EXECUTING),
    ("release", False, MovementFeedback.TARGET_REACHED),
]


def node_pid(name):
    return stationtest.node_pid(name, "/test_crash_busy")


class TestCrashBusy(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_crash_busy")
        cls.node = rospy.get_param("~node")
        cls.resume_s = float(rospy.get_param("~resume_s", 30.0))
        cls.goals = []          # (sim time, goal id, pick)
        cls.progress = {}       # goal id -> latest progress
        cls.grasped = set()     # bottles the gripper ever held
        cls.truth, cls.status = None, None
        rospy.Subscriber("movement/goal", MovementActionGoal,
                         lambda m: cls.goals.append((rospy.get_time(), m.goal_id.id, m.goal.pick)), queue_size=20)
        rospy.Subscriber("movement/feedback", MovementActionFeedback,
                         lambda m: cls.progress.__setitem__(m.status.goal_id.id, m.feedback.progress), queue_size=50)
        rospy.Subscriber("sim/bottle_events", BottleEvent,
                         lambda e: e.event == "state" and e.new_state == BottleState.GRASPED and cls.grasped.add(e.id),
                         queue_size=200)
        rospy.Subscriber("sim/ground_truth", BottleStateArray, lambda m: setattr(cls, "truth", m), queue_size=1)
        rospy.Subscriber("controller/status", ControllerStatus, lambda m: setattr(cls, "status", m), queue_size=5)
        w0 = time.time()
        while (cls.status is None or cls.truth is None) and time.time() - w0 < 300:
            time.sleep(0.2)
        assert cls.status is not None, "the controller never came up"

    def wait_for(self, cond, sim_seconds, what, wall_factor=20.0):
        stationtest.wait_until(self, cond, sim_seconds, what, wall_factor, poll=0.01)

    def states(self):
        return {b.id: b.state for b in (self.truth.bottles if self.truth else [])}

    def in_phase(self, pick, progress):
        if not self.goals:
            return False
        _, gid, is_pick = self.goals[-1]
        return is_pick == pick and self.progress.get(gid) == progress

    def test_kill_at_each_phase_of_a_pick(self):
        for name, pick, progress in PHASES:  # one after the other, in one station
            self.kill_in_phase(name, pick, progress)

    def kill_in_phase(self, name, pick, progress):
        node = self.node
        self.wait_for(lambda: self.in_phase(pick, progress), 120,
                      f"a {'pick' if pick else 'place'} in its {name} phase (before killing {node})")
        pid = node_pid(node)
        os.kill(pid, signal.SIGKILL)
        t_kill = rospy.get_time()
        held = [i for i, s in self.states().items() if s == BottleState.GRASPED]
        rospy.loginfo("test_crash_busy: killed %s (pid %d) in the %s phase at %.2f s; held: %s",
                      node, pid, name, t_kill, held)

        def respawned():
            try:
                return node_pid(node) != pid
            except Exception:  # noqa: BLE001  (not registered again yet)
                return False

        self.wait_for(respawned, 120, f"{node} respawned after its kill in the {name} phase", 60.0)
        self.wait_for(lambda: any(t > t_kill and p for t, _, p in self.goals), self.resume_s,
                      f"a new pick after {node} was killed in the {name} phase (picking resumed)")
        for b in held:
            self.wait_for(lambda b=b: self.states().get(b) == BottleState.IN_BIN, 60,
                          f"bottle {b}, held when {node} was killed in the {name} phase, in the bin "
                          f"(state {self.states().get(b)})")
        st = self.states()
        dropped = {b: st.get(b) for b in self.grasped
                   if b in st and st[b] not in (BottleState.IN_BIN, BottleState.GRASPED)}
        self.assertFalse(dropped, f"after the kill in the {name} phase, bottles the gripper held lie "
                                  f"outside the bin (id: state): {dropped}")
        rospy.loginfo("test_crash_busy: %s recovered from its kill in the %s phase", node, name)

if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_crash_busy", TestCrashBusy)
