#include "optikin/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Dense>

#include "optikin/core/error.h"
#include "terrain.h"

namespace optikin::sim {

std::vector<std::string> TrajectoryPresets() {
  return {"short", "dataset1", "dataset2", "dataset3", "calibration"};
}

TrajectoryOptions PresetOptions(const std::string& preset, std::uint64_t seed) {
  TrajectoryOptions o;
  o.seed = seed;
  if (preset == "short") {
    o.duration_s = 10;
  } else if (preset == "dataset1") {
    o.duration_s = 82;
    o.seed = seed * 1000 + 1;
  } else if (preset == "dataset2") {
    o.duration_s = 170;
    o.seed = seed * 1000 + 2;
  } else if (preset == "dataset3") {
    o.duration_s = 257;
    o.seed = seed * 1000 + 3;
  } else if (preset == "calibration") {
    o.duration_s = 120;
    o.excite_all = true;
    o.seed = seed * 1000 + 4;
  } else {
    throw UsageError("unknown preset '" + preset +
                     "': expected short, dataset1, dataset2, dataset3 or calibration");
  }
  return o;
}

namespace {

// Band-limited random signal in [-1, 1]: a sum of sinusoids with random frequencies in
// [f_lo, f_hi] Hz and random phases, normalised by the sum of amplitudes.
struct Smooth {
  std::vector<double> f, phase, amp;
  Smooth(std::mt19937_64& rng, int n, double f_lo, double f_hi) {
    std::uniform_real_distribution<double> uf(f_lo, f_hi), up(0, 2 * kPi), ua(0.5, 1.0);
    double total = 0;
    for (int i = 0; i < n; ++i) {
      f.push_back(uf(rng));
      phase.push_back(up(rng));
      amp.push_back(ua(rng));
      total += amp.back();
    }
    for (double& a : amp) a /= total;
  }
  double operator()(double t) const {
    double s = 0;
    for (std::size_t i = 0; i < f.size(); ++i)
      s += amp[i] * std::sin(2 * kPi * f[i] * t + phase[i]);
    return s;
  }
};

// Driving pattern for steering: holds of random length at random targets, joined by smooth
// (cosine) transitions. Values in [-1, 1].
struct Segments {
  std::vector<double> t, v;
  Segments(std::mt19937_64& rng, double duration, double hold_lo, double hold_hi) {
    std::uniform_real_distribution<double> hold(hold_lo, hold_hi), target(-1, 1), coin(0, 1);
    double now = 0;
    t.push_back(0);
    v.push_back(0);
    while (now < duration + hold_hi) {
      now += hold(rng);
      t.push_back(now);
      v.push_back(coin(rng) < 0.3 ? 0.0 : target(rng));  // straight driving a third of the time
    }
  }
  double operator()(double x) const {
    const auto it = std::upper_bound(t.begin(), t.end(), x);
    if (it == t.begin()) return v.front();
    if (it == t.end()) return v.back();
    const std::size_t i = std::size_t(it - t.begin());
    const double a = (x - t[i - 1]) / (t[i] - t[i - 1]);
    // Hold for the first half of the segment, then turn smoothly to the next target.
    const double s = a < 0.5 ? 0.0 : 0.5 - 0.5 * std::cos(2 * kPi * (a - 0.5));
    return v[i - 1] + s * (v[i] - v[i - 1]);
  }
};

// Per link: the joint whose child it is (-1 for the mount).
std::vector<int> JointAbove(const kinematics::RoverModel& r) {
  std::vector<int> out(r.links.size(), -1);
  for (std::size_t j = 0; j < r.joints.size(); ++j)
    out[std::size_t(r.joint_child_link[j])] = int(j);
  return out;
}

// Per joint: whether a wheel hangs at or below its child.
std::vector<char> WheelBelow(const kinematics::RoverModel& r) {
  const std::vector<int> above = JointAbove(r);
  std::vector<char> out(r.joints.size(), 0);
  for (std::size_t l = 0; l < r.links.size(); ++l) {
    if (!r.links[l].wheel) continue;
    for (int j = above[l]; j >= 0; j = above[std::size_t(r.joint_parent_link[std::size_t(j)])])
      out[std::size_t(j)] = 1;
  }
  return out;
}

bool IsNamed(const std::string& n) {
  return n == "front_axle_roll" || n == "rear_axle_roll" || n == "front_axle_height" ||
         n == "rear_axle_height" || n == "front_steer" || n == "rear_steer";
}

// A joint's axis in the mount frame at the zero state.
Vec3d AxisInMount(const kinematics::RoverModel& r, const std::vector<kinematics::Rigid3d>& rest,
                  std::size_t j) {
  return rest[std::size_t(r.joint_parent_link[j])].R * r.joints[j].parent_from_joint.R *
         r.joints[j].axis;
}

// [s] The time constant of the suspension's response to the terrain.
constexpr double kSuspensionLag_s = 0.06;

// The generic drivers of a rover's steering and suspension joints.
struct SteerRef {
  int state;
  double x, y, sign, lo, hi;  // the joint's origin in the mount frame at rest; axis up (+1) or down
};
struct SuspensionRef {
  int state;
  double lo, hi, amplitude, period_s, phase;
};

// Raises each wheel onto the terrain by the suspension joints (Gauss-Newton, least squares over
// every wheel, a weak pull towards zero for what no wheel decides), from q's current values.
class SuspensionSolver {
 public:
  struct Wheel {
    int link, knuckle;
    double radius;
  };
  SuspensionSolver(const kinematics::RoverModel& rover, std::vector<SuspensionRef> refs,
                   std::vector<Wheel> wheels, const Terrain& terrain, double ground_z)
      : rover_(rover),
        refs_(std::move(refs)),
        wheels_(std::move(wheels)),
        terrain_(terrain),
        ground_z_(ground_z) {}

