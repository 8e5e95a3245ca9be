# A curved belt (radius 0.6 m) turning towards the robot.
seed: 4
duration: 300
belt: {speed: 0.10, shape: arc, radius: 0.6, length: 1.6}
bottles: {spacing: 0.08, lateral_jitter: 0.01}
pick: {mode: auto, strategy: wait}
