# The belt speeds up and slows down during the run.
seed: 5
duration: 240
belt: {speed: 0.08, speed_changes: [[60, 0.14], [150, 0.06]]}
bottles: {spacing: 0.06}
pick: {mode: auto, strategy: wait}
