Header header
string mode                       # auto | manual
string state                      # idle, picking, placing, homing (back to the observation pose after a failed pick)
uint32 target_id                  # track being picked (0: none)
int32 progress                    # the movement action's last feedback (0: none)
string message
uint32 attempts
uint32 successes
