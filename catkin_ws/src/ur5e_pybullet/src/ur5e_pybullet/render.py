"""Where camera frames are rendered: in the physics process, or in a render process.

PyBullet's CPU renderer costs ~40-60 ms for a 640x480 frame of the station (the cost grows with
the pixels drawn), which at 15 Hz is most of one core. :class:`ProcessRenderer` renders in a
second process holding a visual mirror of the world: at each frame the physics process sends
the state (joint positions, bottle poses, camera pose) captured at the frame's sim time, and the
mirror renders exactly that state. Physics and rendering then run on separate cores.

Either way a frame is *stamped* with the sim time of the state it shows, and the bridge
publishes it a fixed sim-time latency later (the camera's latency, a parameter): whether the
image was ready early or the simulator had to wait for it, every node sees the same timing.
"""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import traceback
from multiprocessing.connection import Connection
from typing import Dict, List, Optional, Tuple

import numpy as np

from .camera import CameraIntrinsics, Lighting, SimCamera
from .errors import SimError

# state of the world a frame shows: (robot joint positions {joint index: q},
# bottle COM poses {key: (pos, quat)}, camera optical pose (pos, quat))
Snapshot = Tuple[Dict[int, float], Dict[int, tuple], tuple]


class InProcessRenderer:
    """Renders with the physics client itself, at submit time."""

    def __init__(self, camera: SimCamera):
        self.camera = camera
        self._done: Dict[int, np.ndarray] = {}
        self.last_render_s = 0.0

    def add_body(self, key, urdf, color):  # the physics world already has it
        pass

    def remove_body(self, key):
        pass

    def set_lighting(self, lighting: Lighting):
        self.camera.lighting = lighting

    def submit(self, seq: int, snapshot: Snapshot):
        import time

        t0 = time.perf_counter()
        self._done[seq] = self.camera.render(*snapshot[2])
        self.last_render_s = time.perf_counter() - t0

    def wait(self, seq: int, timeout: float = 10.0) -> np.ndarray:
        return self._done.pop(seq)

    def close(self):
        pass


def _worker(conn, init):
    """Render process main loop: a mirror of the world's visuals."""
    import time

    import pybullet as pb

    from ur5e_motion.pybullet_model import LoadedBody

    try:
        cid = pb.connect(pb.DIRECT)
        robot = LoadedBody(cid, init["urdf"], fixed_base=True)
        cam = SimCamera(pb, cid, init["camera"], noise_sigma=init["noise"], seed=init["seed"],
                        lighting=init["lighting"])
        bodies: Dict[int, int] = {}
        models: Dict[int, str] = {}        # body -> its URDF text
        pool: Dict[str, List[int]] = {}    # URDF text -> parked bodies (reused: see bottles.py)
        conn.send(("ready", None))
    except Exception:
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            break
        kind = msg[0]
        try:
            if kind == "frame":
                _, seq, (joints, poses, cam_pose) = msg
                t0 = time.perf_counter()
                for j, q in joints.items():
                    pb.resetJointState(robot.id, j, q, physicsClientId=cid)
                for key, (p, q) in poses.items():
                    b = bodies.get(key)
                    if b is not None:
                        pb.resetBasePositionAndOrientation(b, p, q, physicsClientId=cid)
                img = cam.render(*cam_pose)
                conn.send(("frame", (seq, img, time.perf_counter() - t0)))
            elif kind == "add":
                _, key, urdf, color = msg
                if pool.get(urdf):
                    b = pool[urdf].pop()
                else:
                    b = LoadedBody(cid, urdf, fixed_base=False).id  # as the physics (no merge: bottles.py)
                    models[b] = urdf
                if color is not None:
                    for vs in pb.getVisualShapeData(b, physicsClientId=cid):
                        pb.changeVisualShape(b, vs[1], rgbaColor=list(color), physicsClientId=cid)
                bodies[key] = b
            elif kind == "remove":
                b = bodies.pop(msg[1], None)
                if b is not None:  # parked out of sight, for the next bottle of its model
                    pb.resetBasePositionAndOrientation(b, [50.0, 50.0, -50.0], [0, 0, 0, 1], physicsClientId=cid)
                    pool.setdefault(models[b], []).append(b)
            elif kind == "lighting":
                cam.lighting = msg[1]
            elif kind == "quit":
                break
        except Exception:
            conn.send(("error", traceback.format_exc()))
    pb.disconnect(physicsClientId=cid)


