# A six-wheel rocker-bogie rover seen by the same downward fisheye at the mount origin: a rocker
# on each side pivoting about the body's x axis, the right rocker following the left through a
# differential (right = -left, a linear mimic), a bogie on the rear arm of each rocker, four
# steerable corner wheels (each with its own steering actuator: a state of its own) and two fixed
# middle wheels. tagStandard41h12 tags, printed 60 mm wide on white plates, sit on each rocker,
# each bogie and each steering knuckle; there are no colour markers.
#
# Frames (docs/conventions.md): mount x right, y forward, z up; the wheels stand on the ground at
# z = -0.36 (radius 0.09 m, centres at z = -0.27) with the suspension at zero. The file format is
# docs/rover-model.md; its URDF twin is data/urdf/rocker_bogie.urdf.
name: rocker_bogie
camera: fisheye_190.yaml

# Camera looking down: camera x = mount x, camera y = -mount y, camera z = -mount z.
cam_from_mount:
  translation: [0, 0, 0]
  rotation: [3.141592653589793, 0, 0]

state: [rocker_left, bogie_left, bogie_right, steer_fl, steer_fr, steer_rl, steer_rr,
        wheel_fl, wheel_fr, wheel_ml, wheel_mr, wheel_rl, wheel_rr]

links:
  - name: mount   # the body: an electronics box under the mast, the differential across it
    boxes:
      - {size: [0.22, 0.30, 0.08], pose: {translation: [0, 0, -0.22]}, rgb: [0.62, 0.60, 0.55]}
      - {size: [0.36, 0.03, 0.03], pose: {translation: [0, 0.06, -0.18]}, rgb: [0.30, 0.30, 0.33]}

  # Rockers: the pivot at the origin, the front arm out to the front knuckle, the rear arm down
  # to the bogie's pivot. The tag plate sits on the front arm.
  - name: rocker_left
    boxes:
      - {size: [0.035, 0.30, 0.025], pose: {translation: [0, 0.12, -0.01]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.10, 0.03, 0.02], pose: {translation: [-0.04, 0.26, 0.02]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.035, 0.22, 0.025], pose: {translation: [0, -0.10, -0.025]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.07, 0.07, 0.006], pose: {translation: [0, 0.12, 0.0055]}, rgb: [1, 1, 1]}
    tags:
      - {id: 0, family: tagStandard41h12, size: 0.033333, pose: {translation: [0, 0.12, 0.009]}}
  - name: rocker_right
    boxes:
      - {size: [0.035, 0.30, 0.025], pose: {translation: [0, 0.12, -0.01]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.10, 0.03, 0.02], pose: {translation: [0.04, 0.26, 0.02]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.035, 0.22, 0.025], pose: {translation: [0, -0.10, -0.025]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.07, 0.07, 0.006], pose: {translation: [0, 0.12, 0.0055]}, rgb: [1, 1, 1]}
    tags:
      - {id: 1, family: tagStandard41h12, size: 0.033333, pose: {translation: [0, 0.12, 0.009]}}

  # Bogies: the pivot at the origin, the middle wheel's axle ahead, the rear knuckle behind.
  - name: bogie_left
    boxes:
      - {size: [0.035, 0.34, 0.025], pose: {translation: [0, -0.02, -0.01]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.025, 0.025, 0.04], pose: {translation: [0, 0.14, -0.025]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.10, 0.02, 0.02], pose: {translation: [-0.07, 0.14, -0.04]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.025, 0.025, 0.08], pose: {translation: [0, -0.18, 0.03]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.10, 0.03, 0.02], pose: {translation: [-0.04, -0.18, 0.07]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.07, 0.07, 0.006], pose: {translation: [0, -0.08, 0.0055]}, rgb: [1, 1, 1]}
    tags:
      - {id: 2, family: tagStandard41h12, size: 0.033333, pose: {translation: [0, -0.08, 0.009]}}
  - name: bogie_right
    boxes:
      - {size: [0.035, 0.34, 0.025], pose: {translation: [0, -0.02, -0.01]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.025, 0.025, 0.04], pose: {translation: [0, 0.14, -0.025]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.10, 0.02, 0.02], pose: {translation: [0.07, 0.14, -0.04]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.025, 0.025, 0.08], pose: {translation: [0, -0.18, 0.03]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.10, 0.03, 0.02], pose: {translation: [0.04, -0.18, 0.07]}, rgb: [0.35, 0.35, 0.38]}
      - {size: [0.07, 0.07, 0.006], pose: {translation: [0, -0.08, 0.0055]}, rgb: [1, 1, 1]}
    tags:
      - {id: 3, family: tagStandard41h12, size: 0.033333, pose: {translation: [0, -0.08, 0.009]}}

  # Steering knuckles: a column 6 cm inboard of the wheel's centre (the steering axis), from
  # 11 cm above the wheel's centre down to its axle, so that nothing crosses over the tread. The
  # tag (printed 80 mm wide) sits on a post on top, on the side away from the middle of the
  # rover, tilted by 45 deg towards the mast camera (as a team would mount it to be seen).
  - name: knuckle_fl
    boxes:
      - {size: [0.09, 0.09, 0.006], pose: {translation: [0, 0.07, 0.05], rotation: [0.6008, 0.5059, 0]}, rgb: [1, 1, 1]}
      - {size: [0.02, 0.03, 0.15], pose: {translation: [0, 0, -0.035]}, rgb: [0.30, 0.30, 0.33]}
      - {size: [0.03, 0.02, 0.02], pose: {translation: [-0.02, 0, -0.11]}, rgb: [0.30, 0.30, 0.33]}
      - {size: [0.015, 0.06, 0.01], pose: {translation: [0, 0.04, 0.015]}, rgb: [0.30, 0.30, 0.33]}
    tags:
      - {id: 4, family: tagStandard41h12, size: 0.044444, pose: {translation: [0.00159, 0.06811, 0.05247], rotation: [0.6008, 0.5059, 0]}}
  - name: knuckle_fr
    boxes:
      - {size: [0.09, 0.09, 0.006], pose: {translation: [0, 0.07, 0.05], rotation: [0.6008, -0.5059, 0]}, rgb: [1, 1, 1]}
      - {size: [0.02, 0.03, 0.15], pose: {translation: [0, 0, -0.035]}, rgb: [0.30, 0.30, 0.33]}
      - {size: [0.03, 0.02, 0.02], pose: {translation: [0.02, 0, -0.11]}, rgb: [0.30, 0.30, 0.33]}
      - {size: [0.015, 0.06, 0.01], pose: {translation: [0, 0.04, 0.015]}, rgb: [0.30, 0.30, 0.33]}
    tags:
      - {id: 5, family: tagStandard41h12, size: 0.044444, pose: {translation: [-0.00159, 0.06811, 0.05247], rotation: [0.6008, -0.5059, 0]}}
  - name: knuckle_rl
    boxes:
      - {size: [0.09, 0.09, 0.006], pose: {translation: [0, -0.07, 0.05], rotation: [-0.6008, 0.5059, 0]}, rgb: [1, 1, 1]}
      - {size: [0.02, 0.03, 0.15], pose: {translation: [0, 0, -0.035]}, rgb: [0.30, 0.30, 0.33]}
      - {size: [0.03, 0.02, 0.02], pose: {translation: [-0.02, 0, -0.11]}, rgb: [0.30, 0.30, 0.33]}
      - {size: [0.015, 0.06, 0.01], pose: {translation: [0, -0.04, 0.015]}, rgb: [0.30, 0.30, 0.33]}
    tags:
      - {id: 6, family: tagStandard41h12, size: 0.044444, pose: {translation: [0.00159, -0.06811, 0.05247], rotation: [-0.6008, 0.5059, 0]}}
  - name: knuckle_rr
    boxes:
      - {size: [0.09, 0.09, 0.006], pose: {translation: [0, -0.07, 0.05], rotation: [-0.6008, -0.5059, 0]}, rgb: [1, 1, 1]}
      - {size: [0.02, 0.03, 0.15], pose: {translation: [0, 0, -0.035]}, rgb: [0.30, 0.30, 0.33]}
      - {size: [0.03, 0.02, 0.02], pose: {translation: [0.02, 0, -0.11]}, rgb: [0.30, 0.30, 0.33]}
      - {size: [0.015, 0.06, 0.01], pose: {translation: [0, -0.04, 0.015]}, rgb: [0.30, 0.30, 0.33]}
    tags:
      - {id: 7, family: tagStandard41h12, size: 0.044444, pose: {translation: [-0.00159, -0.06811, 0.05247], rotation: [-0.6008, -0.5059, 0]}}

  # Wheels (r = 0.09 m, 16 grousers), one white correction marker each.
  - name: wheel_fl
    wheel: {radius: 0.09, width: 0.07, grousers: 16, tread_scale: 0.007}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  - name: wheel_fr
    wheel: {radius: 0.09, width: 0.07, grousers: 16, tread_scale: 0.007}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  - name: wheel_ml
    wheel: {radius: 0.09, width: 0.07, grousers: 16, tread_scale: 0.007}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  - name: wheel_mr
    wheel: {radius: 0.09, width: 0.07, grousers: 16, tread_scale: 0.007}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  - name: wheel_rl
    wheel: {radius: 0.09, width: 0.07, grousers: 16, tread_scale: 0.007}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]
  - name: wheel_rr
    wheel: {radius: 0.09, width: 0.07, grousers: 16, tread_scale: 0.007}
    correction_markers: [{angle: 0, length: 0.03, width: 0.05}]

