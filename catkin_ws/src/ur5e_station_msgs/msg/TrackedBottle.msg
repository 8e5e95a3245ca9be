# One tracked bottle (the controller's belief, from the camera alone).
uint32 id
bool confirmed
geometry_msgs/Point position      # lip centre, in the header's frame (m)
geometry_msgs/Vector3 velocity    # m/s, same frame
float64 last_seen                 # sim time (s) of its last detection
float64 u                         # pixel of its last detection in the latest frame (NaN if not seen in it)
float64 v
uint32 hits                       # detections so far
bool off_plane                    # its motion puts its lip off the lip plane (a fallen bottle?): not picked
