# Robotiq 2F-85 adaptive gripper, modelled as two prismatic fingers.
# Sources: Robotiq 2F-85 & 2F-140 instruction manual (e-Series), technical specifications:
#   stroke 85 mm; grip force 20-235 N; closing speed 20-150 mm/s; mass 0.925 kg.
# closing_time: the time for the full stroke at the configured speed. The original thesis used
# 0.85 s for the 2F-85 (its section 5.4); the simulator reads this as its default and the
# movement server measures it from the gripper, never from this file.
stroke: 0.085            # m, gap between the pads fully open
closing_time: 0.85       # s, full stroke
max_force: 235.0         # N
min_force: 20.0          # N
mass: 0.925              # kg
pad_width: 0.020         # m, across the closing direction (the original's "finger width")
pad_height: 0.040        # m, along the approach axis
pad_thickness: 0.008     # m
body_length: 0.095       # m, coupling face to the finger joints
tcp_offset: 0.145        # m, coupling face to the centre of the pads (the TCP)
