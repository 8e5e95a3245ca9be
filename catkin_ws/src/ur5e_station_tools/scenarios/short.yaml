# A short run for the end-to-end test (a few picks).
seed: 3
duration: 60
belt: {speed: 0.10}
bottles: {spacing: 0.10, lateral_jitter: 0.01}
pick: {mode: auto, strategy: wait}
