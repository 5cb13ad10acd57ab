# What default_rover.urdf cannot say about optikin's default rover (calib/rover.yaml): the camera,
# the state, the Ackermann knuckles, and the markers and wheels on the links (by URDF link
# name). `optikin rover import default_rover.urdf --markers default_rover_markers.yaml --out
# rover.yaml` gives the default rover's kinematics to 1e-12 (tests/io/urdf_import_test.cc).
# The format: docs/rover-model.md, "From a URDF".
camera: ../../calib/fisheye_190.yaml
camera_link: fisheye_optical      # the camera frame: x right, y down in the image, z forward

state: [front_axle_roll, front_axle_height, rear_axle_roll, rear_axle_height,
        front_steer, rear_steer, wheel_fl, wheel_fr, wheel_rl, wheel_rr]

joints:
  wheel_fl_steer: {ackermann: {source: front_steer, icr_y: -0.30, wheel_x: -0.30}}
  wheel_fr_steer: {ackermann: {source: front_steer, icr_y: -0.30, wheel_x: 0.30}}
  wheel_rl_steer: {ackermann: {source: rear_steer, icr_y: 0.30, wheel_x: -0.30}}
  wheel_rr_steer: {ackermann: {source: rear_steer, icr_y: 0.30, wheel_x: 0.30}}

links:
  front_axle:
    tags:
      - {id: 0, size: 0.06, pose: {translation: [-0.14, 0, 0.0215]}}
      - {id: 1, size: 0.06, pose: {translation: [0.14, 0, 0.0215]}}
    colour_markers:   # pair A: front axle roll
      - {name: A_left, position: [-0.24, 0, 0.016], normal: [0, 0, 1], radius: 0.012, rgb: [0.9, 0.1, 0.1]}
      - {name: A_right, position: [0.24, 0, 0.016], normal: [0, 0, 1], radius: 0.012, rgb: [0.9, 0.1, 0.1]}
  front_steer_link:
    colour_markers:   # pair B: front steering
      - {name: B_left, position: [-0.11, 0.07, 0.0135], normal: [0, 0, 1], radius: 0.01, rgb: [0.1, 0.3, 0.95]}
      - {name: B_right, position: [0.11, 0.07, 0.0135], normal: [0, 0, 1], radius: 0.01, rgb: [0.1, 0.3, 0.95]}
  rear_axle:
    tags:
      - {id: 2, size: 0.06, pose: {translation: [-0.14, 0, 0.0215]}}
      - {id: 3, size: 0.06, pose: {translation: [0.14, 0, 0.0215]}}
    colour_markers:   # pair C: rear axle roll
      - {name: C_left, position: [-0.24, 0, 0.016], normal: [0, 0, 1], radius: 0.012, rgb: [0.1, 0.8, 0.2]}
      - {name: C_right, position: [0.24, 0, 0.016], normal: [0, 0, 1], radius: 0.012, rgb: [0.1, 0.8, 0.2]}
  rear_steer_link:
    colour_markers:   # pair D: rear steering
      - {name: D_left, position: [-0.11, -0.07, 0.0135], normal: [0, 0, 1], radius: 0.01, rgb: [0.95, 0.8, 0.1]}
      - {name: D_right, position: [0.11, -0.07, 0.0135], normal: [0, 0, 1], radius: 0.01, rgb: [0.95, 0.8, 0.1]}
  wheel_fl:
    wheel: {radius: 0.11, width: 0.08, grousers: 16, tread_scale: 0.008}
    correction_markers: [{angle: 0, length: 0.03, width: 0.06}]
  wheel_fr:
    wheel: {radius: 0.11, width: 0.08, grousers: 16, tread_scale: 0.008}
    correction_markers: [{angle: 0, length: 0.03, width: 0.06}]
  wheel_rl:
    wheel: {radius: 0.11, width: 0.08, grousers: 16, tread_scale: 0.008}
    correction_markers: [{angle: 0, length: 0.03, width: 0.06}]
  wheel_rr:
    wheel: {radius: 0.11, width: 0.08, grousers: 16, tread_scale: 0.008}
    correction_markers: [{angle: 0, length: 0.03, width: 0.06}]
