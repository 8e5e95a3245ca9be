"""Where camera frames are rendered: in the physics process, or in a render process.

PyBullet's CPU renderer costs ~40-60 ms for a 640x480 frame of the station (the cost grows with
the pixels drawn), which at 15 Hz is most of one core. :class:`ProcessRenderer` renders in a
second process holding a visual mirror of the world: at each frame the physics process sends
the state (joint positions, bottle poses, camera pose) captured at the frame's sim time, and the
mirror renders exactly that state. Physics and rendering then run on separate cores.

The renderer is TinyRenderer (PyBullet's CPU rasteriser) or OpenGL through PyBullet's
eglRenderer plugin ("egl"; on Mesa's llvmpipe without a GPU, one thread per render process), about
2.4 times less CPU per 640x480 frame of the station here (docs/experiments/2026-12-24-egl-renderer.md).
EGL draws with its own lighting terms; a lighting fault that changes more than the light's
direction is drawn by a TinyRenderer mirror in the same render process.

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
    """Renders with the physics client itself, at submit time (with EGL, the client had the
    plugin loaded at its start; a lighting fault then shows only its direction)."""

    def __init__(self, camera: SimCamera, why_not_egl: Optional[str] = None):
        self.camera = camera
        self._done: Dict[int, np.ndarray] = {}
        self.last_render_s = 0.0
        self.renderer = camera.renderer
        self.why_not_egl = why_not_egl
        self.frames_by_renderer: Dict[str, int] = {}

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
        self.frames_by_renderer[self.renderer] = self.frames_by_renderer.get(self.renderer, 0) + 1

    def wait(self, seq: int, timeout: float = 10.0) -> np.ndarray:
        return self._done.pop(seq)

    def close(self):
        pass


class _Mirror:
    """A visual copy of the world in its own PyBullet client: the station and the bottles, posed
    from each frame's snapshot, rendered by one renderer ("tiny" or "egl")."""

    def __init__(self, init: dict, renderer: str):
        import pybullet as pb

        from ur5e_motion.pybullet_model import LoadedBody

        from .camera import load_egl

        self.pb, self._LoadedBody = pb, LoadedBody
        self.cid = pb.connect(pb.DIRECT)
        # before any body; the parent handles this process's death if EGL cannot start (egl_probe)
        self.why_not_egl = load_egl(pb, self.cid, probe=False) if renderer == "egl" else None
        self.renderer = "tiny" if self.why_not_egl else renderer
        self.robot = LoadedBody(self.cid, init["urdf"], fixed_base=True)
        self.cam = SimCamera(pb, self.cid, init["camera"], noise_sigma=init["noise"], seed=init["seed"],
                             lighting=init["lighting"], renderer=self.renderer)
        self.bodies: Dict[int, int] = {}
        self.models: Dict[int, str] = {}        # body -> its URDF text
        self.pool: Dict[str, List[int]] = {}    # URDF text -> parked bodies (reused: see bottles.py)

    def add(self, key, urdf, color):
        pb, cid = self.pb, self.cid
        if self.pool.get(urdf):
            b = self.pool[urdf].pop()
        else:
            b = self._LoadedBody(cid, urdf, fixed_base=False).id  # as the physics (no merge: bottles.py)
            self.models[b] = urdf
        if color is not None:
            for vs in pb.getVisualShapeData(b, physicsClientId=cid):
                pb.changeVisualShape(b, vs[1], rgbaColor=list(color), physicsClientId=cid)
        self.bodies[key] = b

    def remove(self, key):
        b = self.bodies.pop(key, None)
        if b is not None:  # parked out of sight, for the next bottle of its model
            self.pb.resetBasePositionAndOrientation(b, [50.0, 50.0, -50.0], [0, 0, 0, 1], physicsClientId=self.cid)
            self.pool.setdefault(self.models[b], []).append(b)

    def render(self, snapshot) -> np.ndarray:
        pb, cid = self.pb, self.cid
        joints, poses, cam_pose = snapshot
        for j, q in joints.items():
            pb.resetJointState(self.robot.id, j, q, physicsClientId=cid)
        for key, (p, q) in poses.items():
            b = self.bodies.get(key)
            if b is not None:
                pb.resetBasePositionAndOrientation(b, p, q, physicsClientId=cid)
        return self.cam.render(*cam_pose)

    def close(self):
        self.pb.disconnect(physicsClientId=self.cid)


