# One bottle as the simulator knows it. GROUND TRUTH: for evaluation and tests only; no node on
# the controller side may subscribe to it (the station is camera-only).
uint8 ON_BELT=0     # standing on the belt
uint8 GRASPED=1     # held by the gripper (both fingers touching, attached)
uint8 IN_BIN=2      # inside the drop-off bin
uint8 FALLEN=3      # tipped over, or off the belt anywhere but the bin or the discard area
uint8 DISCARDED=4   # went past the belt's end into the discard area (then removed)
uint8 FREE=5        # anywhere else (e.g. falling, or standing on a surface that is not the belt)

uint32 id
string name
uint8 state
bool removed                 # true once the simulator has deleted the body (last state kept)
geometry_msgs/Pose pose      # bottle base frame (bottom centre) in the world frame
geometry_msgs/Point lip      # centre of the top face of the lip, world frame (m)
geometry_msgs/Twist twist    # base frame velocity in the world frame (m/s, rad/s)
float64 lip_diameter         # m
float64 height               # bottom to top of lip, m
std_msgs/ColorRGBA color
