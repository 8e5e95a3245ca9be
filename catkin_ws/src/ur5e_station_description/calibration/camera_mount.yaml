# Hand-eye calibration of the wrist camera (ur5e_calibration); published by station.launch as the camera's TF.
parent_frame: tool0
child_frame: camera_optical_frame_calibrated
translation:
  x: -0.002433924548616755
  y: -0.07310557597236295
  z: 0.10181523485295443
rotation:
  x: -0.0018028268636053565
  y: -0.01123214286283551
  z: -0.7038922888963858
  w: 0.7102156252957378
rpy:
- 0.013254300381789541
- -0.018493532734976226
- -1.5619757349135706
method: tsai+reprojection
board_spread_mm: 0.20482878886332656
board_spread_deg: 0.12287510515124533
