# The simulated wrist camera as it TRULY is (loaded into the simulator's camera namespace by
# station.launch's camera_truth_file). Calibration has to find these; no node of the controller
# side reads them. The nominal camera (wrist_camera_description/config/nominal_640x480.yaml and
# the URDF's mount) is what a user knows before calibrating: a 60 degree pinhole, no distortion.
fx: 561.8                     # px (nominal 554.26)
fy: 560.9
cx: 323.1                     # px (nominal 319.5)
cy: 236.4                     # px (nominal 239.5)
distortion: [-0.15, 0.06, 0.0006, -0.0004, 0.0]   # plumb_bob k1 k2 p1 p2 k3
# the true mount relative to the URDF's nominal optical frame (m, rad)
mount_offset_xyz: [0.0031, -0.0024, 0.0018]
mount_offset_rpy: [0.0122, -0.0174, 0.0087]        # 0.70, -1.00, 0.50 degrees