class _Worker:
    """One render process: a fresh interpreter (not a fork of a process holding a physics client,
    and no re-import of the caller's __main__) talking over a socket pair."""

    def __init__(self, init: dict, start_timeout: float):
        ours, theirs = socket.socketpair()
        # blocking, whatever socket.getdefaulttimeout() says: rospy sets a default timeout of 60 s
        # (masterslave.py, before each requestTopic) from its own threads, and a socket made then
        # is non-blocking at the OS level; its fd, handed to Connection here and in the child, then
        # raised BlockingIOError on the first recv and killed the render process and the
        # simulator at start (clock.test, 2026-12-18)
        ours.setblocking(True)
        theirs.setblocking(True)
        self.conn = Connection(ours.detach())
        self.proc = subprocess.Popen([sys.executable, "-m", "ur5e_pybullet.render", str(theirs.fileno())],
                                     pass_fds=[theirs.fileno()], env=os.environ.copy())
        theirs.close()
        self.conn.send(init)
        if not self.conn.poll(start_timeout):
            self.close()
            raise SimError("render process did not start")
        kind, info = self.conn.recv()
        if kind != "ready":
            self.close()
            raise SimError(f"render process failed to start:\n{info}")

    def close(self):
        try:
            self.conn.send(("quit",))
        except (OSError, ValueError):
            pass
        try:
            self.proc.wait(timeout=3.0)
        except subprocess.TimeoutExpired:
            self.proc.terminate()
        self.conn.close()


class ProcessRenderer:
    """Renders in child processes (see module docstring); frames go to the workers in turn, so
    with two workers two frames can be rendered at once (a frame's latency is longer than the
    frame period).

    Args:
        urdf: the station URDF with package:// URIs already resolved.
        camera, noise, seed, lighting: as :class:`SimCamera`.
        workers: number of render processes.
    """

    def __init__(self, urdf: str, camera: CameraIntrinsics, noise: float = 0.0, seed: int = 0,
                 lighting: Optional[Lighting] = None, workers: int = 2, start_timeout: float = 60.0):
        self._workers: List[_Worker] = []
        try:
            for k in range(max(1, int(workers))):
                init = dict(urdf=urdf, camera=camera, noise=noise, seed=seed + 7919 * k,
                            lighting=lighting or Lighting())
                self._workers.append(_Worker(init, start_timeout))
        except Exception:
            self.close()
            raise
        self._done: Dict[int, np.ndarray] = {}
        self._owner: Dict[int, _Worker] = {}
        self.last_render_s = 0.0

    def _broadcast(self, msg):
        for w in self._workers:
            w.conn.send(msg)

    def add_body(self, key: int, urdf: str, color):
        self._broadcast(("add", key, urdf, None if color is None else tuple(color)))

    def remove_body(self, key: int):
        self._broadcast(("remove", key))

    def set_lighting(self, lighting: Lighting):
        self._broadcast(("lighting", lighting))

    def submit(self, seq: int, snapshot: Snapshot):
        w = self._workers[seq % len(self._workers)]
        self._owner[seq] = w
        w.conn.send(("frame", seq, snapshot))

    def _receive(self, w: _Worker, timeout: Optional[float]) -> bool:
        if not w.conn.poll(timeout):
            return False
        kind, payload = w.conn.recv()
        if kind == "error":
            raise SimError(f"render process error:\n{payload}")
        seq, img, dt = payload
        self._done[seq] = img
        self.last_render_s = dt
        return True

    def wait(self, seq: int, timeout: float = 10.0) -> np.ndarray:
        w = self._owner.pop(seq)
        while seq not in self._done:
            if w.proc.poll() is not None:
                raise SimError(f"render process died (exit code {w.proc.returncode})")
            if not self._receive(w, timeout):
                raise SimError(f"render process gave no frame within {timeout} s")
        return self._done.pop(seq)

    def close(self):
        for w in self._workers:
            w.close()


if __name__ == "__main__":  # the render process: python -m ur5e_pybullet.render <socket fd>
    _c = Connection(int(sys.argv[1]))
    _worker(_c, _c.recv())
