"""The lip data set generator: rendered wrist-camera images of bottles on the belt, labelled from
the simulator's geometry, in YOLO layout (ROS-free; runs the PyBullet station core in-process).

Every image is a fresh random scene: bottles (sizes, colours, positions, turns) standing on the
belt, the belt's texture, the light, the camera's viewpoint (height above the lips, tilt,
direction), its lens (focal length, principal point, distortion), sensor noise and sometimes a
little motion blur. The wrist camera gets to its viewpoint the real way: the arm is put there by
IK, so the gripper and the arm are where they would be. Each bottle's lip rim is projected
through the same camera model; ray tests from the camera against the rendered world decide what
is occluded; lips whose centre is outside the image or hidden, or with less than half of their
rim visible, get no label; those partly in view are recorded as "ignore" boxes in the meta file
(neither targets nor background, in training and in scoring, as VOC's "difficult" objects).

Layout (the one YOLOv8 reads):
    <root>/data.yaml
    <root>/images/{train,val,test}/<name>.jpg
    <root>/labels/{train,val,test}/<name>.txt     class x_center y_center width height (normalized)
    <root>/meta/{train,val,test}/<name>.json      exact lip centres (pixels) and the scene's conditions

Splits: `train` and `val` share the training conditions; `test` is held out with conditions absent
from training: bottle colours from a hue band never used in training, lighting outside the
training ranges (the light's elevation from a band that training's brackets, as the hues; its
ambient and diffuse shares outside training's), and the camera tilted 10 to 15 degrees (training:
up to 10).
"""
from __future__ import annotations

import colorsys
import json
import math
import os
from dataclasses import asdict, dataclass, replace
from typing import Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np
import pybullet as pb

from ur5e_controller.detection.labels import lip_label, rim_points, write_data_yaml, write_yolo

# the hue band kept out of training (greens to cyans), used only by the held-out test split
HELD_OUT_HUES = (0.38, 0.52)


@dataclass
class SplitConditions:
    """Ranges a split draws from."""

    tilt_deg: Tuple[float, float] = (0.0, 10.0)
    height: Tuple[float, float] = (0.18, 0.45)       # camera above the lip plane (m)
    ambient: Tuple[float, float] = (0.40, 0.70)
    diffuse: Tuple[float, float] = (0.30, 0.60)
    # the light's elevation above the horizon, drawn from these bands (one draw, uniform over their
    # total length); training's bracket the held-out band, as the hues do: grazing light (5-15) and
    # light from high up (35-90), never 15-35
    light_elevation_deg: Tuple[Tuple[float, float], ...] = ((5.0, 15.0), (35.0, 90.0))
    held_out_colours: bool = False
    noise_sigma: Tuple[float, float] = (0.0, 4.0)
    blur_prob: float = 0.25
    # hard negatives: views that take in the station around the belt (the calibration table and its
    # boards, the platform, the bin), whose markers and edges a detector must not take for lips
    wide_prob: float = 0.30         # the look-at point up to wide_lateral off the belt's centre line
    wide_lateral: float = 0.30
    home_prob: float = 0.15         # the station's own observation pose (the arm at home)


TRAIN = SplitConditions()
TEST = SplitConditions(tilt_deg=(10.0, 15.0), ambient=(0.22, 0.36), diffuse=(0.55, 0.80),
                       light_elevation_deg=((15.0, 35.0),), held_out_colours=True)


# what the held-out split holds out, by name: the SplitConditions fields of each factor. Putting one
# back to training's (held_out_conditions, make_dataset --test-like-training) measures what it costs.
HELD_OUT_FACTORS = {
    "elevation": ("light_elevation_deg",),
    "light": ("ambient", "diffuse"),
    "tilt": ("tilt_deg",),
    "colours": ("held_out_colours",),
}


def held_out_conditions(like_training: Sequence[str] = ()) -> SplitConditions:
    """The held-out split's conditions with the named factors (HELD_OUT_FACTORS) put back to
    training's. Every draw but the colours' takes the same random numbers either way, so with the
    same seed the scenes are the same but for the factors put back; training's colours are drawn
    by rejection, so with them the scenes differ after the first bottle."""
    unknown = sorted(set(like_training) - set(HELD_OUT_FACTORS))
    if unknown:
        raise ValueError(f"unknown held-out factors {unknown}; known: {sorted(HELD_OUT_FACTORS)}")
    return replace(TEST, **{f: getattr(TRAIN, f) for k in like_training for f in HELD_OUT_FACTORS[k]})


