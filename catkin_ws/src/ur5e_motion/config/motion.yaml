# The movement server's configuration (ur5e_controller movement_node loads it; the benchmark and
# tests read it too). Lengths in m, angles in rad, times in s.
planning_frame: base                 # frames of goals are transformed into this one (the DH base)
tcp_link: gripper_tcp                # what goals position: the centre between the finger pads
# home: the observation pose (camera ~0.30 m above the bottle lips over the belt's centre line,
# looking down); the simulator starts there (ur5e_pybullet/config/sim.yaml initial_joints)
home_joints: [1.6040, -1.4548, 1.0207, -1.1367, -1.5708, -1.5376]
# tool orientation for picking and placing, in world: roll pitch yaw of the TCP frame. (pi, 0,
# pi/2): z straight down, x (the fingers' closing direction) along world +y, across the belt
tool_rpy_world: [3.141592653589793, 0.0, 1.5707963267948966]
grasp:
  approach_height: 0.08              # above the grasp pose, reached in joint space, then straight down
  depth: 0.012                       # TCP this far below the lip's top: the pads enclose lip and neck
  lift_height: 0.18                  # straight up after the close: the held bottle's bottom then clears
                                     # its neighbours' lips (0.12 left it among their necks on the way home)
  effort: 100.0                      # N, gripper force
  hold_min_gap: 0.005                # m: a close that ends below this gap held nothing
  hold_max_gap: 0.045                # m: fingers at rest between the two hold a bottle (lips 20-30 mm);
                                     # wider is open (the place leaves release_gap)
  close_overlap: 0.30                # s the waiting grasp's close may start before the arm reaches the grasp pose: the
                                     # fingers close from open during the 8 cm descent (0.30: at the 2F-85's 100 mm/s they
                                     # are still 55 mm apart on arrival, the lip 20 mm); capped so that the gap on arrival
                                     # is >= lip + 2 x close_clearance (MotionConfig.wait_close_overlap); 0: close on
                                     # arrival (the original's rule; 0.30 measured at the operating point, docs/controller.md)
  close_clearance: 0.010             # m each side of the lip the closing fingers still leave when the arm arrives
  home_after_pick: false             # false: a pick that holds a bottle ends lifted (lift_height above the grasp) and the
                                     # place goes to the bin from there (lift then bin: 1.3-1.8 s by the planner, against
                                     # 2.1-2.2 s for lift, home, then bin; the held bottle's bottom stays >= 1.9 cm above the
                                     # lips on the way); true: the original's lift and home. A pick that holds nothing
                                     # always goes home
place:                               # TCP position over the drop-off bin (the gripper opens there)
  frame_id: world
  xyz: [0.55, 0.0, 1.05]              # high: on the way from home the held bottle's bottom stays >= 3 cm
                                     # above the lips on the belt (at 0.80 it swept through them); it drops into the bin
  lift_height: 0.0                   # after the release, straight up this far, then home; 0: home directly (a collision-
                                     # checked joint motion; lift and home where that collides): 0.55 s less than a 0.18 lift
  # release in flight: the opening is sent while the arm still decelerates onto the place point,
  # at the earliest moment from which the bottle, free release_free_delay s after the send (the
  # action's round trip and the few mm until the pads let go of the lip), lands within
  # release_radius of the point (its horizontal position then, plus its velocity times
  # release_fall_time); at most release_max_lead s before the motion ends. release_radius 0: open
  # on arrival. The bin's opening is 0.30 x 0.30 m (layout.yaml): a 0.05 radius keeps the
  # bottle (body radius 20 mm) 8 cm inside its walls.
  release_radius: 0.05
  release_free_delay: 0.08             # s
  release_fall_time: 0.30              # s, from under the place point (bottom ~0.91 m) to the bin's floor (0.40 m)
  release_max_lead: 0.40               # s
cartesian_limits:                    # straight-line segments (approach, descend, lift)
  max_velocity: 0.6
  max_acceleration: 4.0
  max_jerk: 40.0
