#include "optikin/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "optikin/core/error.h"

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

}  // namespace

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
    int state, knuckle;  // the wheel's state and the link it spins on (its heading)
    double radius;
  };
  std::vector<WheelRef> wheels;
  for (std::size_t j = 0; j < rover.joints.size(); ++j) {
    const int child = rover.joint_child_link[j];
    const int s = rover.joint_state_index[j];
    if (s >= 0 && rover.links[std::size_t(child)].wheel)
      wheels.push_back(
          {s, rover.joint_parent_link[j], rover.links[std::size_t(child)].wheel->radius});
  }
  // Half wheelbase for the yaw rate: the distance between the steering axles' origins / 2.
  double half_base = 0.3;
  if (fs >= 0 && rs >= 0) {
    std::vector<double> zero(std::size_t(num_states_), 0.0);
    std::vector<kinematics::Rigid3d> poses;
    kinematics::ForwardKinematics(rover, zero.data(), &poses);
    const int lf = rover.joint_child_link[std::size_t(rover.JointIndex("front_steer"))];
    const int lr = rover.joint_child_link[std::size_t(rover.JointIndex("rear_steer"))];
    half_base = std::max(0.05, 0.5 * (poses[std::size_t(lf)].t - poses[std::size_t(lr)].t).norm());
  }

  const int n = int(std::ceil(o.duration_s / dt_)) + 1;
  states_.assign(std::size_t(n) * std::size_t(num_states_), 0.0);
  grounds_.assign(std::size_t(n), GroundPose{});
  std::vector<double> q(std::size_t(num_states_), 0.0);
  for (const auto& [name, angle] : o.wheel_start) {
    const int s = rover.StateIndex(name);
    if (s < 0) throw UsageError("trajectory: no wheel state '" + name + "' to start");
    q[std::size_t(s)] = angle;
  }
  std::vector<kinematics::Rigid3d> poses;
  GroundPose g;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt_;
    double delta, v;
    if (o.excite_all) {
      // Calibration manoeuvre: slow sweeps through the full ranges, each joint at its own rate.
      delta = o.max_steer * std::sin(2 * kPi * t / 40.0);
      v = o.mean_speed * (0.6 + 0.4 * std::sin(2 * kPi * t / 23.0));
      if (fr >= 0) q[std::size_t(fr)] = o.max_roll * std::sin(2 * kPi * t / 17.0);
      if (rr >= 0) q[std::size_t(rr)] = o.max_roll * std::sin(2 * kPi * t / 13.0 + 1.0);
      if (fh >= 0) q[std::size_t(fh)] = o.max_height * std::sin(2 * kPi * t / 11.0);
      if (rh >= 0) q[std::size_t(rh)] = o.max_height * std::sin(2 * kPi * t / 19.0 + 2.0);
    } else {
      delta = o.max_steer * std::clamp(steer(t) + 0.05 * steer_wobble(t), -1.0, 1.0);
      v = std::max(0.0, o.mean_speed * (1.0 + 0.6 * speed(t)));
      if (fr >= 0) q[std::size_t(fr)] = rough * o.max_roll * roll_f(t);
      if (rr >= 0) q[std::size_t(rr)] = rough * o.max_roll * roll_r(t);
      if (fh >= 0) q[std::size_t(fh)] = rough * o.max_height * height_f(t);
      if (rh >= 0) q[std::size_t(rh)] = rough * o.max_height * height_r(t);
    }
    if (fs >= 0) q[std::size_t(fs)] = delta;
    if (rs >= 0) q[std::size_t(rs)] = -delta;  // double Ackermann: the rear steers opposite
    // Rigid-body motion of the mount: forward speed v, yaw rate from the steering.
    const double omega = v * std::tan(delta) / half_base;
    if (k > 0) {
      kinematics::ForwardKinematics(rover, q.data(), &poses);
      for (const WheelRef& w : wheels) {
        const kinematics::Rigid3d& p = poses[std::size_t(w.knuckle)];
        const Vec3d vel(-omega * p.t[1], v + omega * p.t[0], 0);  // V + omega z x p
        const double rolling = vel.dot(p.R.col(1));
        q[std::size_t(w.state)] += rolling / w.radius * dt_;
      }
      g.heading += omega * dt_;
      g.x += -std::sin(g.heading) * v * dt_;
      g.y += std::cos(g.heading) * v * dt_;
    }
    std::copy(q.begin(), q.end(), states_.begin() + std::ptrdiff_t(k) * num_states_);
    grounds_[std::size_t(k)] = g;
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
