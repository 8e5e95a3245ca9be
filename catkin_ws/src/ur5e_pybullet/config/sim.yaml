# Simulator defaults (private parameters of ur5e_pybullet's sim_node). station.launch loads this
# file, then its arguments override single values.
physics_hz: 240.0           # fixed physics step (Hz)
real_time_factor: 1.0       # target sim/wall speed; 0 = as fast as possible
joint_state_rate: 125.0     # Hz (sim time)
clock_rate: 125.0           # Hz (sim time) of /clock; published after the physics step it marks
ground_truth_rate: 30.0     # Hz (sim time)
marker_rate: 10.0           # Hz (sim time), only while rviz listens
stats_period: 10.0          # s (wall) between the simulator's log lines on its speed
render_process: true        # render the camera in separate processes (the other core)
render_workers: 2           # render processes; frames go to them in turn
renderer: tiny              # tiny (TinyRenderer) or egl (OpenGL via PyBullet's eglRenderer plugin)
# start-up joint positions: the observation pose, camera ~0.30 m above the bottle lips over the
# belt's centre line, looking straight down, fingers closing across the belt
initial_joints: [1.6040, -1.4548, 1.0207, -1.1367, -1.5708, -1.5376]
belt:
  friction: 0.8             # Coulomb coefficient belt <-> bottle
  acceleration: 0.5         # m/s^2, ramp to a new speed
camera:
  enabled: true
  frame_id: camera_optical_frame
  latency: 0.1              # s (sim) from the state a frame shows to its publication
  noise_sigma: 0.0          # Gaussian pixel noise (0-255)
  # The TRUE camera (what calibration must find). By default an ideal 60 deg pinhole on the
  # nominal mount; scenarios and calibration tests change these.
  hfov_deg: 60.0            # used when fx/fy/cx/cy are not given
  distortion: [0.0, 0.0, 0.0, 0.0, 0.0]     # k1 k2 p1 p2 k3
  mount_offset_xyz: [0.0, 0.0, 0.0]         # m, true mount relative to the nominal optical frame
  mount_offset_rpy: [0.0, 0.0, 0.0]         # rad
  # what the camera driver publishes as camera_info (a calibration file)
  info_url: package://wrist_camera_description/config/nominal_640x480.yaml
  lighting: {direction: [0.3, 0.2, 1.0], color: [1.0, 1.0, 1.0], ambient: 0.55, diffuse: 0.45, specular: 0.05}
