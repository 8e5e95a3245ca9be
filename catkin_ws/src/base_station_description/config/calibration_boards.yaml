# Calibration targets of the station (one truth: the board meshes, the URDF and the calibration
# routines of ur5e_calibration are all made from this file; ur5e_calibration/scripts/
# make_board_meshes writes ../meshes/*.obj from it).
# Board frames are OpenCV's: origin at the pattern's top-left corner, x along the columns, y along
# the rows, z into the board (the camera sees the side facing -z). In the station the boards lie
# on a table beside the robot, patterns facing up.
table: {x: -0.48, y: 0.02, height: 0.55, size_x: 0.34, size_y: 0.62}
checkerboard:               # intrinsic calibration
  squares_x: 10             # squares along x (columns): 9 inner corners
  squares_y: 7              # squares along y (rows): 6 inner corners
  square: 0.025             # m
  origin: {x: -0.335, y: -0.02, yaw: -1.5707963267948966}   # the pattern's top-left corner on the table, world
charuco:                    # hand-eye calibration
  squares_x: 7
  squares_y: 5
  square: 0.036             # m
  marker: 0.024             # m
  dictionary: DICT_4X4_50
  origin: {x: -0.335, y: 0.28, yaw: -1.5707963267948966}
