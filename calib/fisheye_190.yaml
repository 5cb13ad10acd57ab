%YAML:1.0
---
# optikin's default rover camera: a ~190 degree Kannala-Brandt fisheye (cv::fisheye model),
# 1280 x 1024 px, looking down from the mast. OpenCV FileStorage layout (docs/camera-formats.md).
# The renderer encodes its frames with gamma 2.2 (docs/camera-formats.md, "The response").
response: gamma 2.2
image_width: 1280
image_height: 1024
fisheye_model: 1
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 300.0, 0.0, 639.5, 0.0, 300.0, 511.5, 0.0, 0.0, 1.0 ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ 0.02, -0.005, 0.001, -0.0002 ]
