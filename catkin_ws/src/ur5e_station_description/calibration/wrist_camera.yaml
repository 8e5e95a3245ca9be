image_width: 640
image_height: 480
camera_name: wrist_camera
camera_matrix:
  rows: 3
  cols: 3
  data:
  - 561.8494925877313
  - 0.0
  - 322.96523725273636
  - 0.0
  - 560.9036359649007
  - 236.26039051352322
  - 0.0
  - 0.0
  - 1.0
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data:
  - -0.15013870519991465
  - 0.05914862853051153
  - 0.0005547356833917894
  - -0.0004744303998586176
  - 0.0
rectification_matrix:
  rows: 3
  cols: 3
  data:
  - 1.0
  - 0.0
  - 0.0
  - 0.0
  - 1.0
  - 0.0
  - 0.0
  - 0.0
  - 1.0
projection_matrix:
  rows: 3
  cols: 4
  data:
  - 561.8494925877313
  - 0.0
  - 322.96523725273636
  - 0.0
  - 0.0
  - 560.9036359649007
  - 236.26039051352322
  - 0.0
  - 0.0
  - 0.0
  - 1.0
  - 0.0
