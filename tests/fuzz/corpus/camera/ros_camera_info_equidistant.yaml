rimage_width: 1280
image_height: 1024
camera_name: mast_fisheye
camera_matrix:
  rows: 3
  cols: 3
  data: [300.5, 0, 641.2, 0, 300.25, 510.8, 0, 0, 1]
distortion_model: equidistant
distortion_coefficients:
  rows: 1
  cols: 4
  data: [0.021, -0.0048, 0.0011, -0.00021]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [300.5, 0, 641.2, 0, 0, 300.25, 510.8, 0, 0, 0, 1, 0]