velocity_scaling: 1.0                # (0, 1], like MoveIt's
acceleration_scaling: 1.0
trajectory_dt: 0.02                  # s between the points sent to the arm
collision_margin: 0.005              # m: closer than this to the station is a collision
gripper_open_gap: 0.085              # m: open before a pick
release_gap: 0.050                   # m: opened this far to let a bottle go (faster than fully; 30 mm around the 20 mm lip)
follow:                              # picking while moving with the bottle (ur5e_motion.follow; the original's 5.4)
  # intercept: the joint-space approach ends above the bottle already moving with it (no dwell,
  # no speed ramp); match: it ends at rest ahead of the bottle, then the TCP ramps up to the
  # belt's speed (the first design: the grasp is about speed / acceleration later, 0.33 s at 0.3 m/s).
  # Latest bottle x (world) at planning time that still fits the arm's reach (these defaults: the
  # fingers at approach_gap, the pads on the lip contact_delay after the grasp pose; 0.02 m steps):
  #   intercept, from home:                        0.2 m/s +0.28, 0.3 m/s -0.04, 0.4 m/s -0.12, 0.5 m/s -0.24
  #   intercept, camera turned 15 deg upstream:    0.2 m/s +0.28, 0.3 m/s +0.12, 0.4 m/s -0.14, 0.5 m/s -0.20
  #   match, from home:                            0.2 m/s +0.24, 0.3 m/s +0.04, 0.4 m/s -0.18, 0.5 m/s -0.48
  #   (fully open, approach_gap null, intercept from home: 0.3 m/s -0.04 / 0.5 m/s -0.48)
  # The camera at home sees the belt's centre line over x = -0.39 .. -0.05 and tracks need ~0.2 s of
  # frames: at 0.5 m/s use the observation pose turned upstream (sees -0.52 .. -0.14; scenarios/follow_0.50.yaml).
  mode: intercept                    # intercept | match
  acceleration: 1.0                  # m/s^2, mean of the smooth speed ramps along the belt (T = speed / this; peak 1.875x): the stop
                                     # after the lift (and match's ramp up); its joint accelerations near the reach's end limit how far
                                     # downstream the follow may end: 1.0 reaches furthest (1.5: 0.06 m less at 0.3 m/s, 3.0: 0.16 m)
  approach_height: 0.03              # above the grasp pose at the follow's start (null: grasp.approach_height): the pads' lower edges
                                     # (20 mm below the TCP) 2 mm below the lip's top, either side of it; 0.04 in 0.2 s: accelerations too high
  descend_time: 0.20                 # s, smooth descent to the grasp pose, moving with the bottle
  hold_margin: 0.10                  # s held at the grasp pose after the pads touch the lip (the grip builds), then lifted
  lift_time: 0.45                    # s, smooth rise, still moving with the bottle (0.25 with lift_height 0.06: accelerations too high;
                                     # 0.35 with lift_aside 0.09: the elbow beyond its limit at 0.3 m/s far upstream)
  lift_height: 0.06                  # above the grasp pose (null: grasp.lift_height); the home motion then lifts further
  lift_aside: 0.09                   # m across the belt towards the arm's base during the lift (still moving with the bottle
                                     # along it), before the stop: the held bottle hangs 6 cm above the belt among its
                                     # neighbours' bodies, and while the arm slows the next bottle gains |v|^2 / (2 acceleration)
                                     # on it (12.5 cm at 0.5 m/s): straight up (0) it ran into the held bottle and toppled,
                                     # with the ones behind it (348 bottles in 300 s of auto_0.50.yaml, 2026-12-24). 0.09: two
                                     # body radii (0.02) and two lateral jitters (0.02) and 1 cm; it shortens the reach's
                                     # need (the table above: +0.02-0.04 m at 0.2-0.5 m/s by a plan_follow scan from home)
  approach_gap: 0.05                 # m, the fingers' gap during the approach (null: fully open); the close is timed so the pads
                                     # reach the lip contact_delay after the grasp pose: only the last ~30 mm of the stroke is left
  contact_delay: 0.05                # s after the TCP reaches the grasp pose that the pads touch the lip (with approach_gap)
  start_margin: 0.05                 # s beyond the time-optimal approach (intercept: the approach is that much slower; match: at rest)
  dt: 0.02                           # s between the follow's samples
