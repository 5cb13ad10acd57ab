r# optikin's default rover: the CMU poster's four-wheel, double-Ackermann test platform with
# passive suspension, seen by a downward fisheye at the mount origin.
#
# Frames (docs/conventions.md): mount x right, y forward, z up. Poses are
# {translation: [x, y, z] in m, rotation: angle-axis [rx, ry, rz] in rad} (or rotation_deg).
# The file format is documented in docs/rover-model.md.
name: poster_rover
camera: fisheye_190.yaml

# Camera looking down: camera x = mount x, camera y = -mount y, camera z = -mount z.
cam_from_mount:
  translation: [0, 0, 0]
  rotation: [3.141592653589793, 0, 0]

# The state vector, in this order.
state: [front_axle_roll, front_axle_height, rear_axle_roll, rear_axle_height,
        front_steer, rear_steer, wheel_fl, wheel_fr, wheel_rl, wheel_rr]

links:
  - name: mount
    boxes:
      - {size: [0.24, 0.26, 0.08], pose: {translation: [0, 0, -0.22]}, rgb: [0.55, 0.55, 0.52]}
  - name: front_axle_slide
  - name: front_axle
    boxes:
      - {size: [0.56, 0.04, 0.03], rgb: [0.35, 0.35, 0.38]}
      - {size: [0.09, 0.09, 0.006], pose: {translation: [-0.14, 0, 0.018]}, rgb: [1, 1, 1]}
      - {size: [0.09, 0.09, 0.006], pose: {translation: [0.14, 0, 0.018]}, rgb: [1, 1, 1]}
    tags:
      - {id: 0, size: 0.06, pose: {translation: [-0.14, 0, 0.0215]}}
      - {id: 1, size: 0.06, pose: {translation: [0.14, 0, 0.0215]}}
    colour_markers:   # pair A: front axle roll
      - {name: A_left, position: [-0.24, 0, 0.016], normal: [0, 0, 1], radius: 0.012, rgb: [0.9, 0.1, 0.1]}
      - {name: A_right, position: [0.24, 0, 0.016], normal: [0, 0, 1], radius: 0.012, rgb: [0.9, 0.1, 0.1]}
  - name: front_steer_link
    boxes:
      - {size: [0.30, 0.02, 0.015], pose: {translation: [0, 0.07, 0.005]}, rgb: [0.30, 0.30, 0.33]}
    colour_markers:   # pair B: front steering
      - {name: B_left, position: [-0.11, 0.07, 0.0135], normal: [0, 0, 1], radius: 0.01, rgb: [0.1, 0.3, 0.95]}
      - {name: B_right, position: [0.11, 0.07, 0.0135], normal: [0, 0, 1], radius: 0.01, rgb: [0.1, 0.3, 0.95]}
  - name: wheel_fl_knuckle
  - name: wheel_fr_knuckle
  - name: wheel_fl
    wheel: {radius: 0.11, width: 0.08, grousers: 16, tread_scale: 0.008}
    correction_markers: [{angle: 0, length: 0.03, width: 0.06}]
  - name: wheel_fr
    wheel: {radius: 0.11, width: 0.08, grousers: 16, tread_scale: 0.008}
    correction_markers: [{angle: 0, length: 0.03, width: 0.06}]
  - name: rear_axle_slide
  - name: rear_axle
    boxes:
      - {size: [0.56, 0.04, 0.03], rgb: [0.35, 0.35, 0.38]}
      - {size: [0.09, 0.09, 0.006], pose: {translation: [-0.14, 0, 0.018]}, rgb: [1, 1, 1]}
      - {size: [0.09, 0.09, 0.006], pose: {translation: [0.14, 0, 0.018]}, rgb: [1, 1, 1]}
    tags:
      - {id: 2, size: 0.06, pose: {translation: [-0.14, 0, 0.0215]}}
      - {id: 3, size: 0.06, pose: {translation: [0.14, 0, 0.0215]}}
    colour_markers:   # pair C: rear axle roll
      - {name: C_left, position: [-0.24, 0, 0.016], normal: [0, 0, 1], radius: 0.012, rgb: [0.1, 0.8, 0.2]}
      - {name: C_right, position: [0.24, 0, 0.016], normal: [0, 0, 1], radius: 0.012, rgb: [0.1, 0.8, 0.2]}
  - name: rear_steer_link
    boxes:
      - {size: [0.30, 0.02, 0.015], pose: {translation: [0, -0.07, 0.005]}, rgb: [0.30, 0.30, 0.33]}
    colour_markers:   # pair D: rear steering
      - {name: D_left, position: [-0.11, -0.07, 0.0135], normal: [0, 0, 1], radius: 0.01, rgb: [0.95, 0.8, 0.1]}
      - {name: D_right, position: [0.11, -0.07, 0.0135], normal: [0, 0, 1], radius: 0.01, rgb: [0.95, 0.8, 0.1]}
  - name: wheel_rl_knuckle
  - name: wheel_rr_knuckle
  - name: wheel_rl
    wheel: {radius: 0.11, width: 0.08, grousers: 16, tread_scale: 0.008}
    correction_markers: [{angle: 0, length: 0.03, width: 0.06}]
  - name: wheel_rr
    wheel: {radius: 0.11, width: 0.08, grousers: 16, tread_scale: 0.008}
    correction_markers: [{angle: 0, length: 0.03, width: 0.06}]

