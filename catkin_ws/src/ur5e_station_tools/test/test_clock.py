#!/usr/bin/env python3
"""rostest (clock.test): the station's clock misbehaves while it picks in auto mode (issue 25,
item 5; the fuzz test leaves /clock out). In turn:

1. far-future stamps: /clock messages a million seconds ahead, ~future_pulses of them 50 ms apart
   among the simulator's own (every node's sim time jumps there and back on the simulator's
   next tick, again and again, so that what any node stamps meanwhile may read the future);
2. a backward jump: one /clock message a minute behind;
3. a stall: the simulator's process stopped (SIGSTOP) for ~stall_wall_s wall seconds, then
   continued (no /clock, no joint_states, no images meanwhile).

After each: no node crashed (the same pids: a respawn counts), a goal running when it struck
ends within its wall-clock deadline (the controller's state moves on: nothing hangs), and
joint_states and the camera flow again. A far-future stamp runs every sim-time deadline out at
once: the goal under way fails, and a robot-cause failure stops the pick cycle (auto mode off,
the reason on ~status). At the end the test turns auto mode on again if it is off, as the operator
would, and a bottle picked after the faults must reach the bin (the simulator's physics).

Known limit, not ours: actionlib's ActionServer publishes its status array from a rospy.Timer,
whose thread ends on a backward jump (ROSTimeMovedBackwardsException); the array then goes out
on goal transitions only. Clients get their results either way."""
import os
import signal
import time
import unittest
import xmlrpc.client

import rosgraph
import rospy
import rostest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState
from std_srvs.srv import SetBool
from ur5e_station_msgs.msg import BottleEvent, BottleState, ControllerStatus, TrackedBottleArray

CALLER = "/test_clock"


def station_pids():
    """{node name: pid} of every node but this test's and rosout."""
    master = rosgraph.Master(CALLER)
    pubs, subs, srvs = master.getSystemState()
    names = {n for _, ns in pubs + subs + srvs for n in ns} - {CALLER, "/rosout"}
    out = {}
    for n in sorted(names):
        try:
            out[n] = xmlrpc.client.ServerProxy(master.lookupNode(n)).getPid(CALLER)[2]
        except Exception:  # noqa: BLE001  (a node going away shows as a missing pid below)
            pass
    return out


