"""The bottle model: its sizes and its URDF (from urdf/bottle.urdf.xacro), ROS-free."""
from __future__ import annotations

import functools
import os
from dataclasses import asdict, dataclass, fields


def _default_xacro() -> str:
    """urdf/bottle.urdf.xacro of this package (its share directory, by rospkg)."""
    from ur5e_motion.share import share

    return share("model_spawner", "urdf", "bottle.urdf.xacro")


@dataclass(frozen=True)
class BottleSpec:
    """Bottle sizes in m and kg. Defaults: a 40 mm x 150 mm bottle with a 20 mm lip."""

    body_radius: float = 0.02
    body_height: float = 0.10
    shoulder_height: float = 0.015
    neck_radius: float = 0.009
    neck_height: float = 0.03
    lip_radius: float = 0.010
    lip_height: float = 0.005
    mass: float = 0.15
    com_height: float = 0.045

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or not v > 0:
                raise ValueError(f"bottle {f.name} must be a positive number, got {v!r}")
        if self.neck_radius > self.body_radius or self.lip_radius > self.body_radius:
            raise ValueError("bottle neck and lip must not be wider than its body")

    @property
    def height(self) -> float:
        """Bottom to the top of the lip (m)."""
        return self.body_height + self.shoulder_height + self.neck_height + self.lip_height

    @property
    def lip_diameter(self) -> float:
        return 2.0 * self.lip_radius

    @classmethod
    def from_dict(cls, d: dict) -> "BottleSpec":
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown bottle parameters {sorted(unknown)}; known: {sorted(names)}")
        return cls(**{k: float(v) for k, v in d.items()})


@functools.lru_cache(maxsize=64)
def bottle_urdf(spec: BottleSpec, rgba=(0.1, 0.5, 0.9, 1.0), xacro_file: str = "") -> str:
    """URDF text of a bottle of these sizes (xacro run in-process; cached per spec)."""
    import xacro  # ROS 1 xacro from PyPI (the venv's)

    mappings = {k: repr(float(v)) for k, v in asdict(spec).items()}
    mappings["rgba"] = " ".join(repr(float(c)) for c in rgba)
    doc = xacro.process_file(os.path.abspath(xacro_file or _default_xacro()), mappings=mappings)
    return doc.toprettyxml(indent="  ")


def cylinder_obj(segments: int = 48) -> str:
    """Wavefront OBJ text of meshes/cylinder.obj: a unit cylinder (radius 1, height 1, centred on
    the origin, axis z) whose caps have vertices and normals of their own, so that a renderer
    shades them flat (PyBullet's cylinder primitive shares its rim vertices between the caps and
    the side, and its interpolated normals shade the caps as if domed). The side has smooth
    radial normals. bottle.urdf.xacro scales it to each part; non-uniform scaling keeps these
    normals right (radial stays radial, up stays up). Regenerate the file with
    `python3 -c "from model_spawner.bottle import cylinder_obj; print(cylinder_obj(), end='')" > meshes/cylinder.obj`."""
    import math

    n = int(segments)
    if n < 3:
        raise ValueError("a cylinder mesh needs at least 3 segments")
    ring = [(math.cos(2 * math.pi * i / n), math.sin(2 * math.pi * i / n)) for i in range(n)]
    v = [(x, y, z) for z in (-0.5, 0.5) for x, y in ring]          # side: bottom 1..n, top n+1..2n
    vn = [(x, y, 0.0) for x, y in ring] + [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0)]
    up, down = n + 1, n + 2
    f = []
    for i in range(n):
        j = (i + 1) % n
        f.append(((i + 1, i + 1), (j + 1, j + 1), (n + j + 1, j + 1)))
        f.append(((i + 1, i + 1), (n + j + 1, j + 1), (n + i + 1, i + 1)))
    for z, nrm in ((0.5, up), (-0.5, down)):                       # caps: centre + own rim
        v.append((0.0, 0.0, z))
        c = len(v)
        v.extend((x, y, z) for x, y in ring)
        for i in range(n):
            a, b = c + 1 + i, c + 1 + (i + 1) % n
            tri = (c, a, b) if z > 0 else (c, b, a)                # counter-clockwise seen from outside
            f.append(tuple((t, nrm) for t in tri))
    out = ["# model_spawner: unit cylinder with flat caps (model_spawner.bottle.cylinder_obj)"]
    out += ["v %.6f %.6f %.6f" % p for p in v]
    out += ["vn %.6f %.6f %.6f" % p for p in vn]
    out += ["f " + " ".join("%d//%d" % q for q in t) for t in f]
    return "\n".join(out) + "\n"
