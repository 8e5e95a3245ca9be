"""Exceptions of ur5e_pybullet."""


class SimError(Exception):
    """Base class of every error this package raises on purpose."""


class ModelError(SimError):
    """A URDF/model could not be loaded or lacks something the simulator needs."""


class TrajectoryError(SimError, ValueError):
    """A joint trajectory goal is invalid. ``code`` is a FollowJointTrajectory error code."""

    INVALID_GOAL = -1
    INVALID_JOINTS = -2
    OLD_HEADER_TIMESTAMP = -3

    def __init__(self, message: str, code: int = INVALID_GOAL):
        super().__init__(message)
        self.code = code
