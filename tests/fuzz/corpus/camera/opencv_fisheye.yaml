o%YAML:1.0
---
calibration_time: "Thu 03 Dec 2026 14:02:11 UTC"
nr_of_frames: 42
image_width: 1280
image_height: 1024
board_width: 9
board_height: 6
square_size: 0.04
fix_aspect_ratio: 0.
flags: 14
fisheye_model: 1
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 3.0050000000000000e+02, 0., 6.4120000000000005e+02, 0.,
       3.0025000000000000e+02, 5.1080000000000001e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ 2.1000000000000001e-02, -4.7999999999999996e-03,
       1.1000000000000001e-03, -2.1000000000000001e-04 ]
avg_reprojection_error: 1.8742930421457413e-01
