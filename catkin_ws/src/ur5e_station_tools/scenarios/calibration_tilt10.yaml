# The camera mounted 10 degrees off what the shipped calibration says (camera.mount_tilt_deg: the
# mount itself, in the URDF and the simulator; the calibration is the shipped one): the check at
# start fails, the station recalibrates the hand-eye by itself, checks again and picks
# (issue 23: success >= 0.95 after the automatic recalibration).
seed: 1
duration: 300
belt: {speed: 0.10}
bottles: {spacing: 0.05, lateral_jitter: 0.02}
camera: {mount_tilt_deg: 10}
pick: {mode: auto, strategy: wait}
calibration: {check_at_start: true, recalibrate: true}