def uniform_bands(rng: np.random.Generator, bands: Sequence[Tuple[float, float]]) -> float:
    """A value uniform over the union of disjoint bands [lo, hi] (one draw of rng, so the draws
    after it do not depend on the bands)."""
    bands = [(float(lo), float(hi)) for lo, hi in bands]
    if not bands or any(not hi > lo for lo, hi in bands):
        raise ValueError(f"bands must be (lo, hi) with hi > lo, got {bands!r}")
    x = rng.uniform(0.0, sum(hi - lo for lo, hi in bands))
    for lo, hi in bands:
        if x <= hi - lo:
            return lo + x
        x -= hi - lo
    return bands[-1][1]


def _colour(rng: np.random.Generator, held_out: bool) -> Tuple[float, float, float, float]:
    if held_out:
        h = rng.uniform(*HELD_OUT_HUES)
    else:
        while True:
            h = rng.uniform(0.0, 1.0)
            if not HELD_OUT_HUES[0] <= h <= HELD_OUT_HUES[1]:
                break
    s = rng.uniform(0.35, 1.0)
    v = rng.uniform(0.30, 1.0)
    if not held_out and rng.uniform() < 0.12:  # some white / grey / dark bottles
        s = rng.uniform(0.0, 0.15)
    return (*colorsys.hsv_to_rgb(h, s, v), 1.0)