  void Solve(const GroundPose& g, std::vector<double>* q) {
    const std::size_t m = wheels_.size(), n = refs_.size();
    if (m == 0 || n == 0) return;
    Eigen::VectorXd e(m), e1(m);
    Eigen::MatrixXd J(m, n);
    constexpr double kStep = 1e-6, kPull = 1e-4;
    for (int iter = 0; iter < 3; ++iter) {
      Residuals(g, *q, &e);
      for (std::size_t c = 0; c < n; ++c) {
        double& u = (*q)[std::size_t(refs_[c].state)];
        u += kStep;
        Residuals(g, *q, &e1);
        u -= kStep;
        J.col(Eigen::Index(c)) = (e1 - e) / kStep;
      }
      Eigen::VectorXd u(n);
      for (std::size_t c = 0; c < n; ++c) u[Eigen::Index(c)] = (*q)[std::size_t(refs_[c].state)];
      const Eigen::MatrixXd A = J.transpose() * J + kPull * Eigen::MatrixXd::Identity(n, n);
      const Eigen::VectorXd step = A.ldlt().solve(-(J.transpose() * e + kPull * u));
      for (std::size_t c = 0; c < n; ++c) {
        const SuspensionRef& r = refs_[c];
        double& v = (*q)[std::size_t(r.state)];
        v = std::clamp(v + step[Eigen::Index(c)], r.lo, r.hi);
      }
      if (step.norm() < 1e-9) break;
    }
  }

 private:
  // Each wheel centre's height above where the terrain would hold it [m].
  void Residuals(const GroundPose& g, const std::vector<double>& q, Eigen::VectorXd* e) {
    kinematics::ForwardKinematics(rover_, q.data(), &poses_);
    const double c = std::cos(g.heading), s = std::sin(g.heading);
    for (std::size_t i = 0; i < wheels_.size(); ++i) {
      const Wheel& w = wheels_[i];
      const Vec3d p = poses_[std::size_t(w.link)].t;
      Vec3d d = poses_[std::size_t(w.knuckle)].R.col(1);
      const double dn = std::hypot(d[0], d[1]);
      d = dn > 1e-9 ? Vec3d(d[0] / dn, d[1] / dn, 0) : Vec3d(0, 1, 0);
      const double wx = g.x + c * p[0] - s * p[1], wy = g.y + s * p[0] + c * p[1];
      const double dx = c * d[0] - s * d[1], dy = s * d[0] + c * d[1];
      (*e)[Eigen::Index(i)] =
          p[2] - (ground_z_ + terrain_.WheelCentreHeight(wx, wy, dx, dy, w.radius));
    }
  }

