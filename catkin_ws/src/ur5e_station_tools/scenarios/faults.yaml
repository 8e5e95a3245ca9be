# Every fault at the original's operating point (0.10 m/s), for a soak run: the station has to
# keep going, lose no bottle it could have picked, and say why it missed what it missed.
# Fault times are s after the run starts (the controller up), as belt.speed_changes; what each
# fault does: docs/simulation.md, "Faults".
seed: 1
duration: 420            # sim seconds
belt: {speed: 0.10, shape: straight, radius: 0.6, speed_changes: [[300, 0.13], [345, 0.10]]}   # a belt change mid-pick
bottles: {spacing: 0.05, lateral_jitter: 0.02, colors: random}
camera: {width: 640, height: 480, rate: 15, mount_tilt_deg: 0}
gripper: {closing_time: 0.85}
pick: {mode: auto, strategy: wait, resume_after_stop: 30}   # an operator resumes 30 s after a stop
faults:
  camera_latency: [{t: 0, latency: 0.05, jitter: 0.02}]       # the whole run: a slower, jittery camera link
  camera_dropout: [{t: 40, duration: 1.0}, {t: 130, duration: 3.0}, {t: 255, duration: 0.5}]
  gripper_slow: [{t: 60, duration: 60, factor: 1.3}]           # the full stroke 1.1 s instead of 0.85 s
  lighting: [{t: 150, duration: 60, ambient: 0.40, diffuse: 0.35, direction: [-0.3, 0.4, 1.0]}]
  nudge: [{t: 90, x: -0.30, dy: 0.03}, {t: 200, x: 0.0, dy: -0.03}, {t: 320, x: -0.30, dy: 0.04}]
  kill_detector: [110, 280]                                    # the lip detector crashes and respawns
  kill_movement: [70, 230]                                     # the movement server crashes during a pick or place
  kill_controller: [160, 390]                                  # the controller crashes during a pick or place
  topple: [{t: 175, x: -0.50}, {t: 365, x: -0.50, side: -1}]   # bottles knocked over upstream of the camera