def _texture(rng: np.random.Generator, path: str) -> str:
    """A random dark belt texture (noise, stripes or checks) written to `path`."""
    n = 256
    base = rng.uniform(15, 70)
    kind = rng.integers(3)
    img = np.full((n, n), base, np.float32)
    if kind == 0:
        img += rng.normal(0, rng.uniform(3, 14), (n, n))
    elif kind == 1:
        period = rng.integers(6, 40)
        img += (np.arange(n)[:, None] % period < period // 2) * rng.uniform(5, 25)
        img += rng.normal(0, 3, (n, n))
    else:
        period = rng.integers(8, 48)
        ii, jj = np.meshgrid(np.arange(n), np.arange(n))
        img += (((ii // period) + (jj // period)) % 2) * rng.uniform(5, 25)
        img += rng.normal(0, 3, (n, n))
    tint = rng.uniform(0.85, 1.15, 3)
    rgb = np.clip(img[..., None] * tint, 0, 255).astype(np.uint8)
    cv2.imwrite(path, rgb[..., ::-1])
    return path


def _look_at(cam: np.ndarray, target: np.ndarray, right_hint: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) of an optical frame at `cam` looking at `target`, x as close to right_hint."""
    z = target - cam
    z /= np.linalg.norm(z)
    x = right_hint - np.dot(right_hint, z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


class DatasetGenerator:
    """Renders labelled images of random scenes.

    Args:
        urdf: the station URDF; find_package: package resolver.
        width, height: image size. seed: random seed (the whole set is reproducible from it).
        renderer: "tiny" (TinyRenderer) or "egl" (OpenGL through PyBullet's eglRenderer plugin,
            as the simulator's `renderer`); where EGL does not draw, ValueError says why. With
            EGL the light's direction varies as with TinyRenderer, but not its ambient, diffuse
            and specular shares (EGL's own), which the training's colour augmentation covers.
    """

    def __init__(self, urdf: str, find_package, width: int = 640, height: int = 480, seed: int = 0,
                 workdir: Optional[str] = None, renderer: str = "tiny"):
        from model_spawner.bottle import BottleSpec, bottle_urdf
        from ur5e_motion.config import MotionConfig, PlanningLimits, default_paths
        from ur5e_motion.kinematics import UR5eKinematics
        from ur5e_pybullet.camera import CameraIntrinsics, Lighting, SimCamera
        from ur5e_pybullet.simulation import SimConfig, Simulation

        self._BottleSpec, self._bottle_urdf = BottleSpec, bottle_urdf
        self._CameraIntrinsics, self._Lighting, self._SimCamera = CameraIntrinsics, Lighting, SimCamera
        self.rng = np.random.default_rng(seed)
        self.width, self.height = width, height
        P = default_paths()
        cfg = MotionConfig.from_yaml(P["motion"], P["gripper"])
        self.home = cfg.home_joints
        self.sim = Simulation(SimConfig(urdf=urdf, find_package=find_package, initial_joints=list(self.home),
                                        camera_enabled=False, render_process=False, belt_speed=0.0,
                                        renderer=renderer))
        if self.sim.why_not_egl:
            self.sim.close()
            raise ValueError(f"the EGL renderer does not draw here: {self.sim.why_not_egl}")
        self.renderer = self.sim.image_renderer
        self.cid = self.sim.client
        self.limits = PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"])
        # tool0 -> camera_optical_frame (the nominal mount), read off the loaded URDF
        T_tool = self.sim.robot.link_transform("tool0")
        T_cam = self.sim.robot.link_transform("camera_optical_frame")
        self.T_tool_cam = np.linalg.inv(T_tool) @ T_cam
        self.kin = UR5eKinematics.from_yaml(P["kinematics"], tool=self.T_tool_cam)
        T_bl = self.sim.robot.link_transform("base")
        self.T_base_world = np.linalg.inv(T_bl)
        self.belt = self.sim.belt_path
        self.belt_link = self.sim.robot.link("conveyor_belt_link")
        # the path position the camera looks at from the home (observation) pose
        T_home = np.linalg.inv(self.T_base_world) @ self.kin.fk(self.home)
        ray = T_home[:3, 2]
        lip_z = self.belt.top_z + 0.15
        hit = T_home[:3, 3] + ray * (lip_z - T_home[2, 3]) / ray[2]
        self._home_s = float(self.belt.locate(hit)[0])
        self.workdir = workdir or os.path.join(os.path.expanduser("~"), ".cache", "ur5e_lip_textures")
        os.makedirs(self.workdir, exist_ok=True)
        self._textures: List[int] = []
        self._cameras: Dict[int, object] = {}
        self._bottles: List = []

    @staticmethod
    def _pose(p, q) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)
        T[:3, 3] = p
        return T

    def close(self):
        self.sim.close()

    # ---------------------------------------------------------------- scene
    def _camera_model(self):
        """One of a few lenses (each needs its distortion maps computed once)."""
        k = int(self.rng.integers(8))
        if k not in self._cameras:
            r = np.random.default_rng(1000 + k)
            f = r.uniform(480, 640) * self.width / 640.0  # a 50-67 degree horizontal field of view
            D = [r.uniform(-0.2, 0.2), r.uniform(-0.05, 0.05), r.uniform(-0.002, 0.002), r.uniform(-0.002, 0.002), 0.0]
            if k == 0:
                D = [0.0] * 5
            intr = self._CameraIntrinsics(self.width, self.height, f * r.uniform(0.99, 1.01), f,
                                          (self.width - 1) / 2 + r.uniform(-8, 8), (self.height - 1) / 2 + r.uniform(-8, 8), D)
            self._cameras[k] = self._SimCamera(pb, self.cid, intr, renderer=self.renderer)
        return self._cameras[k]

    def _set_belt_texture(self):
        if len(self._textures) < 12:
            path = _texture(self.rng, os.path.join(self.workdir, f"belt_{len(self._textures)}.png"))
            self._textures.append(pb.loadTexture(path, physicsClientId=self.cid))
        if self.rng.uniform() < 0.2:  # plain rubber now and then
            g = self.rng.uniform(0.05, 0.3)
            pb.changeVisualShape(self.sim.robot.id, self.belt_link, rgbaColor=[g, g, g * 1.05, 1], textureUniqueId=-1,
                                 physicsClientId=self.cid)
        else:
            tex = self._textures[int(self.rng.integers(len(self._textures)))]
            pb.changeVisualShape(self.sim.robot.id, self.belt_link, rgbaColor=[1, 1, 1, 1], textureUniqueId=tex,
                                 physicsClientId=self.cid)

    def _clear_bottles(self):
        for b in list(self.sim.bottles.live()):
            self.sim.remove_bottle(b.id)
        self._bottles = []

    def _place_bottles(self, centre_s: float, cond: SplitConditions):
        """3..9 upright bottles around path position centre_s, not overlapping."""
        n = int(self.rng.integers(3, 10))
        placed: List[np.ndarray] = []
        for _ in range(n * 6):
            if len(placed) >= n:
                break
            spec = self._BottleSpec(
                body_radius=float(self.rng.choice([0.017, 0.02, 0.023])),
                body_height=float(self.rng.choice([0.09, 0.10, 0.11])),
                lip_radius=float(self.rng.choice([0.008, 0.009, 0.010, 0.011, 0.012])),
                neck_radius=0.008, neck_height=0.03)
            s = centre_s + self.rng.uniform(-0.32, 0.32)
            lat = self.rng.uniform(-0.11, 0.11)
            p = self.belt.point(s, lat)
            if any(np.linalg.norm(p[:2] - q[:2]) < 2 * spec.body_radius + 0.012 for q in placed):
                continue
            yaw = self.rng.uniform(-math.pi, math.pi)
            colour = _colour(self.rng, cond.held_out_colours)
            b = self.sim.spawn_bottle(self._bottle_urdf(spec), p + [0, 0, 0.0005],
                                      (0, 0, math.sin(yaw / 2), math.cos(yaw / 2)), color=colour,
                                      lip_diameter=spec.lip_diameter, height=spec.height)
            self._bottles.append((b, spec))
            placed.append(p)

    def _place_camera(self, cond: SplitConditions) -> Optional[float]:
        """Put the arm so the wrist camera looks at the belt from a random viewpoint; returns
        the path position it looks at, or None if the pose is out of reach."""
        u = self.rng.uniform()
        if u < cond.home_prob:
            self.sim.arm.reset(self.home)
            return self._home_s
        s = self.rng.uniform(-0.45, 0.45)
        lat = self.rng.uniform(-cond.wide_lateral, cond.wide_lateral) if u < cond.home_prob + cond.wide_prob \
            else self.rng.uniform(-0.06, 0.06)
        target = self.belt.point(s, lat)
        target[2] += 0.15  # about the lips' height
        tilt = math.radians(self.rng.uniform(*cond.tilt_deg))
        az = self.rng.uniform(-math.pi, math.pi)
        h = self.rng.uniform(*cond.height)
        d = np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)])
        cam = target + h / max(math.cos(tilt), 0.3) * d
        yaw = math.radians(self.rng.uniform(-25, 25))
        R = _look_at(cam, target, np.array([-math.cos(yaw), -math.sin(yaw), 0.0]))
        T_w_cam = np.eye(4)
        T_w_cam[:3, :3], T_w_cam[:3, 3] = R, cam
        try:
            q = self.kin.ik_best(self.T_base_world @ T_w_cam, self.home, self.limits)
        except Exception:
            return None
        self.sim.arm.reset(q)
        return s

    def _lighting(self, cond: SplitConditions):
        el = math.radians(uniform_bands(self.rng, cond.light_elevation_deg))
        az = self.rng.uniform(-math.pi, math.pi)
        tint = self.rng.uniform(0.9, 1.0, 3)
        return self._Lighting(direction=(math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)),
                              color=tuple(tint), ambient=self.rng.uniform(*cond.ambient),
                              diffuse=self.rng.uniform(*cond.diffuse), specular=self.rng.uniform(0.0, 0.3))

    # ---------------------------------------------------------------- one image
    def sample(self, cond: SplitConditions):
        """(image (h, w, 3) RGB uint8, labels, meta dict) of a fresh random scene."""
        for _ in range(50):
            self._clear_bottles()
            s = self._place_camera(cond)
            if s is not None:
                break
        else:
            raise RuntimeError("no reachable camera viewpoint found")
        self._set_belt_texture()
        self._place_bottles(s, cond)
        for _ in range(3):  # let contacts settle a little, then read the truth
            self.sim.step()
        self.sim.update_bottles()
        camera = self._camera_model()
        camera.lighting = self._lighting(cond)
        camera.noise_sigma = self.rng.uniform(*cond.noise_sigma)
        p_cam, q_cam = self.sim.true_camera_pose()
        img = camera.render(p_cam, q_cam)
        blur = 0
        if self.rng.uniform() < cond.blur_prob:
            blur = int(self.rng.integers(3, 8))
            k = np.zeros((blur, blur), np.float32)
            k[blur // 2, :] = 1.0 / blur  # along the image's x: the belt's direction at home
            img = cv2.filter2D(img, -1, k)
        T_w_cam = self._pose(p_cam, q_cam)
        T_cam_w = np.linalg.inv(T_w_cam)
        intr = camera.true
        labels, centres, ignore = [], [], []
        for b, spec in self._bottles:
            if b.removed or b.state != 0:  # ON_BELT only
                continue
            R_b = np.array(pb.getMatrixFromQuaternion(b.last_pose[1])).reshape(3, 3)
            lip_w = np.array(b.last_lip)
            rim_w = rim_points(lip_w, R_b[:, 2], spec.lip_radius)
            occl = self._occluded(np.vstack([rim_w, lip_w[None]]), np.array(p_cam), b.body)
            c = (T_cam_w @ np.r_[lip_w, 1.0])[:3]
            ax = T_cam_w[:3, :3] @ R_b[:, 2]
            lab = lip_label(c, ax, spec.lip_radius, intr.K, intr.D, self.width, self.height, occl)
            if lab is not None:
                labels.append(lab)
                centres.append({"u": lab.center[0], "v": lab.center[1], "visible": lab.visible,
                                "truncated": lab.truncated, "lip_radius": spec.lip_radius})
                continue
            # a lip partly in view that gets no label (centre hidden or outside, or most of the rim
            # hidden): neither a target nor a background; training and scoring ignore it
            part = lip_label(c, ax, spec.lip_radius, intr.K, intr.D, self.width, self.height, None, min_visible=0.0)
            if part is None:
                part = self._partial_box(c, ax, spec.lip_radius, intr)
            if part is not None:
                ignore.append(list(part.box) if hasattr(part, "box") else part)
        meta = {"centres": centres, "ignore": ignore, "camera": {"fx": intr.fx, "fy": intr.fy, "cx": intr.cx, "cy": intr.cy,
                                               "D": intr.D.tolist()},
                "noise_sigma": camera.noise_sigma, "blur_px": blur, "lighting": asdict(camera.lighting),
                "renderer": self.renderer,
                "camera_height": float(np.dot(T_w_cam[:3, 3] - np.r_[0, 0, self.belt.top_z + 0.15], [0, 0, 1])),
                "tilt_deg": float(math.degrees(math.acos(min(1.0, -T_w_cam[2, 2]))))}
        return img, labels, meta

    def _partial_box(self, c, ax, radius, intr):
        """Clipped image box of the part of a lip's rim inside the image, or None."""
        from ur5e_controller.detection.labels import in_lens, project

        rim = rim_points(c, ax, radius)
        if np.any(rim[:, 2] <= 0.01):
            return None
        uv = project(rim, intr.K, intr.D)
        inside = (uv[:, 0] >= -0.5) & (uv[:, 0] <= self.width - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] <= self.height - 0.5)
        inside &= in_lens(rim, intr.D)
        if not inside.any():
            return None
        lo, hi = uv[inside].min(axis=0) + 0.5, uv[inside].max(axis=0) + 0.5
        return [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])]

    def _occluded(self, points_w: np.ndarray, cam: np.ndarray, body: int) -> np.ndarray:
        """True where the ray from the camera to the point first hits something else than `body`
        (rays stop 2 mm short of the point, so a point on the lip's own surface counts as seen)."""
        d = points_w - cam
        ends = cam + d * (1.0 - 0.002 / np.linalg.norm(d, axis=1))[:, None]
        hits = pb.rayTestBatch([cam.tolist()] * len(points_w), ends.tolist(), physicsClientId=self.cid)
        return np.array([h[0] not in (-1, body) for h in hits])

    # ---------------------------------------------------------------- a whole set
    def write(self, root: str, counts: Dict[str, int], progress=None,
              test: Optional[SplitConditions] = None, mix_with: Optional["DatasetGenerator"] = None) -> dict:
        """Write `counts` images per split into the YOLO layout; returns a summary. The test split
        is drawn with `test` (default TEST), the others with TRAIN. `mix_with`: another generator
        (the other renderer) that draws every other image of each split (meta's `renderer` says
        which drew an image)."""
        summary = {}
        gens = [self] if mix_with is None else [self, mix_with]
        for split, n in counts.items():
            cond = (test or TEST) if split == "test" else TRAIN
            for sub in ("images", "labels", "meta"):
                os.makedirs(os.path.join(root, sub, split), exist_ok=True)
            nlab = 0
            for i in range(n):
                img, labels, meta = gens[i % len(gens)].sample(cond)
                name = f"{split}_{i:05d}"
                cv2.imwrite(os.path.join(root, "images", split, name + ".jpg"), img[..., ::-1],
                            [cv2.IMWRITE_JPEG_QUALITY, 95])
                write_yolo(os.path.join(root, "labels", split, name + ".txt"), labels, self.width, self.height)
                with open(os.path.join(root, "meta", split, name + ".json"), "w") as f:
                    json.dump(meta, f)
                nlab += len(labels)
                if progress is not None:
                    progress(split, i + 1, n)
            summary[split] = {"images": n, "lips": nlab}
        write_data_yaml(root)
        return summary
