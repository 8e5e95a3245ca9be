# The gripper as the movement server knows it: from the gripper action's feedback and results
# only (a Robotiq driver publishes no finger joints). Latched; published on every change.
Header header                  # stamp: the last report's (sim time)
bool known                     # false: nothing heard since the server started (gap, holding unknown)
float64 gap                    # m between the pads (NaN: unknown)
bool holding                   # the fingers were stopped on something with the pads apart
bool stalled                   # the last stroke's result: an object stopped the fingers
float64 closing_time           # s, the full stroke's time the closes are timed with
string closing_time_source     # parameter, file, measured, learned (from later strokes), nominal
time server_started            # when this movement server started serving goals (sim time; 0 until then):
                               # a new value, it restarted
