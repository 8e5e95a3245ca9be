"""Helpers for the top-level scripts (demo, bench): run the station's launch in the background
on its own ROS master, and wait on sim time. Importable with scripts/ on sys.path; needs the
workspace sourced (scripts/env.sh)."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from typing import Dict, Optional


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Station:
    """`roslaunch <pkg> <file> args...` with its own master on a free port.

    Use as a context manager; ROS_MASTER_URI of *this* process is pointed at the new master,
    so rospy.init_node() must come after start (and only once per process)."""

    def __init__(self, args: Optional[Dict[str, object]] = None, pkg: str = "ur5e_pybullet",
                 launch: str = "station.launch", log_dir: Optional[str] = None, quiet: bool = True):
        self.args = {k: v for k, v in (args or {}).items()}
        self.pkg, self.launch = pkg, launch
        self.port = free_port()
        self.log_dir = log_dir or tempfile.mkdtemp(prefix="station_")
        self.quiet = quiet
        self.proc: Optional[subprocess.Popen] = None

    def __enter__(self):
        env = dict(os.environ)
        env["ROS_MASTER_URI"] = f"http://localhost:{self.port}"
        env["ROS_LOG_DIR"] = self.log_dir
        os.environ["ROS_MASTER_URI"] = env["ROS_MASTER_URI"]
        cmd = ["roslaunch", "-p", str(self.port), self.pkg, self.launch] + [
            f"{k}:={_arg(v)}" for k, v in self.args.items()]
        self.log_path = os.path.join(self.log_dir, "roslaunch.out")
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        self._wait_sim_time_param()
        return self

    def _wait_sim_time_param(self, timeout: float = 60.0) -> None:
        """rospy decides between wall and sim time once, at init_node, from /use_sim_time: wait
        until the launch has set it, or a node started now would run on wall time."""
        import rosgraph

        master = rosgraph.Master("/station_script", master_uri=os.environ["ROS_MASTER_URI"])
        w0 = time.time()
        while time.time() - w0 < timeout:
            if not self.alive():
                raise RuntimeError("the launch exited during start-up:\n" + self.tail())
            try:
                if master.hasParam("/use_sim_time"):
                    return
            except Exception:  # master not up yet
                pass
            time.sleep(0.2)
        raise RuntimeError("the launch did not set /use_sim_time within %.0f s:\n%s" % (timeout, self.tail()))

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def tail(self, n: int = 30) -> str:
        try:
            with open(self.log_path) as f:
                return "".join(f.readlines()[-n:])
        except OSError:
            return ""

    def __exit__(self, *exc):
        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self._log.close()
        return False


def _arg(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def wait_for_clock(station: Station, timeout: float = 120.0) -> None:
    """Block until the station publishes /clock (rospy must be initialised)."""
    import rospy
    from rosgraph_msgs.msg import Clock

    w0 = time.time()
    while True:
        if not station.alive():
            raise RuntimeError("the station exited during start-up:\n" + station.tail())
        try:
            rospy.wait_for_message("/clock", Clock, timeout=2.0)
            return
        except rospy.ROSException as e:
            if time.time() - w0 > timeout:
                raise RuntimeError("no /clock from the station within %.0f s:\n%s" % (timeout, station.tail())) from e


def sim_sleep(seconds: float, station: Optional[Station] = None, poll: float = 0.02) -> None:
    """Sleep `seconds` of sim time; fail if the station dies."""
    import rospy

    end = rospy.get_time() + seconds
    while rospy.get_time() < end:
        if station is not None and not station.alive():
            raise RuntimeError("the station exited:\n" + station.tail())
        time.sleep(poll)


def progress(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()
