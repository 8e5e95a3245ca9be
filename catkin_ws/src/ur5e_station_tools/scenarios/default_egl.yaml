# default.yaml drawn by EGL (OpenGL through PyBullet's eglRenderer plugin) instead of TinyRenderer:
# the station with the detector trained on both renderers (issue 26).
seed: 1
duration: 420            # sim seconds (>= 50 attempts at about 8 picks a minute)
belt: {speed: 0.10, shape: straight, radius: 0.6, speed_changes: []}   # [[t, speed], ...]
bottles: {spacing: 0.05, lateral_jitter: 0.02, colors: random}
camera: {width: 640, height: 480, rate: 15, mount_tilt_deg: 0, renderer: egl}
gripper: {closing_time: 0.85}
pick: {mode: auto, strategy: wait}
