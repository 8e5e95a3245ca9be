# A bottle changed state (spawned, grasped, dropped in the bin, fell, discarded, removed).
# GROUND TRUTH: evaluation only.
Header header
uint32 id
string name
string event                 # "spawned", "state", "removed"
uint8 old_state
uint8 new_state
geometry_msgs/Point position # base position at the event (world, m)
string by                    # "removed": who removed it: "simulator" (its own clean-up of a bottle that
                             # settled in the bin, left the belt's end or lies on the floor: new_state says
                             # which) or the node that called sim/delete_bottle