class TestClock(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_clock")
        cls.stall_wall_s = float(rospy.get_param("~stall_wall_s", 15.0))
        cls.future_pulses = int(rospy.get_param("~future_pulses", 40))
        cls.binned = []           # (wall time, bottle id)
        cls.spawned = []          # wall times of bottles put on the belt
        cls.seen = {}             # topic -> wall time of its last message
        cls.status = None
        rospy.Subscriber("sim/bottle_events", BottleEvent, cls._on_event, queue_size=100)
        rospy.Subscriber("controller/status", ControllerStatus, cls._on_status, queue_size=5)
        for topic, cls_ in (("controller/tracks", TrackedBottleArray), ("joint_states", JointState),
                            ("ur5e/camera/image_raw", Image)):
            rospy.Subscriber(topic, cls_, lambda m, t=topic: cls.seen.__setitem__(t, time.time()), queue_size=1,
                             buff_size=2 ** 24)
        cls.clock = rospy.Publisher("/clock", Clock, queue_size=10)
        w0 = time.time()
        while cls.status is None and time.time() - w0 < 300:
            time.sleep(0.2)
        assert cls.status is not None, "the controller never came up"

    @classmethod
    def _on_event(cls, e):
        if e.event == "spawned":
            cls.spawned.append(time.time())
        elif e.event == "state" and e.new_state == BottleState.IN_BIN:
            cls.binned.append((time.time(), e.id))

    def station_now(self) -> str:
        """What the station is doing, for a failure's message."""
        s = self.status
        spawns = (f"{len(self.spawned)} bottles spawned, the last {time.time() - self.spawned[-1]:.0f} s of wall "
                  "time ago" if self.spawned else "no bottle spawned")
        return (f"controller mode {s.mode}, state {s.state}, message {s.message!r}, {s.attempts} attempts, "
                f"{s.successes} placed; {spawns}")

    @classmethod
    def _on_status(cls, m):
        cls.status = m
        cls.seen["controller/status"] = time.time()

    def wait_wall(self, cond, seconds, what, now=None):
        """Until cond(); else fail with what (and now(), the station's state when it failed)."""
        w0 = time.time()
        while not cond():
            if time.time() - w0 > seconds:
                self.fail(f"{what} not within {seconds:.0f} s of wall time" + (f": {now()}" if now else ""))
            time.sleep(0.05)

    def publish_clock(self, t):
        # every node with use_sim_time subscribes to /clock: wait for them before the one message
        self.wait_wall(lambda: self.clock.get_num_connections() >= 3, 30, "subscribers to /clock")
        self.clock.publish(Clock(clock=rospy.Time.from_sec(max(t, 0.0))))

    def sim_pid(self):
        pids = station_pids()
        self.assertIn("/ur5e_sim", pids, f"no /ur5e_sim node among {sorted(pids)}")
        return pids["/ur5e_sim"]

    def test_the_station_survives_a_clock_that_jumps_and_stalls(self):
        self.wait_wall(lambda: self.binned, 600, "a first bottle in the bin (the station picking)")
        before = station_pids()
        for what in ("a far-future stamp", "a backward jump", "a stall"):
            # strike while a pick runs where we can, so that a goal meets it
            try:
                self.wait_wall(lambda: self.status.state in ("picking", "placing"), 60, "a pick under way")
            except AssertionError:
                pass
            state, t_struck = self.status.state, time.time()
            now = rospy.get_time()
            if what == "a far-future stamp":
                # a burst of them among the simulator's ticks, so that whatever a node stamps
                # then may read the future (once alone it is a matter of luck which node does)
                for _ in range(self.future_pulses):
                    self.publish_clock(now + 1e6)
                    time.sleep(0.05)
            elif what == "a backward jump":
                self.publish_clock(now - 60.0)
            else:
                pid = self.sim_pid()
                os.kill(pid, signal.SIGSTOP)
                try:
                    time.sleep(self.stall_wall_s)  # the fault itself: the simulator frozen this long
                finally:
                    os.kill(pid, signal.SIGCONT)
            rospy.loginfo("test_clock: %s struck in state %s", what, state)
            # nothing hangs: a goal under way ends (the controller's state moves on) within its
            # wall deadline; the movement goal's is 10 x its sim-time one, 120 s
            if state in ("picking", "placing"):
                self.wait_wall(lambda s=state: self.status.state != s or self.status.progress == 0, 300,
                               f"the {state} goal under way when {what} struck ending")
            now_pids = station_pids()
            gone = {n: p for n, p in before.items() if now_pids.get(n) != p}
            self.assertFalse(gone, f"after {what}, nodes crashed or were respawned (old pids): {gone}; "
                                   f"now {now_pids}")
            for topic in ("joint_states", "ur5e/camera/image_raw"):
                self.wait_wall(lambda tp=topic, t=time.time(): self.seen.get(tp, 0.0) > t, 60,
                               f"{topic} flowing after {what}")
            rospy.loginfo("test_clock: %s survived (%.0f s wall)", what, time.time() - t_struck)
        # a goal the jump cut short may have stopped the cycle (a robot-cause failure): it says why,
        # and the operator resumes it (auto on), as on a cell
        if self.status.mode != "auto":
            self.assertTrue(self.status.message, "the controller left auto mode without saying why")
            rospy.loginfo("test_clock: the controller stopped (%s): turning auto on again", self.status.message)
            auto = rospy.ServiceProxy("controller/auto", SetBool)
            auto.wait_for_service(60)
            r = auto(True)
            self.assertTrue(r.success, r.message)
        t_end = time.time()
        # the spawner goes on putting bottles on the belt (a spawn stamped while the clock read the
        # future would make it skip every later ground truth: no bottle would come again)
        self.wait_wall(lambda: self.spawned and self.spawned[-1] > t_end, 120,
                       "a bottle spawned after the clock's faults", self.station_now)
        self.wait_wall(lambda: any(w > t_end for w, _ in self.binned), 900,
                       "a bottle picked after the clock's faults reaching the bin", self.station_now)


if __name__ == "__main__":
    rostest.rosrun("ur5e_station_tools", "test_clock", TestClock)
