# follow_0.30.yaml with each follow corrected in flight from the wrist camera (see
# follow_0.50_corrected.yaml and docs/controller.md).
seed: 5
duration: 300
belt: {speed: 0.30}
bottles: {spacing: 0.10, lateral_jitter: 0.02}
pick: {mode: auto, strategy: follow, follow_correction: true}
