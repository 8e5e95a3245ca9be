# UR5e link masses (kg) and centres of mass (m, in the link's DH frame).
# Source: Universal Robots, "DH parameters for calculations of kinematics and dynamics" (UR5e:
#   masses 3.761, 8.058, 2.846, 1.37, 1.3, 0.365 kg; centres of mass [0,-0.02561,0.00193],
#   [0.2125,0,0.11336], [0.15,0,0.0265], [0,-0.0018,0.01634], [0,0.0018,0.01634], [0,0,-0.001159]);
#   base mass 4.0 kg from ur_description config/ur5e/physical_parameters.yaml.
# The inertia tensors here are those of solid cylinders of the link's size with that mass:
# plausible, not the manufacturer's (which UR does not publish per link).
mass:
  base: 4.0
  shoulder: 3.761
  upper_arm: 8.058
  forearm: 2.846
  wrist_1: 1.37
  wrist_2: 1.3
  wrist_3: 0.365
