# A bottle changed state (spawned, grasped, dropped in the bin, fell, discarded, removed).
# GROUND TRUTH: evaluation only.
Header header
uint32 id
string name
string event                 # "spawned", "state", "removed"
uint8 old_state
uint8 new_state
geometry_msgs/Point position # base position at the event (world, m)