  const kinematics::RoverModel& rover_;
  std::vector<SuspensionRef> refs_;
  std::vector<Wheel> wheels_;
  const Terrain& terrain_;
  double ground_z_;
  std::vector<kinematics::Rigid3d> poses_;
};

}  // namespace

std::vector<DriveRole> DriveRoles(const kinematics::RoverModel& rover) {
  std::vector<DriveRole> roles(std::size_t(rover.num_states()), DriveRole::kOther);
  const std::vector<char> below = WheelBelow(rover);
  std::vector<double> zero(std::size_t(rover.num_states()), 0.0);
  std::vector<kinematics::Rigid3d> rest;
  kinematics::ForwardKinematics(rover, zero.data(), &rest);
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    const int s = rover.joint_state_index[j];
    if (s < 0) continue;
    const kinematics::Joint& joint = rover.joints[j];
    DriveRole& role = roles[std::size_t(s)];
    if (rover.links[std::size_t(rover.joint_child_link[j])].wheel) {
      role = DriveRole::kWheel;
    } else if (joint.name == "front_steer" || joint.name == "rear_steer") {
      role = DriveRole::kSteering;
    } else if (IsNamed(joint.name)) {
      role = DriveRole::kSuspension;
    } else {
      bool wheel_below = below[j] != 0;
      for (std::size_t m = 0; m < rover.joints.size(); ++m)
        if (rover.joint_mimic_source[m] == int(j) && below[m]) wheel_below = true;
      if (!wheel_below) continue;
      const bool vertical = joint.type == kinematics::JointType::kRevolute &&
                            std::abs(AxisInMount(rover, rest, j)[2]) > 0.9;
      role = vertical ? DriveRole::kSteering : DriveRole::kSuspension;
    }
  }
  return roles;
}

double RestGroundZ(const kinematics::RoverModel& rover, double fallback) {
  std::vector<double> zero(std::size_t(rover.num_states()), 0.0);
  std::vector<kinematics::Rigid3d> rest;
  kinematics::ForwardKinematics(rover, zero.data(), &rest);
  double z = std::numeric_limits<double>::infinity();
  for (std::size_t l = 0; l < rover.links.size(); ++l) {
    if (!rover.links[l].wheel) continue;
    const Vec3d axis = rest[l].R.col(0);
    const double r = rover.links[l].wheel->radius;
    z = std::min(z, rest[l].t[2] - r * std::sqrt(std::max(0.0, 1 - axis[2] * axis[2])));
  }
  return std::isfinite(z) ? z : fallback;
}