def _worker(conn, init):
    """Render process main loop: a mirror of the world's visuals. With the EGL renderer, a
    lighting that changes more than the light's direction (a lighting fault: EGL draws with its
    own ambient, diffuse and specular terms) is rendered by a second, TinyRenderer mirror, made
    when first needed, so the fault shows as the physics process asks."""
    import time

    try:
        main = _Mirror(init, init.get("renderer", "tiny"))
        conn.send(("ready", {"renderer": main.renderer, "why_not_egl": main.why_not_egl}))
    except Exception:
        conn.send(("error", traceback.format_exc()))
        return
    base_light = init["lighting"]
    light = base_light
    tiny: Optional[_Mirror] = None
    live: Dict[int, tuple] = {}    # key -> (urdf, color): what a mirror made later must hold
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            break
        kind = msg[0]
        try:
            if kind == "frame":
                _, seq, snapshot = msg
                t0 = time.perf_counter()
                m = main
                if main.renderer == "egl" and base_light.differs_beyond_direction(light):
                    if tiny is None:
                        tiny = _Mirror(dict(init, lighting=light), "tiny")
                        for key, (urdf, color) in live.items():
                            tiny.add(key, urdf, color)
                    m = tiny
                m.cam.lighting = light
                img = m.render(snapshot)
                conn.send(("frame", (seq, img, time.perf_counter() - t0, m.renderer)))
            elif kind == "add":
                _, key, urdf, color = msg
                live[key] = (urdf, color)
                for m in (main, tiny):
                    if m is not None:
                        m.add(key, urdf, color)
            elif kind == "remove":
                live.pop(msg[1], None)
                for m in (main, tiny):
                    if m is not None:
                        m.remove(msg[1])
            elif kind == "lighting":
                light = msg[1]
            elif kind == "quit":
                break
        except Exception:
            conn.send(("error", traceback.format_exc()))
    for m in (main, tiny):
        if m is not None:
            m.close()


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
        env = os.environ.copy()
        env.setdefault("LP_NUM_THREADS", "1")  # llvmpipe (EGL): one thread, this process's core
        self.proc = subprocess.Popen([sys.executable, "-m", "ur5e_pybullet.render", str(theirs.fileno())],
                                     pass_fds=[theirs.fileno()], env=env)
        theirs.close()
        self.conn.send(init)
        if not self.conn.poll(start_timeout):
            self.close()
            raise SimError("render process did not start")
        try:
            kind, info = self.conn.recv()
        except EOFError:  # the process ended (PyBullet's EGL plugin exits where EGL cannot start)
            self.proc.wait(timeout=10.0)
            self.conn.close()
            raise SimError(f"render process ended at its start (exit code {self.proc.returncode})") from None
        if kind != "ready":
            self.close()
            raise SimError(f"render process failed to start:\n{info}")
        self.renderer, self.why_not_egl = info["renderer"], info["why_not_egl"]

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
        renderer: "tiny" or "egl" (where EGL does not draw, the workers fall back to "tiny":
            `renderer` says what they use, `why_not_egl` why).
    """

    def __init__(self, urdf: str, camera: CameraIntrinsics, noise: float = 0.0, seed: int = 0,
                 lighting: Optional[Lighting] = None, workers: int = 2, start_timeout: float = 60.0,
                 renderer: str = "tiny"):
        self._workers: List[_Worker] = []
        why_not = None

        def start(k: int, r: str) -> _Worker:
            return _Worker(dict(urdf=urdf, camera=camera, noise=noise, seed=seed + 7919 * k,
                                lighting=lighting or Lighting(), renderer=r), start_timeout)
        try:
            for k in range(max(1, int(workers))):
                try:
                    w = start(k, renderer)
                except SimError as e:
                    if renderer != "egl":
                        raise
                    why_not = f"{e} with the EGL plugin loaded"
                    renderer = "tiny"  # this worker and the next
                    w = start(k, renderer)
                self._workers.append(w)
        except Exception:
            self.close()
            raise
        # every worker draws with the same renderer (a fallback applies to all)
        if renderer == "egl" and any(w.renderer != "egl" for w in self._workers):
            why_not = next(w.why_not_egl for w in self._workers if w.why_not_egl)
            for i, w in enumerate(self._workers):
                if w.renderer == "egl":
                    w.close()
                    self._workers[i] = start(i, "tiny")
        self.renderer = self._workers[0].renderer
        self.why_not_egl = why_not or self._workers[0].why_not_egl
        self.frames_by_renderer: Dict[str, int] = {}  # frames rendered, by the renderer that drew them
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
        seq, img, dt, renderer = payload
        self._done[seq] = img
        self.last_render_s = dt
        self.frames_by_renderer[renderer] = self.frames_by_renderer.get(renderer, 0) + 1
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
