# Issue 24: only the belt's speed is set; the strategy, the predictor and the observation pose
# are the controller's own choices from the belt it measures (pick.strategy, pick.prediction and
# pick.home_joints auto, the defaults), the camera at its default 15 Hz.
seed: 5
duration: 300
belt: {speed: 0.20}
