// Plausible driving over rough terrain: every joint of the rover as a smooth function of time,
// the rover's path on the ground, and wheel angles consistent with the driving speed and the
// Ackermann geometry. Presets echo the poster's logs. Any rover: the default rover's named axle
// joints follow smooth random signals; other rovers' steering joints turn about one centre and
// their suspension joints (a rocker-bogie's rockers and bogies) follow rocks on the ground.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "optikin/kinematics/rover_model.h"
#include "optikin/sim/renderer.h"

namespace optikin::sim {

struct TrajectoryOptions {
  double duration_s = 10;
  double max_roll = DegToRad(12);   // [rad] axle roll amplitude bound
  double max_height = 0.04;         // [m] axle height amplitude bound
  double max_steer = DegToRad(30);  // [rad] steering bound
  double mean_speed = 0.2;          // [m/s] typical driving speed
  double roughness = 1.0;           // scales roll and height motion, and rocks (0: flat ground)
  bool excite_all = false;          // calibration manoeuvre: sweep every joint through its range
  std::map<std::string, double> wheel_start;  // [rad] wheel angles at t = 0, by state name
  double ground_z = -0.36;  // [m] the ground plane in the mount frame (rocks stand on it)
  std::uint64_t seed = 1;
};

// What moves each state joint in a trajectory.
enum class DriveRole {
  kWheel,       // its child is a wheel: it rolls with the ground
  kSteering,    // front_steer or rear_steer, or a revolute joint about the mount's z (at rest)
                // with a wheel below it: turns so that its wheels roll about the turning centre
  kSuspension,  // front/rear_axle_roll or _height, or any other joint with a wheel below it
  kOther,       // nothing below it touches the ground: stays at zero
};
// One role per state, in state order.
std::vector<DriveRole> DriveRoles(const kinematics::RoverModel& rover);
// The lowest wheel's bottom at the zero state in the mount frame [m] (where the ground is), or
// `fallback` for a rover without wheels.
double RestGroundZ(const kinematics::RoverModel& rover, double fallback);

// Names of the presets: short, dataset1, dataset2, dataset3, calibration.
std::vector<std::string> TrajectoryPresets();
// The options of a preset (duration, seed offset, excitation); throws UsageError when unknown.
TrajectoryOptions PresetOptions(const std::string& preset, std::uint64_t seed);

// A trajectory sampled finely (200 Hz) and interpolated linearly in between.
class Trajectory {
 public:
  // Joints named front/rear_axle_roll, _height and front/rear_steer follow the default rover's
  // signals. Other steering joints (DriveRoles) turn so that their wheels roll about the turning
  // centre on the mount's x axis. Other suspension joints rest the wheels on rocks along the
  // path (least squares over all wheels; the mount stays level above the plane); in the
  // calibration preset they sweep their ranges instead. Wheel angles integrate each wheel's
  // rolling speed.
  Trajectory(const kinematics::RoverModel& rover, const TrajectoryOptions& options);

  double duration_s() const { return duration_s_; }
  // The state vector at time t [s] (clamped to [0, duration]); wheel angles are unwrapped.
  std::vector<double> StateAt(double t_s) const;
  GroundPose GroundAt(double t_s) const;

 private:
  double dt_ = 0.005;
  double duration_s_ = 0;
  int num_states_ = 0;
  std::vector<double> states_;  // row-major, num_states_ per sample
  std::vector<GroundPose> grounds_;
};

}  // namespace optikin::sim
