// What the log cannot tell: offsets whose joints it does not move, and parameters the data see
// only together with others (docs/calibration.md, "What is held and why").
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "optikin/core/error.h"
#include "solver.h"

namespace optikin::calibrate::detail {

void Solver::HoldUnexcited() {
  // Offsets the log does not move their joint enough for, and the starting offsets: the
  // median difference between the nominal model's states and the readings.
  for (std::size_t c = 0; c < offset_state_.size(); ++c) {
    const int s = offset_state_[c], g = kCamera + int(c);
    std::vector<double> seen, diff;
    for (const Frame& f : frames_) {
      if (std::find(f.free.begin(), f.free.end(), s) == f.free.end()) continue;
      const CalibrationFrame& in = input_[f.index];
      const bool ref = in.reference.size() == n_ && std::isfinite(in.reference[s]) &&
                       in.reference_sigma.size() == n_ && in.reference_sigma[s] > 0;
      seen.push_back(ref ? in.reference[s] : f.x[s]);
      // An angle's difference modulo a turn: a start a whole turn away (from a tag's pose) is
      // the same kinematics, and its offset is the small one.
      if (ref)
        diff.push_back(angle_[std::size_t(s)] ? std::remainder(f.x[s] - in.reference[s], 2 * kPi)
                                              : f.x[s] - in.reference[s]);
    }
    const double range = seen.empty() ? 0
                                      : *std::max_element(seen.begin(), seen.end()) -
                                            *std::min_element(seen.begin(), seen.end());
    const double need = angle_[std::size_t(s)] ? opt_.min_angle_range : opt_.min_length_range;
    if (held_[std::size_t(g)].empty() && range < need) {
      const bool a = angle_[std::size_t(s)];
      held_[std::size_t(g)] =
          "not excited: the joint moved over " +
          Fmt(a ? "%.2f deg" : "%.1f mm", a ? RadToDeg(range) : range * 1e3) + " in the log, " +
          Fmt(a ? "%.1f deg" : "%.1f mm", a ? RadToDeg(need) : need * 1e3) + " needed";
    }
    if (held_[std::size_t(g)].empty() && !diff.empty()) {
      std::nth_element(diff.begin(), diff.begin() + long(diff.size() / 2), diff.end());
      dz_[s] = diff[diff.size() / 2];
      for (Frame& f : frames_) {
        f.x[s] -= dz_[s];
        const CalibrationFrame& in = input_[f.index];
        if (angle_[std::size_t(s)] && in.reference.size() == n_ && std::isfinite(in.reference[s]))
          f.x[s] = in.reference[s] + std::remainder(f.x[s] - in.reference[s], 2 * kPi);
      }
    }
  }
}

// The parameters are taken in order, the camera's first (its pose is what a calibration is
// for), and each is kept only if the data see it apart from those kept before it: its
// information with theirs eliminated is at least min_information times its prior's (a
// pivoted Cholesky of the information in prior units). What fails is held at the rover
// file's value, naming what it moves together with.
std::vector<WeakDirection> Solver::HoldUnobserved(const std::string& src) {
  std::vector<WeakDirection> weak;
  const std::vector<int> free = FreeGlobals();
  double ss;
  int nr;
  const Eigen::MatrixXd S = Information(&ss, &nr);
  const int G = int(free.size());
  Eigen::VectorXd d(G);
  for (int i = 0; i < G; ++i) d[i] = PriorSigma(free[std::size_t(i)]);
  const Eigen::MatrixXd Sn = d.asDiagonal() * S * d.asDiagonal();
  std::vector<int> kept;  // indices into `free`
  for (int i = 0; i < G; ++i) {
    const int k = int(kept.size());
    Eigen::MatrixXd A(k, k);
    Eigen::VectorXd b(k);
    for (int r = 0; r < k; ++r) {
      b[r] = Sn(kept[std::size_t(r)], i);
      for (int c = 0; c < k; ++c) A(r, c) = Sn(kept[std::size_t(r)], kept[std::size_t(c)]);
    }
    const Eigen::VectorXd c = k ? Eigen::VectorXd(A.ldlt().solve(b)) : Eigen::VectorXd();
    const double info = Sn(i, i) - (k ? b.dot(c) : 0.0);
    if (info >= opt_.min_information) {
      kept.push_back(i);
      continue;
    }
    // Moving this parameter by one prior sigma is undone by the kept ones moving by -c.
    WeakDirection wd;
    wd.information = std::max(0.0, info);
    const int g = free[std::size_t(i)];
    wd.held = GlobalName(g);
    const double norm = std::sqrt(1 + (k ? c.squaredNorm() : 0.0));
    wd.components.push_back({wd.held, 1 / norm});
    std::vector<std::string> others;
    for (int r = 0; r < k; ++r)
      if (std::abs(c[r]) / norm > 0.05) {
        const std::string name = GlobalName(free[std::size_t(kept[std::size_t(r)])]);
        wd.components.push_back({name, -c[r] / norm});
        others.push_back(name);
      }
    held_[std::size_t(g)] =
        others.empty() ? "not seen by the data (the frames' joint states absorb it)"
                       : "seen only together with " + Join(others) + " (data/prior information " +
                             Fmt("%.3g", wd.information) + ")";
    weak.push_back(wd);
  }
  if (FreeGlobals().empty())
    throw InputError(src, "calibration",
                     "nothing to calibrate: the log constrains none of the parameters");
  return weak;
}

}  // namespace optikin::calibrate::detail
