# Nominal (uncalibrated) wrist camera, camera_calibration_parsers format.
# A 60 degree horizontal field of view pinhole with the principal point at the image centre and
# no distortion: what a user knows from the lens data sheet before calibrating.
# Calibration (ur5e_calibration) writes the measured file the station uses instead.
image_width: 640
image_height: 480
camera_name: wrist_camera
camera_matrix:
  rows: 3
  cols: 3
  data: [554.2562584220407, 0, 319.5, 0, 554.2562584220407, 239.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0, 0, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [554.2562584220407, 0, 319.5, 0, 0, 554.2562584220407, 239.5, 0, 0, 0, 1, 0]
