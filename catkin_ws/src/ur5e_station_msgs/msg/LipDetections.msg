# Bottle lips found in one camera frame (streamed by object_detect_node).
Header header                 # the image's header (stamp = the sim time the frame shows)
uint32 image_width
uint32 image_height
float64[] u                   # lip centres, pixels (OpenCV convention: (0,0) = centre of the top-left pixel)
float64[] v
float64[] width               # box sizes, pixels
float64[] height
float64[] score               # 0..1
float64 latency               # s (wall) spent detecting, pre-processing and NMS included
float64 received              # wall clock (s since the epoch) when the image reached the detector's callback
float64 sent                  # wall clock (s since the epoch) when these were published (0: not measured)