Trajectory::Trajectory(const kinematics::RoverModel& rover, const TrajectoryOptions& o)
    : duration_s_(o.duration_s), num_states_(rover.num_states()) {
  if (!(o.duration_s > 0)) throw UsageError("trajectory duration must be positive");
  std::mt19937_64 rng(o.seed);
  const int fr = rover.StateIndex("front_axle_roll"), rr = rover.StateIndex("rear_axle_roll");
  const int fh = rover.StateIndex("front_axle_height"), rh = rover.StateIndex("rear_axle_height");
  const int fs = rover.StateIndex("front_steer"), rs = rover.StateIndex("rear_steer");
  const Smooth roll_f(rng, 5, 0.03, 0.4), roll_r(rng, 5, 0.03, 0.4);
  const Smooth height_f(rng, 5, 0.05, 0.5), height_r(rng, 5, 0.05, 0.5);
  const Smooth speed(rng, 4, 0.01, 0.08), steer_wobble(rng, 3, 0.1, 0.5);
  const Segments steer(rng, o.duration_s, 4.0, 12.0);
  const double rough = o.roughness;

  // Wheels: links with a wheel cylinder whose joint is a state.
  struct WheelRef {
    int state, knuckle, link, joint;  // its state, the link it spins on (its heading), its link
    double radius;
  };
  std::vector<WheelRef> wheels;
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    const int child = rover.joint_child_link[j];
    const int s = rover.joint_state_index[j];
    if (s >= 0 && rover.links[std::size_t(child)].wheel)
      wheels.push_back({s, rover.joint_parent_link[j], child, int(j),
                        rover.links[std::size_t(child)].wheel->radius});
  }
  std::vector<double> zero(std::size_t(num_states_), 0.0);
  std::vector<kinematics::Rigid3d> rest;
  kinematics::ForwardKinematics(rover, zero.data(), &rest);

  // Steering and suspension joints other than the default rover's named ones.
  const std::vector<DriveRole> roles = DriveRoles(rover);
  std::vector<SteerRef> steers;
  std::vector<SuspensionRef> suspension;
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    const int s = rover.joint_state_index[j];
    if (s < 0 || IsNamed(rover.joints[j].name)) continue;
    const kinematics::Joint& joint = rover.joints[j];
    const Vec3d at = rest[std::size_t(rover.joint_child_link[j])].t;
    if (roles[std::size_t(s)] == DriveRole::kSteering) {
      const double sign = AxisInMount(rover, rest, j)[2] > 0 ? 1.0 : -1.0;
      steers.push_back({s, at[0], at[1], sign, joint.lower, joint.upper});
    } else if (roles[std::size_t(s)] == DriveRole::kSuspension) {
      const double range = 0.8 * std::min(std::abs(joint.lower), std::abs(joint.upper));
      const bool prismatic = joint.type == kinematics::JointType::kPrismatic;
      const double cap = prismatic ? o.max_height : o.max_roll;
      static constexpr double kPeriods[] = {17, 13, 11, 19, 23, 29, 31};
      const std::size_t i = suspension.size();
      suspension.push_back(
          {s, joint.lower, joint.upper, std::min(range, cap), kPeriods[i % 7], double(i)});
    }
  }

  // Half wheelbase for the yaw rate: the distance between the steering axles' origins / 2.
  double half_base = 0.3;
  if (fs >= 0 && rs >= 0) {
    const int lf = rover.joint_child_link[std::size_t(rover.JointIndex("front_steer"))];
    const int lr = rover.joint_child_link[std::size_t(rover.JointIndex("rear_steer"))];
    half_base = std::max(0.05, 0.5 * (rest[std::size_t(lf)].t - rest[std::size_t(lr)].t).norm());
  } else if (!steers.empty()) {
    double lo = steers[0].y, hi = steers[0].y;
    for (const SteerRef& r : steers) lo = std::min(lo, r.y), hi = std::max(hi, r.y);
    half_base = std::max(0.05, 0.5 * (hi - lo));
  }

  const int n = int(std::ceil(o.duration_s / dt_)) + 1;
  auto drive = [&](double t, double* delta, double* v) {
    if (o.excite_all) {
      *delta = o.max_steer * std::sin(2 * kPi * t / 40.0);
      *v = o.mean_speed * (0.6 + 0.4 * std::sin(2 * kPi * t / 23.0));
    } else {
      *delta = o.max_steer * std::clamp(steer(t) + 0.05 * steer_wobble(t), -1.0, 1.0);
      *v = std::max(0.0, o.mean_speed * (1.0 + 0.6 * speed(t)));
    }
  };
  // The path first (it depends on the steering and speed only): the rocks lie along it.
  grounds_.assign(std::size_t(n), GroundPose{});
  {
    GroundPose g;
    for (int k = 0; k < n; ++k) {
      double delta, v;
      drive(k * dt_, &delta, &v);
      const double omega = v * std::tan(delta) / half_base;
      if (k > 0) {
        g.heading += omega * dt_;
        g.x += -std::sin(g.heading) * v * dt_;
        g.y += std::cos(g.heading) * v * dt_;
      }
      grounds_[std::size_t(k)] = g;
    }
  }
  // Off the calibration sweep, the suspension joints follow the terrain (flat without roughness).
  const bool follow_terrain = !suspension.empty() && !o.excite_all;
  Terrain terrain;
  if (follow_terrain && rough > 0) {
    std::vector<double> tracks;  // one per side: the wheels' mean x
    double left = 0, right = 0;
    int nl = 0, nr = 0;
    for (const WheelRef& w : wheels) {
      const double x = rest[std::size_t(w.link)].t[0];
      if (x < 0)
        left += x, ++nl;
      else
        right += x, ++nr;
    }
    if (nl > 0) tracks.push_back(left / nl);
    if (nr > 0) tracks.push_back(right / nr);
    terrain = Terrain::AlongPath(grounds_, tracks, rough, o.seed);
  }
  std::vector<SuspensionSolver::Wheel> contact;
  for (const WheelRef& w : wheels) contact.push_back({w.link, w.knuckle, w.radius});
  SuspensionSolver solver(rover, suspension, contact, terrain, o.ground_z);

  states_.assign(std::size_t(n) * std::size_t(num_states_), 0.0);
  std::vector<double> q(std::size_t(num_states_), 0.0);
  for (const auto& [name, angle] : o.wheel_start) {
    const int s = rover.StateIndex(name);
    if (s < 0) throw UsageError("trajectory: no wheel state '" + name + "' to start");
    q[std::size_t(s)] = angle;
  }
  std::vector<kinematics::Rigid3d> poses, prev_poses;
  std::vector<double> rest_target = q;  // where the terrain would hold the suspension
  std::vector<char> is_suspension(q.size(), 0);
  for (const SuspensionRef& r : suspension) is_suspension[std::size_t(r.state)] = 1;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt_;
    double delta, v;
    drive(t, &delta, &v);
    if (o.excite_all) {
      // Calibration manoeuvre: slow sweeps through the full ranges, each joint at its own rate.
      if (fr >= 0) q[std::size_t(fr)] = o.max_roll * std::sin(2 * kPi * t / 17.0);
      if (rr >= 0) q[std::size_t(rr)] = o.max_roll * std::sin(2 * kPi * t / 13.0 + 1.0);
      if (fh >= 0) q[std::size_t(fh)] = o.max_height * std::sin(2 * kPi * t / 11.0);
      if (rh >= 0) q[std::size_t(rh)] = o.max_height * std::sin(2 * kPi * t / 19.0 + 2.0);
      for (const SuspensionRef& r : suspension)
        q[std::size_t(r.state)] = r.amplitude * std::sin(2 * kPi * t / r.period_s + r.phase);
    } else {
      if (fr >= 0) q[std::size_t(fr)] = rough * o.max_roll * roll_f(t);
      if (rr >= 0) q[std::size_t(rr)] = rough * o.max_roll * roll_r(t);
      if (fh >= 0) q[std::size_t(fh)] = rough * o.max_height * height_f(t);
      if (rh >= 0) q[std::size_t(rh)] = rough * o.max_height * height_r(t);
    }
    if (fs >= 0) q[std::size_t(fs)] = delta;
    if (rs >= 0) q[std::size_t(rs)] = -delta;  // double Ackermann: the rear steers opposite
    // Other steering joints: each wheel rolls about the turning centre, on the mount's x axis
    // at x = -1/kappa (kappa > 0 turns left).
    const double kappa = std::tan(delta) / half_base;
    for (const SteerRef& r : steers)
      q[std::size_t(r.state)] =
          std::clamp(r.sign * std::atan2(kappa * r.y, 1 + kappa * r.x), r.lo, r.hi);
    // The suspension follows where the terrain would hold it with the lag of a rover's mass on
    // its suspension (a first-order response, kSuspensionLag_s), not in one step of the
    // sampling: a rocker does not jump when a wheel's contact passes from one rock to the next.
    if (follow_terrain) {
      for (std::size_t i = 0; i < q.size(); ++i)
        if (!is_suspension[i]) rest_target[i] = q[i];
      solver.Solve(grounds_[std::size_t(k)], &rest_target);
      const double follow = k == 0 ? 1.0 : dt_ / (kSuspensionLag_s + dt_);
      for (const SuspensionRef& r : suspension)
        q[std::size_t(r.state)] +=
            follow * (rest_target[std::size_t(r.state)] - q[std::size_t(r.state)]);
    }
    // Rigid-body motion of the mount: forward speed v, yaw rate from the steering.
    const double omega = v * std::tan(delta) / half_base;
    if (k > 0) {
      kinematics::ForwardKinematics(rover, q.data(), &poses);
      for (const WheelRef& w : wheels) {
        const kinematics::Rigid3d& p = poses[std::size_t(w.knuckle)];
        const Vec3d vel(-omega * p.t[1], v + omega * p.t[0], 0);  // V + omega z x p
        const double rolling = vel.dot(p.R.col(1));
        // The wheel turns in the world by its rolling; its joint by that less what the link it
        // spins on turned about the axle (a bogie or a rocker pitching over a rock).
        q[std::size_t(w.state)] +=
            rolling / w.radius * dt_ -
            kinematics::ParentTurnAboutAxis(rover, w.joint, prev_poses[std::size_t(w.knuckle)], p);
      }
    } else {
      kinematics::ForwardKinematics(rover, q.data(), &poses);
    }
    prev_poses = poses;
    std::copy(q.begin(), q.end(), states_.begin() + std::ptrdiff_t(k) * num_states_);
  }
}

