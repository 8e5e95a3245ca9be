"""Exceptions of ur5e_motion: one base class, specific subclasses for what callers handle."""


class MotionError(Exception):
    """Base class of every error this package raises on purpose."""


class KinematicsError(MotionError):
    """A kinematics problem: bad input or a pose the arm cannot take."""


class UnreachableError(KinematicsError):
    """No joint solution reaches the pose (out of reach, or outside the joint limits)."""


class ModelError(MotionError, ValueError):
    """A URDF/model could not be loaded or lacks something the caller needs (pybullet_model.py)."""
