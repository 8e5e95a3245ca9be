# Issue 24: an arc belt (radius 0.6 m, 1.6 m long, 6 cm spacing) at 0.10 m/s with the defaults:
# the controller finds the curve in the tracks' paths and predicts along it (prediction auto).
seed: 4
duration: 300
belt: {speed: 0.10, shape: arc, radius: 0.6, length: 1.6}
bottles: {spacing: 0.06, lateral_jitter: 0.01}
