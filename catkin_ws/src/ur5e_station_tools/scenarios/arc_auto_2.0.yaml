# Issue 24: an arc belt (radius 0.6 m, the default 2.0 m long, 8 cm spacing) at 0.10 m/s with the
# defaults: the controller finds the curve in the tracks' paths and predicts along it.
seed: 4
duration: 300
belt: {speed: 0.10, shape: arc, radius: 0.6, length: 2.0}
bottles: {spacing: 0.08, lateral_jitter: 0.01}
