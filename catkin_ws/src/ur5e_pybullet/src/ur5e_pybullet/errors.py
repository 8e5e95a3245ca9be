"""Exceptions of ur5e_pybullet."""
from ur5e_motion.errors import ModelError as _MotionModelError


class SimError(Exception):
    """Base class of every error this package raises on purpose."""


class ModelError(SimError, _MotionModelError):
    """A model the simulator cannot load or use. URDF loading itself is ur5e_motion's
    (pybullet_model.py, shared with the collision model), whose ModelError this also is."""


class TrajectoryError(SimError, ValueError):
    """A joint trajectory goal is invalid. ``code`` is a FollowJointTrajectory error code."""

    INVALID_GOAL = -1
    INVALID_JOINTS = -2
    OLD_HEADER_TIMESTAMP = -3

    def __init__(self, message: str, code: int = INVALID_GOAL):
        super().__init__(message)
        self.code = code
