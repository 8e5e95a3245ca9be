# The calibration health check's outcome (ur5e_calibration health.py), latched.
Header header                    # stamp: when the check ended (sim time)
bool ok
string verdict                   # ok | handeye (the mount moved) | intrinsics (the lens) | no_board
string trigger                   # start | service | periodic | drift: <reason> | after recalibration
float64 translation_mm           # the mount's residual (median over the views)
float64 rotation_deg
float64 reproj_px                # the board's RMS reprojection with the calibrated intrinsics
uint32 views                     # views with the board found
string reason
uint32 checks                    # checks run since the controller started
uint32 recalibrations            # recalibrations installed since the controller started
