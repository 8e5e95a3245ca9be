# The controller's tracks after one camera frame.
Header header                     # stamp: the frame's; frame_id: the tracking frame (robot base)
TrackedBottle[] bottles
float64 perception_latency        # s (wall) from receiving the frame to these tracks: detection,
                                  # reconstruction and tracking
# the stages' wall clocks (s since the epoch, time.time() of each node; 0: not measured), for
# the latency of each stage: image transport, detector, detections transport, tracking
float64 image_received            # the detector got the image (its LipDetections.received)
float64 detections_sent           # the detector published the lips (LipDetections.sent)
float64 detections_received       # the controller got them
float64 sent                      # the controller published these tracks
