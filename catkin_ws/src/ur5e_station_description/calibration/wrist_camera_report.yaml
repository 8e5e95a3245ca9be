mode: intrinsics
views_planned: 20
views:
  view_00: 54 corners; residual 0.128 px
  view_01: 'skipped: view motion collides: forearm_link would touch left_pad (distance
    0.2 mm) at t = 2.44 s'
  view_02: 'skipped: checkerboard not found'
  view_03: 54 corners; residual 0.322 px
  view_04: 54 corners; residual 0.137 px
  view_05: 54 corners; residual 0.147 px
  view_06: 54 corners; residual 0.306 px
  view_07: 54 corners; residual 0.260 px
  view_08: 54 corners; residual 0.191 px
  view_09: 54 corners; residual 0.118 px
  view_10: 54 corners; residual 0.176 px
  view_11: 54 corners; residual 0.132 px
  view_12: 54 corners; residual 0.141 px
  view_13: 54 corners; residual 0.090 px
  view_14: 'skipped: view motion collides: forearm_link would touch left_pad (distance
    2.1 mm) at t = 2.00 s'
  view_15: 54 corners; residual 0.318 px
  view_16: 54 corners; residual 0.349 px
  view_17: 54 corners; residual 0.128 px
  view_18: 54 corners; residual 0.152 px
  view_19: '54 corners; left out of the robot-aided fit (its corners do not fit the
    robot''s motion: indexed a square off, or the board moved)'
  view_20: 54 corners; residual 0.202 px
  view_21: 54 corners; residual 0.130 px
  view_22: 54 corners; residual 0.131 px
robot_aided:
  rms_px: 0.20341192338584668
  free_pose_rms_px: 0.20262318991622427
  limit_px: 0.3039347848743364
  used: true
  views_left_out:
  - view_19
result:
  method: robot
  fx: 561.8494925877313
  fy: 560.9036359649007
  cx: 322.96523725273636
  cy: 236.26039051352322
  distortion:
  - -0.15013870519991465
  - 0.05914862853051153
  - 0.0005547356833917894
  - -0.0004744303998586176
  - 0.0
  rms_px: 0.20341192338584668
  std:
    fx: 0.18164011767826127
    fy: 0.1825385546516842
    cx: 0.39167985108365877
    cy: 0.26321355765309135
  views:
    view_00: 0.12821398375821802
    view_03: 0.3219625143975496
    view_04: 0.13658281528654825
    view_05: 0.14684163898768665
    view_06: 0.30551729944997713
    view_07: 0.26031707282677474
    view_08: 0.1909298237355005
    view_09: 0.11835956645952467
    view_10: 0.17644608854545157
    view_11: 0.13168563813554165
    view_12: 0.1410096949778164
    view_13: 0.09041309685864721
    view_15: 0.31831494576366975
    view_16: 0.34900712105910203
    view_17: 0.12828589057997175
    view_18: 0.15234869955876673
    view_20: 0.20194620650969208
    view_21: 0.1304438168776564
    view_22: 0.13091438612963993
  free_pose_rms_px: 0.20262318991622427
  reversed_corner_order: []
  views_left_out:
  - view_19
written: /work/main/catkin_ws/src/ur5e_station_description/calibration/wrist_camera.yaml
