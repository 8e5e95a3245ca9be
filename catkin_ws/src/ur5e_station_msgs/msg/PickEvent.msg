# One pick attempt by the controller (logged, and the demo report's input).
Header header                     # stamp: when the event happened (sim time)
uint32 attempt                    # running number
uint32 track_id
string event                      # "attempt" (goal sent), "correction" (a follow corrected in flight: predicted is the corrected lip) or "result"
geometry_msgs/Point predicted     # lip position predicted for the grasp (tracking frame)
float64 predicted_time            # sim time (s) the bottle is predicted there
float64 horizon                   # s, prediction horizon used
float64 close_gripper_time        # sim time (s) sent
bool success
string cause                      # on failure: prediction, timing, reach, blocked, grasp, place, cancelled
string reason                     # the movement server's or the controller's words