joints:
  # The differential: both rockers turn about the mount's x axis (positive: front end up), the
  # right one by as much as the left the other way.
  - {name: rocker_left, type: revolute, parent: mount, child: rocker_left,
     origin: {translation: [-0.18, 0.06, -0.18]}, axis: [1, 0, 0], limits: [-0.35, 0.35]}
  - {name: rocker_right, type: revolute, parent: mount, child: rocker_right,
     origin: {translation: [0.18, 0.06, -0.18]}, axis: [1, 0, 0], limits: [-0.35, 0.35],
     mimic: {source: rocker_left, multiplier: -1}}
  # Bogies on the rockers' rear arms (positive: front end, the middle wheel, up).
  - {name: bogie_left, type: revolute, parent: rocker_left, child: bogie_left,
     origin: {translation: [0, -0.20, -0.05]}, axis: [1, 0, 0], limits: [-0.5, 0.5]}
  - {name: bogie_right, type: revolute, parent: rocker_right, child: bogie_right,
     origin: {translation: [0, -0.20, -0.05]}, axis: [1, 0, 0], limits: [-0.5, 0.5]}
  # Corner steering about each knuckle's z (positive: turns left).
  - {name: steer_fl, type: revolute, parent: rocker_left, child: knuckle_fl,
     origin: {translation: [-0.08, 0.26, 0.02]}, axis: [0, 0, 1], limits: [-0.9, 0.9]}
  - {name: steer_fr, type: revolute, parent: rocker_right, child: knuckle_fr,
     origin: {translation: [0.08, 0.26, 0.02]}, axis: [0, 0, 1], limits: [-0.9, 0.9]}
  - {name: steer_rl, type: revolute, parent: bogie_left, child: knuckle_rl,
     origin: {translation: [-0.08, -0.18, 0.07]}, axis: [0, 0, 1], limits: [-0.9, 0.9]}
  - {name: steer_rr, type: revolute, parent: bogie_right, child: knuckle_rr,
     origin: {translation: [0.08, -0.18, 0.07]}, axis: [0, 0, 1], limits: [-0.9, 0.9]}
  # Wheels: positive angle rolls the rover forward (a rotation about -x).
  - {name: wheel_fl, type: revolute, parent: knuckle_fl, child: wheel_fl,
     origin: {translation: [-0.06, 0, -0.11]}, axis: [-1, 0, 0]}
  - {name: wheel_fr, type: revolute, parent: knuckle_fr, child: wheel_fr,
     origin: {translation: [0.06, 0, -0.11]}, axis: [-1, 0, 0]}
  - {name: wheel_ml, type: revolute, parent: bogie_left, child: wheel_ml,
     origin: {translation: [-0.14, 0.14, -0.04]}, axis: [-1, 0, 0]}
  - {name: wheel_mr, type: revolute, parent: bogie_right, child: wheel_mr,
     origin: {translation: [0.14, 0.14, -0.04]}, axis: [-1, 0, 0]}
  - {name: wheel_rl, type: revolute, parent: knuckle_rl, child: wheel_rl,
     origin: {translation: [-0.06, 0, -0.11]}, axis: [-1, 0, 0]}
  - {name: wheel_rr, type: revolute, parent: knuckle_rr, child: wheel_rr,
     origin: {translation: [0.06, 0, -0.11]}, axis: [-1, 0, 0]}