std::vector<double> Trajectory::StateAt(double t_s) const {
  const double x = std::clamp(t_s, 0.0, duration_s_) / dt_;
  const int n = int(grounds_.size());
  const int k = std::min(n - 2, int(x));
  const double a = std::clamp(x - k, 0.0, 1.0);
  std::vector<double> q(static_cast<std::size_t>(num_states_), 0.0);
  for (int s = 0; s < num_states_; ++s) {
    const double q0 = states_[std::size_t(k) * num_states_ + s];
    const double q1 = states_[std::size_t(k + 1) * num_states_ + s];
    q[std::size_t(s)] = q0 + a * (q1 - q0);
  }
  return q;
}

GroundPose Trajectory::GroundAt(double t_s) const {
  const double x = std::clamp(t_s, 0.0, duration_s_) / dt_;
  const int n = int(grounds_.size());
  const int k = std::min(n - 2, int(x));
  const double a = std::clamp(x - k, 0.0, 1.0);
  const GroundPose& g0 = grounds_[std::size_t(k)];
  const GroundPose& g1 = grounds_[std::size_t(k + 1)];
  return {g0.x + a * (g1.x - g0.x), g0.y + a * (g1.y - g0.y),
          g0.heading + a * (g1.heading - g0.heading)};
}

}  // namespace optikin::sim
