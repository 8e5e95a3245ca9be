# The belt's motion estimated from the tracks alone (the "virtual encoder").
Header header                     # stamp: the frame's; frame_id: the tracking frame
geometry_msgs/Vector3 velocity    # m/s
float64 speed                     # m/s
float64 speed_std                 # m/s, one sigma
uint32 tracks_used
bool valid
