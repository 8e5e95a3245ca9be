# The fault schedule faults.test gives the simulator at start (~faults_file; sim times, s).
# test_faults.py looks for exactly this gap in the camera's frames.
camera_dropout: [{t: 20.0, duration: 0.6}]
