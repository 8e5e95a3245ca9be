# Every live bottle (and removed ones for a few seconds after removal). GROUND TRUTH: evaluation only.
Header header                # stamp: sim time of the physics step; frame_id: world
float64 belt_speed           # m/s along the belt path, as the simulator drives it
BottleState[] bottles
