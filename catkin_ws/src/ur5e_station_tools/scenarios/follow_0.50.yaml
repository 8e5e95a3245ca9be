# Issue 9's comparison: belt at 0.50 m/s, strategy follow (wait: the original's timed close at the
# predicted point; follow: match the bottle's velocity and grasp moving with it).
# At 0.5 m/s the follow must be planned while the bottle is still upstream of the straight-down
# view (the latest bottle x at planning time is about -0.24 m, motion.yaml's follow section; that
# view sees the belt's centre line at x = -0.39 .. -0.05 and the tracks need frames first): the
# observation pose turns the camera 15 degrees upstream about world y, where it is
# (`scripts/observation_pose --tilt-deg 15`: it then sees x = -0.52 .. -0.14).
seed: 5
duration: 300
belt: {speed: 0.50}
camera: {rate: 30}   # 15 Hz: a bottle crosses the view in 0.75 s, too few frames before it must be planned
bottles: {spacing: 0.10, lateral_jitter: 0.02}
pick: {mode: auto, strategy: follow, home_joints: [1.5051, -1.5092, 1.1449, -1.1889, -1.3096, -1.6388]}
