o%YAML:1.0
# Written by the older OpenCV camera_calibration sample (capitalised keys).
calibration_Time: "Mon Mar  2 10:11:12 2026"
nrOfFrames: 25
image_Width: 752
image_Height: 480
board_Width: 8
board_Height: 6
square_Size: 25.
FixAspectRatio: 1.
Camera_Matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 4.6160000000000002e+02, 0., 3.6270000000000000e+02, 0.,
       4.6030000000000001e+02, 2.4600000000000000e+02, 0., 0., 1. ]
Distortion_Coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.9471900000000002e-01, 8.6010000000000000e-02,
       -3.3410000000000001e-04, -5.4000000000000001e-04,
       -1.0500000000000000e-02 ]
Avg_Reprojection_Error: 2.1999999999999999e-01
