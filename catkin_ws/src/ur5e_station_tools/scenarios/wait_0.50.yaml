# Issue 9's comparison: belt at 0.50 m/s, strategy wait (wait: the original's timed close at the
# predicted point; follow: match the bottle's velocity and grasp moving with it). The same
# station as follow_0.50.yaml (the camera turned 15 degrees upstream, 30 Hz): only the strategy differs.
seed: 5
duration: 300
belt: {speed: 0.50}
camera: {rate: 30}
bottles: {spacing: 0.10, lateral_jitter: 0.02}
pick: {mode: auto, strategy: wait, home_joints: [1.5051, -1.5092, 1.1449, -1.1889, -1.3096, -1.6388]}
