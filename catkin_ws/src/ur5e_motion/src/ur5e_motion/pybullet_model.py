"""Loading a URDF (the station's robot_description) into a PyBullet client (ROS-free): the
collision model's loader (collision.py), and the simulator's (the sim side uses this one).

PyBullet cannot resolve ``package://`` URIs and gives links without an ``<inertial>`` a mass of
1 kg; both are handled here: URIs are rewritten with a caller-supplied package resolver and
frame-only links (tool0, camera_optical_frame, ...) get a negligible inertial before loading.
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
from typing import Callable, Dict, List, Optional

import numpy as np
import pybullet as pb

from .errors import ModelError

_PKG_RE = re.compile(r"package://([^/\"']+)/")


def resolve_package_uris(urdf: str, find_package: Optional[Callable[[str], str]]) -> str:
    """Replace every package://pkg/ with the package's absolute path (file name form)."""
    if "package://" not in urdf:
        return urdf
    if find_package is None:
        raise ModelError("the URDF uses package:// URIs but no package resolver was given")

    def repl(m):
        try:
            return find_package(m.group(1)).rstrip("/") + "/"
        except Exception as e:  # rospkg raises its own ResourceNotFound
            raise ModelError(f"cannot resolve package://{m.group(1)}/ ({e})") from e

    return _PKG_RE.sub(repl, urdf)


def _parse(urdf: str) -> ET.Element:
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as e:
        raise ModelError(f"URDF is not valid XML: {e}") from e
    if root.tag != "robot":
        raise ModelError(f"URDF root element is <{root.tag}>, expected <robot>")
    return root


def frame_only_links(urdf: str) -> List[str]:
    """Names of links that have no <inertial> (pure frames)."""
    return [link.get("name") for link in _parse(urdf).findall("link") if link.find("inertial") is None]


def with_frame_inertials(urdf: str, mass: float = 1e-4) -> str:
    """The URDF with a negligible <inertial> in every frame-only link (PyBullet would give each
    of them 1 kg, and warn)."""
    root = _parse(urdf)
    changed = False
    for link in root.findall("link"):
        if link.find("inertial") is None:
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "mass", value=repr(mass))
            ET.SubElement(inertial, "inertia", ixx="1e-9", ixy="0", ixz="0", iyy="1e-9", iyz="0", izz="1e-9")
            changed = True
    return ET.tostring(root, encoding="unicode") if changed else urdf


@contextlib.contextmanager
def _quiet_c_stdout():
    """PyBullet's URDF importer prints per link when merging fixed links ("processing ...
    merge ..."), straight to file descriptor 1: silence it for the call."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class LoadedBody:
    """A multibody loaded from URDF text, with name -> index maps.

    Attributes:
        id: PyBullet body id.
        joints: joint name -> joint index; links: link name -> link index (the base link: -1).
    """

    def __init__(self, client: int, urdf: str, base_position=(0, 0, 0), base_orientation=(0, 0, 0, 1),
                 fixed_base: bool = True, find_package=None, flags: int = 0):
        self.client = client
        urdf = with_frame_inertials(resolve_package_uris(urdf, find_package))
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="ur5e_station_")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(urdf)
            quiet = _quiet_c_stdout() if flags & pb.URDF_MERGE_FIXED_LINKS else contextlib.nullcontext()
            try:
                with quiet:
                    self.id = pb.loadURDF(path, base_position, base_orientation, useFixedBase=fixed_base,
                                          flags=flags, physicsClientId=client)
            except pb.error as e:
                raise ModelError(f"PyBullet could not load the URDF: {e}") from e
        finally:
            os.unlink(path)
        self.joints: Dict[str, int] = {}
        self.links: Dict[str, int] = {pb.getBodyInfo(self.id, physicsClientId=client)[0].decode(): -1}
        self.joint_types: Dict[str, int] = {}
        for j in range(pb.getNumJoints(self.id, physicsClientId=client)):
            info = pb.getJointInfo(self.id, j, physicsClientId=client)
            self.joints[info[1].decode()] = j
            self.joint_types[info[1].decode()] = info[2]
            self.links[info[12].decode()] = j

    def joint(self, name: str) -> int:
        try:
            return self.joints[name]
        except KeyError:
            raise ModelError(f"the model has no joint '{name}'") from None

    def link(self, name: str) -> int:
        try:
            return self.links[name]
        except KeyError:
            raise ModelError(f"the model has no link '{name}'") from None

    def link_transform(self, name_or_index) -> np.ndarray:
        """(4, 4) pose of a link frame in the world (link_pose as a matrix)."""
        p, q = self.link_pose(name_or_index)
        T = np.eye(4)
        T[:3, :3] = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)
        T[:3, 3] = p
        return T

    def link_pose(self, name_or_index):
        """(position (3,), quaternion xyzw (4,)) of a link frame in the world."""
        idx = self.link(name_or_index) if isinstance(name_or_index, str) else name_or_index
        if idx < 0:
            p, q = pb.getBasePositionAndOrientation(self.id, physicsClientId=self.client)
            return p, q
        s = pb.getLinkState(self.id, idx, computeForwardKinematics=True, physicsClientId=self.client)
        return s[4], s[5]
