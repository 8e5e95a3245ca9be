# Issue 9's comparison: belt at 0.30 m/s, strategy wait (wait: the original's timed close at the
# predicted point; follow: match the bottle's velocity and grasp moving with it).
seed: 5
duration: 300
belt: {speed: 0.30}
bottles: {spacing: 0.10, lateral_jitter: 0.02}
pick: {mode: auto, strategy: wait}
