# Twice the original's belt speed with its 5 cm spacing, grasping while following the bottle
# (compare fast_0.20.yaml, the same belt with the original's waiting grasp).
seed: 2
duration: 420
belt: {speed: 0.20}
bottles: {spacing: 0.05, lateral_jitter: 0.02}
pick: {mode: auto, strategy: follow}