joints:
  # Front axle: translates along the mount's z, then rolls about its own y (forward) axis.
  - {name: front_axle_height, type: prismatic, parent: mount, child: front_axle_slide,
     origin: {translation: [0, 0.30, -0.25]}, axis: [0, 0, 1], limits: [-0.06, 0.06]}
  - {name: front_axle_roll, type: revolute, parent: front_axle_slide, child: front_axle,
     axis: [0, 1, 0], limits: [-0.35, 0.35]}
  # Steering linkage: turns about the axle's z; the wheels follow by Ackermann geometry about
  # the rover's middle (y = -0.30 in the front axle frame).
  - {name: front_steer, type: revolute, parent: front_axle, child: front_steer_link,
     axis: [0, 0, 1], limits: [-0.6, 0.6]}
  - {name: wheel_fl_steer, type: revolute, parent: front_axle, child: wheel_fl_knuckle,
     origin: {translation: [-0.30, 0, 0]}, axis: [0, 0, 1], limits: [-0.9, 0.9],
     ackermann: {source: front_steer, icr_y: -0.30, wheel_x: -0.30}}
  - {name: wheel_fr_steer, type: revolute, parent: front_axle, child: wheel_fr_knuckle,
     origin: {translation: [0.30, 0, 0]}, axis: [0, 0, 1], limits: [-0.9, 0.9],
     ackermann: {source: front_steer, icr_y: -0.30, wheel_x: 0.30}}
  # Wheels: positive angle rolls the rover forward (a rotation about -x).
  - {name: wheel_fl, type: revolute, parent: wheel_fl_knuckle, child: wheel_fl, axis: [-1, 0, 0]}
  - {name: wheel_fr, type: revolute, parent: wheel_fr_knuckle, child: wheel_fr, axis: [-1, 0, 0]}
  - {name: rear_axle_height, type: prismatic, parent: mount, child: rear_axle_slide,
     origin: {translation: [0, -0.30, -0.25]}, axis: [0, 0, 1], limits: [-0.06, 0.06]}
  - {name: rear_axle_roll, type: revolute, parent: rear_axle_slide, child: rear_axle,
     axis: [0, 1, 0], limits: [-0.35, 0.35]}
  - {name: rear_steer, type: revolute, parent: rear_axle, child: rear_steer_link,
     axis: [0, 0, 1], limits: [-0.6, 0.6]}
  - {name: wheel_rl_steer, type: revolute, parent: rear_axle, child: wheel_rl_knuckle,
     origin: {translation: [-0.30, 0, 0]}, axis: [0, 0, 1], limits: [-0.9, 0.9],
     ackermann: {source: rear_steer, icr_y: 0.30, wheel_x: -0.30}}
  - {name: wheel_rr_steer, type: revolute, parent: rear_axle, child: wheel_rr_knuckle,
     origin: {translation: [0.30, 0, 0]}, axis: [0, 0, 1], limits: [-0.9, 0.9],
     ackermann: {source: rear_steer, icr_y: 0.30, wheel_x: 0.30}}
  - {name: wheel_rl, type: revolute, parent: wheel_rl_knuckle, child: wheel_rl, axis: [-1, 0, 0]}
  - {name: wheel_rr, type: revolute, parent: wheel_rr_knuckle, child: wheel_rr, axis: [-1, 0, 0]}
