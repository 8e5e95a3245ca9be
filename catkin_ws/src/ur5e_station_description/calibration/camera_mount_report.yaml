mode: handeye
views_planned: 20
views:
  view_00: 24 corners, board reprojection 0.253 px; board off by 0.45 mm, 0.372 deg
  view_01: 11 corners, board reprojection 0.090 px; board off by 0.20 mm, 0.316 deg
  view_02: 24 corners, board reprojection 0.230 px; board off by 0.60 mm, 0.155 deg
  view_03: 24 corners, board reprojection 0.128 px; board off by 0.22 mm, 0.120 deg
  view_04: 24 corners, board reprojection 0.113 px; board off by 0.08 mm, 0.046 deg
  view_05: 24 corners, board reprojection 0.119 px; board off by 0.22 mm, 0.105 deg
  view_06: 24 corners, board reprojection 0.149 px; board off by 0.08 mm, 0.082 deg
  view_07: 24 corners, board reprojection 0.106 px; board off by 0.09 mm, 0.000 deg
  view_08: 24 corners, board reprojection 0.111 px; board off by 0.15 mm, 0.215 deg
  view_09: 24 corners, board reprojection 0.136 px; board off by 0.21 mm, 0.155 deg
  view_10: 24 corners, board reprojection 0.110 px; board off by 0.05 mm, 0.096 deg
  view_11: 24 corners, board reprojection 0.506 px; board off by 0.25 mm, 0.191 deg
  view_12: 24 corners, board reprojection 0.141 px; board off by 0.01 mm, 0.015 deg
  view_13: 24 corners, board reprojection 0.120 px; board off by 0.11 mm, 0.054 deg
  view_14: 24 corners, board reprojection 0.484 px; board off by 0.26 mm, 0.158 deg
  view_15: 24 corners, board reprojection 0.103 px; board off by 0.15 mm, 0.046 deg
  view_16: 24 corners, board reprojection 0.108 px; board off by 0.06 mm, 0.080 deg
  view_17: 24 corners, board reprojection 0.287 px; board off by 0.31 mm, 0.126 deg
  view_18: 24 corners, board reprojection 0.140 px; board off by 0.39 mm, 0.173 deg
  view_19: 24 corners, board reprojection 0.199 px; board off by 0.53 mm, 0.178 deg
result:
  method: tsai+reprojection
  spread_mm: 0.20482878886332656
  spread_deg: 0.12287510515124533
  methods:
    tsai:
      spread_mm: 0.20724590284627506
      spread_deg: 0.12361549977587148
      x: -0.0028416096961228696
      y: -0.07255906488920379
      z: 0.10175895134253876
    park:
      spread_mm: 0.21269474732337587
      spread_deg: 0.1240206421118611
      x: -0.0028262384562830235
      y: -0.0725612586989999
      z: 0.10179106996029147
    horaud:
      spread_mm: 0.2132874082910189
      spread_deg: 0.12406891391124
      x: -0.0028250866651513273
      y: -0.07256129697373842
      z: 0.10179090245385002
    andreff:
      spread_mm: 0.4618950479121625
      spread_deg: 0.12379136667431861
      x: -0.0028734200148529676
      y: -0.07255445935710922
      z: 0.103291084278827
    daniilidis:
      spread_mm: 0.2164570216112131
      spread_deg: 0.12321794077819673
      x: -0.0027844304620479776
      y: -0.07263045629280877
      z: 0.10174732077794815
    reprojection:
      spread_mm: 0.20482878886332656
      spread_deg: 0.12287510515124533
      x: -0.002433924548616755
      y: -0.07310557597236295
      z: 0.10181523485295443
      rms_px: 0.23258086206584366
      start_rms_px: 0.2870706921973592
      from: tsai
  T_flange_camera:
  - - 0.008818969197831933
    - 0.9998711034165673
    - -0.013416494878465426
    - -0.002433924548616755
  - - -0.9997901049810114
    - 0.009064790895013951
    - 0.01837322911433584
    - -0.07310557597236295
  - - 0.01849247858849369
    - 0.013251645881394113
    - 0.9997411775640173
    - 0.10181523485295443
  - - 0.0
    - 0.0
    - 0.0
    - 1.0
written: /work/main/catkin_ws/src/ur5e_station_description/calibration/camera_mount.yaml
