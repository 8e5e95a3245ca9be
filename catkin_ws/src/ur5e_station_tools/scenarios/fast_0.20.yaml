# Twice the original's belt speed, waiting grasp.
seed: 2
duration: 420
belt: {speed: 0.20}
bottles: {spacing: 0.05, lateral_jitter: 0.02}
pick: {mode: auto, strategy: wait}
