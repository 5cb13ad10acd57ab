kcam0:
  cam_overlaps: [1]
  camera_model: pinhole
  distortion_coeffs: [0.021, -0.0048, 0.0011, -0.00021]
  distortion_model: equidistant
  intrinsics: [300.5, 300.25, 641.2, 510.8]
  resolution: [1280, 1024]
  rostopic: /mast/fisheye/image_raw
cam1:
  T_cn_cnm1:
  - [0.9999, -0.0101, 0.0041, -0.1102]
  - [0.0101, 0.9999, -0.0012, 0.0003]
  - [-0.0041, 0.0012, 0.9999, 0.0011]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [0]
  camera_model: ds
  distortion_coeffs: []
  distortion_model: none
  intrinsics: [-0.2, 0.58, 348.2, 347.9, 639.7, 511.4]
  resolution: [1280, 1024]
  rostopic: /cam1/image_raw
cam2:
  camera_model: eucm
  distortion_coeffs: []
  distortion_model: none
  intrinsics: [0.63, 1.07, 391.0, 390.6, 640.2, 512.9]
  resolution: [1280, 1024]
  rostopic: /cam2/image_raw
cam3:
  camera_model: omni
  distortion_coeffs: [-0.12, 0.023, 0.0004, -0.0003]
  distortion_model: radtan
  intrinsics: [1.65, 710.2, 709.8, 638.5, 512.2]
  resolution: [1280, 1024]
  rostopic: /cam3/image_raw
cam4:
  camera_model: omni
  distortion_coeffs: []
  distortion_model: none
  intrinsics: [1.5, 750.0, 749.0, 640.0, 512.0]
  resolution: [1280, 1024]
  rostopic: /cam4/image_raw
cam5:
  camera_model: pinhole
  distortion_coeffs: [-0.294719, 0.08601, -0.0003341, -0.00054]
  distortion_model: radtan
  intrinsics: [461.6, 460.3, 362.7, 246.0]
  resolution: [752, 480]
  rostopic: /cam5/image_raw
