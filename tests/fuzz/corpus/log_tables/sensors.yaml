s# The reference sensors' noise: one standard deviation per joint [rad, m] (docs/log-format.md).
sensors:
  front_axle_height: {sigma: 0.0005, rate_hz: 50}
  front_axle_roll: {sigma: 0.0026, rate_hz: 100}
  front_steer: {sigma: 0.0035, rate_hz: 50}
  rear_axle_height: {sigma: 0.0005, rate_hz: 50}
  rear_axle_roll: {sigma: 0.0026, rate_hz: 100}
  rear_steer: {sigma: 0.0035, rate_hz: 50}
  wheel_fl: {sigma: 0.0004428221104, rate_hz: 50}
  wheel_fr: {sigma: 0.0004428221104, rate_hz: 50}
  wheel_rl: {sigma: 0.0004428221104, rate_hz: 50}
  wheel_rr: {sigma: 0.0004428221104, rate_hz: 50}
