# JointState names of rover.bag -> calib/rover.yaml's states (docs/log-format.md)
joints:
  front_axle_roll_joint: front_axle_roll
  front_axle_slide: front_axle_height
  rear_axle_roll_joint: rear_axle_roll
  rear_axle_slide: rear_axle_height
  front_steering_joint: front_steer
  rear_steering_joint: {state: rear_steer, scale: -1}
  wheel_fl_joint: wheel_fl
  wheel_fr_joint: wheel_fr
  wheel_rl_joint: wheel_rl
  wheel_rr_joint: wheel_rr
