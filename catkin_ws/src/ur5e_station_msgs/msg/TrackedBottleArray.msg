# The controller's tracks after one camera frame.
Header header                     # stamp: the frame's; frame_id: the tracking frame (robot base)
TrackedBottle[] bottles
float64 perception_latency        # s (wall) from receiving the frame to these tracks: detection,
                                  # reconstruction and tracking
