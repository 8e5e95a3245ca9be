# Issue 24: an arc belt of radius 0.6 m and the default 2.0 m length at 0.10 m/s with the defaults.
# It turns left, away from the robot (radius -0.6): turning right, towards it, a 2.0 m arc passes
# over the drop-off bin and is refused at launch (ur5e_pybullet layout_check.py).
seed: 6
duration: 300
belt: {speed: 0.10, shape: arc, radius: -0.6, length: 2.0}
bottles: {spacing: 0.06, lateral_jitter: 0.01}
