"""From pixels to tracked bottles (ROS-free core): reconstruction on the lip plane, two trackers
behind one interface, the belt velocity from the tracks alone, and prediction.

    from ur5e_controller.tracking import CameraModel, MotionTracker, ConstantVelocityPredictor
    rec = camera.reconstruct(pixels, T_base_cam, lip_z)        # (N, 3) on the plane z = lip_z
    tracks = tracker.update(stamp, rec.valid_points(), camera.view_checker(T_base_cam))
    belt = tracker.belt_velocity(stamp)                         # velocity, speed +- std, valid
    predictor.update(tracker.tracks, belt, stamp)
    p = predictor.predict(track, horizon=2.0)                   # p.position, p.stamp, p.status

See docs/tracking.md.
"""
from .baseline import Object, OriginalTracker
from .belt_velocity import BeltVelocity, BeltVelocityEstimator
from .motion import PlanarMotion, register
from .prediction import (
    ArcPredictor,
    BeltMotionPredictor,
    ConstantVelocityPredictor,
    Prediction,
    Predictor,
    TrajectoryAnalogPredictor,
)
from .reconstruction import CameraModel, Reconstruction, reconstruct
from .tracker import MotionTracker
from .tracks import Observation, Track, Tracker, TrackingError

__all__ = [
    "ArcPredictor", "BeltMotionPredictor", "BeltVelocity", "BeltVelocityEstimator", "CameraModel",
    "ConstantVelocityPredictor", "MotionTracker", "Object", "Observation", "OriginalTracker", "PlanarMotion",
    "Prediction", "Predictor", "Reconstruction", "Track", "Tracker", "TrackingError", "TrajectoryAnalogPredictor",
    "reconstruct", "register",
]
