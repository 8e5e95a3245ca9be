# 3D reconstruction, tracking, belt velocity ("virtual encoder") and prediction: the
# parameters of ur5e_controller.tracking (loaded by ur5e_controller.tracking.config, and by the
# controller node with <rosparam command="load">). Lengths in m, times in s, angles in rad.

# The heights scheme of the original: the lip plane's height from the station's heights.
# Every number here is the workspace's own:
heights:
  conveyor_height: 0.75   # belt top surface above the floor: ur5e_station_description/config/layout.yaml, conveyor.height
  bottle_height: 0.15     # belt surface to the top of the lip: model_spawner BottleSpec().height
                          #   (body 0.10 + shoulder 0.015 + neck 0.03 + lip 0.005, model_spawner/src/model_spawner/bottle.py)
  platform_height: 0.65   # robot base_link above the floor: layout.yaml, base_station.height
  # => lip plane z = conveyor_height + bottle_height = 0.90 in world, 0.90 - 0.65 = 0.25 in base_link and base
  #    (base = base_link turned pi about z: same z). In the simulator the bottles rest ~1 mm higher
  #    (contact margins): see docs/tracking.md for what that costs.
  lip_offset: 0.0         # a measured correction added to the lip plane height (calibration), 0 = the scheme alone

reconstruction:
  frame: base             # the frame points are reconstructed in (the planning frame); the lip plane is z = const in it
  max_range: 20.0         # m; intersections farther than this from the camera (grazing rays) are rejected

tracker:
  type: motion            # motion (the better tracker) | original (the faithful baseline)
  motion:                 # ur5e_controller.tracking.tracker.MotionTracker
    gate: 0.018           # fine association gate for a track seen in the previous frame (bottles 40 mm wide; simulated ones jerk by up to ~15 mm)
    gate_growth: 0.004    # added per missed frame
    coarse_fraction: 0.45 # coarse gate = this x the detections' median nearest-neighbour distance (< half a spacing)
    coarse_gate_max: 0.08
    min_hits: 2           # detections that confirm a track (and give it its id)
    max_coast: 3          # missed frames in view before a confirmed track is deleted
    tentative_coast: 1    # missed frames in view a tentative track survives (a detector miss right after a bottle appears)
    keep_out_of_view: 10.0  # s a track that left the camera's view is kept (predicted, for picking)
    reacquire_time: 1.0   # s after its last detection a track can still be matched again
    reg_tol: 0.006        # registration match tolerance (bottles on the simulated arc lag up to ~7 mm per 0.5 s)
    reg_max_rotation: 0.8 # largest belt rotation between two frames (rad)
    bootstrap_frames: 4   # frames whose detections a bootstrap motion must explain together
    lost_fraction: 0.7    # motion lost when fewer than this share of the (>= 3) tracks expected in view match ...
    lost_frames: 2        # ... that many frames in a row (or nothing matched although expected, one frame more)
    motion_frames: 3      # the tracker's belt motion is fitted to the track displacements of the last 3 frames
    motion_stale: 5.0     # s without a matched bottle before the motion must be found again
    min_separation: 0.015 # an unmatched detection this close to a tracked one is the same lip seen twice: no new track (bottles 40 mm wide)
    encoder_window: 2.0   # the published belt velocity: s of track history fitted
    encoder_stale: 1.0    # s after the newest detection it stays valid
    encoder_min_span: 0.2 # s of history needed before it is valid
  original:               # ur5e_controller.tracking.baseline.OriginalTracker
    max_age: 1.0          # s an object is kept unseen
    extrapolate: true     # distances to the object's position extrapolated to the detection's stamp
    max_distance: null    # no gate (the original)

prediction:
  method: auto                # auto | constant_velocity | trajectory_analog | arc | belt_motion
                              # auto: the arc when the tracks' paths curve, else constant velocity (AutoPredictor)
  auto: {max_radius: 3.0, max_rms: 0.004, confirm: 2,   # a curve: radius <= 3 m, rms <= 4 mm, 2 fits in a row,
         line_ratio: 0.5, line_ratio_keep: 0.8,        # fitting at most 0.5 x the rms about parallel lines (kept up to 0.8)
         min_length: 0.15}                             # votes once the tracks cover 0.15 m of the belt
  constant_velocity: {window: 2.0, max_points: 60, sigma_floor: 0.0003, use_belt: true}
  trajectory_analog: {max_offset: 0.05, smooth: 5, min_reference_points: 5, library_size: 60}
  arc: {window: 6.0, max_points_per_track: 30, min_points: 12, max_radius: 10.0, min_span: 0.05, refit_period: 0.5, track_window: 2.0,
        keep_model: 30.0}        # s a fitted arc outlasts refits short of data (the camera away picking)
  belt_motion: {window: 2.0, max_points: 60}
