# The camera knocked on its mount mid-run (2 degrees about its own x axis at t = 120 s; the
# calibration is not told): the drift monitor (or the check every 60 s) catches it, no pick is
# sent on the bad calibration, the station recalibrates by itself, checks again and resumes
# (issue 23: at most one failed pick after the bump, success >= 0.95).
seed: 2
duration: 420
belt: {speed: 0.10}
bottles: {spacing: 0.05, lateral_jitter: 0.02}
pick: {mode: auto, strategy: wait}
calibration: {check_at_start: true, check_every_s: 60, recalibrate: true}
faults:
  camera_bump: [{t: 120, rpy_deg: [2.0, 0.0, 0.0]}]
