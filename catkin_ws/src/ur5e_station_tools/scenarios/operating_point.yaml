# The original's operating point for 15 sim-minutes: issue 26's picks-per-minute figure
# (>= 100 attempts in one run). The same belt, bottles, camera and gripper as default.yaml,
# another seed.
seed: 2
duration: 900            # sim seconds (>= 100 attempts at 12 picks a minute takes 500 s; 900 gives margin)
belt: {speed: 0.10, shape: straight, radius: 0.6, speed_changes: []}   # [[t, speed], ...]
bottles: {spacing: 0.05, lateral_jitter: 0.02, colors: random}
camera: {width: 640, height: 480, rate: 15, mount_tilt_deg: 0}
gripper: {closing_time: 0.85}
pick: {mode: auto, strategy: wait}
