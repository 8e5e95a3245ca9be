"""The render process's connection stays blocking whatever the socket module's default timeout
is: rospy sets one (60 s) from its own threads, and a socket pair made then is non-blocking at
the OS level; the render process's first recv with nothing to read then raised BlockingIOError
and the simulator died at start (clock.test, 2026-12-18)."""
import socket
import time

from ur5e_pybullet.camera import CameraIntrinsics
from ur5e_pybullet.render import ProcessRenderer

URDF = ('<robot name="r"><link name="base"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>'
        '</link></robot>')


def test_a_render_process_made_under_a_default_socket_timeout_waits_for_work():
    old = socket.getdefaulttimeout()
    socket.setdefaulttimeout(60.0)
    try:
        r = ProcessRenderer(URDF, CameraIntrinsics(64, 48, 50.0, 50.0, 32.0, 24.0), workers=1)
    finally:
        socket.setdefaulttimeout(old)
    try:
        (w,) = r._workers
        time.sleep(1.0)  # the process waits in recv with nothing to read
        assert w.proc.poll() is None, f"the render process died waiting for work (exit code {w.proc.returncode})"
        r.remove_body(12345)  # and still takes work
        time.sleep(0.3)
        assert w.proc.poll() is None
    finally:
        r.close()
    assert w.proc.poll() == 0
