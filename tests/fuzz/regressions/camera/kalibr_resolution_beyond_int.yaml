k
  distor北北北北北北丙北北北北北北北北北北北北:
  camera_model: eucm
  distortion_coeffs: []
  distortion_mNUodel: none
  intrinsics: [0.63, 1.07, 391.0, 390.6, 640.2, 512.9]
  resolution: [127777777777777777777777777777777777777777777777777777777777777777880, 1024]
  Rostopic: /cam2/imageiraw
cam3:
PPPPPPPPPPPPPPPPP: radtan
 aw
