o%YAML:1.0
---
calibration_time: "Fri 04 Dec 2026 09:30:00 UTC"
nr_of_frames: 30
image_width: 1280
image_height: 1024
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 7.1020000000000005e+02, 0., 6.3850000000000000e+02, 0.,
       7.0980000000000001e+02, 5.1220000000000005e+02, 0., 0., 1. ]
xi: !!opencv-matrix
   rows: 1
   cols: 1
   dt: d
   data: [ 1.6500000000000000e+00 ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ -1.2000000000000000e-01, 2.3000000000000000e-02,
       4.0000000000000002e-04, -2.9999999999999997e-04 ]
rms: 3.1000000000000000e-01
