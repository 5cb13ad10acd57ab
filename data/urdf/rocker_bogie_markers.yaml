# What rocker_bogie.urdf cannot say about the rocker-bogie rover (calib/rocker_bogie.yaml): the
# camera, the state, and the tags and wheels on the links (by URDF link name). `optikin rover
# import rocker_bogie.urdf --markers rocker_bogie_markers.yaml --out rover.yaml` gives its
# kinematics to 1e-12 (tests/io/urdf_import_test.cc). The format: docs/rover-model.md.
camera: ../../calib/fisheye_190.yaml
camera_link: mast_camera_optical   # the camera frame: x right, y down in the image, z forward

state: [rocker_left, bogie_left, bogie_right, steer_fl, steer_fr, steer_rl, steer_rr,
        wheel_fl, wheel_fr, wheel_ml, wheel_mr, wheel_rl, wheel_rr]

links:
  rocker_left:
    tags:
      - {family: tagStandard41h12, id: 0, pose: {translation: [0, 0.12, 0.009]}, size: 0.033333}
  rocker_right:
    tags:
      - {family: tagStandard41h12, id: 1, pose: {translation: [0, 0.12, 0.009]}, size: 0.033333}
  bogie_left:
    tags:
      - {family: tagStandard41h12, id: 2, pose: {translation: [0, -0.08, 0.009]}, size: 0.033333}
  bogie_right:
    tags:
      - {family: tagStandard41h12, id: 3, pose: {translation: [0, -0.08, 0.009]}, size: 0.033333}
  knuckle_fl:
    tags:
      - {family: tagStandard41h12, id: 4, pose: {rotation: [0.6008, 0.5059, 0], translation: [0.00159, 0.06811, 0.05247]}, size: 0.044444}
  knuckle_fr:
    tags:
      - {family: tagStandard41h12, id: 5, pose: {rotation: [0.6008, -0.5059, 0], translation: [-0.00159, 0.06811, 0.05247]}, size: 0.044444}
  knuckle_rl:
    tags:
      - {family: tagStandard41h12, id: 6, pose: {rotation: [-0.6008, 0.5059, 0], translation: [0.00159, -0.06811, 0.05247]}, size: 0.044444}
  knuckle_rr:
    tags:
      - {family: tagStandard41h12, id: 7, pose: {rotation: [-0.6008, -0.5059, 0], translation: [-0.00159, -0.06811, 0.05247]}, size: 0.044444}
  wheel_fl:
    wheel: {grousers: 16, radius: 0.09, tread_scale: 0.007, width: 0.07}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  wheel_fr:
    wheel: {grousers: 16, radius: 0.09, tread_scale: 0.007, width: 0.07}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  wheel_ml:
    wheel: {grousers: 16, radius: 0.09, tread_scale: 0.007, width: 0.07}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  wheel_mr:
    wheel: {grousers: 16, radius: 0.09, tread_scale: 0.007, width: 0.07}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  wheel_rl:
    wheel: {grousers: 16, radius: 0.09, tread_scale: 0.007, width: 0.07}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  wheel_rr:
    wheel: {grousers: 16, radius: 0.09, tread_scale: 0.007, width: 0.07}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
