# Where things stand in the station (world frame: floor, z up). Read by urdf/station.urdf.xacro
# and by the simulator; belt shape, length and radius are launch arguments (scenarios change them).
base_station: {x: 0.0, y: 0.0, height: 0.65, size_x: 0.50, size_y: 0.50}
conveyor: {x: 0.0, y: 0.50, yaw: 0.0, height: 0.75, width: 0.30, thickness: 0.04}
dropoff_bin: {x: 0.55, y: 0.0, floor_height: 0.40, inner_x: 0.30, inner_y: 0.30, wall_height: 0.20}
