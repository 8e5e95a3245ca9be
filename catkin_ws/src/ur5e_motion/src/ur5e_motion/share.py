"""Where a package's data lives: its share directory, found by rospkg (ROS-free otherwise).

In a devel space or the source tree that is the package's source folder; in an install space it
is ``share/<pkg>``, where the CMakeLists' ``install(DIRECTORY ...)`` puts every folder a node or
launch file reads. Code never finds data relative to ``__file__``: after an install, a module
lives in ``lib/python3/dist-packages``, far from its package's data (STYLE 17)."""
from __future__ import annotations

import functools
import os

from .errors import MotionError


@functools.lru_cache(maxsize=None)
def package_dir(pkg: str) -> str:
    """The share (or source) directory of ROS package `pkg`; MotionError when the workspace is
    not sourced or the package is not in it."""
    import rospkg

    try:
        return rospkg.RosPack().get_path(pkg)
    except rospkg.ResourceNotFound as e:
        raise MotionError(f"ROS package {pkg!r} not found on ROS_PACKAGE_PATH "
                          f"({os.environ.get('ROS_PACKAGE_PATH', 'unset')}): source the workspace "
                          "(scripts/env.sh, or an install space's setup.bash)") from e


def share(pkg: str, *rel: str) -> str:
    """A file or folder of package `pkg`'s share directory (it need not exist)."""
    return os.path.join(package_dir(pkg), *rel)
