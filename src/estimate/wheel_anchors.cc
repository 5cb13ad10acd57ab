#include "wheel_anchors.h"

#include <algorithm>
#include <cmath>

namespace optikin::estimate {

using measure::MeasurementType;

WheelAnchors::WheelAnchors(const kinematics::RoverModel& rover, const JointOptions& options)
    : rover_(rover),
      passes_needed_(options.correction_reanchor_passes),
      tolerance_(options.correction_reanchor_tolerance),
      use_correction_(options.use_correction),
      runs_(std::size_t(rover.num_states())) {}

void WheelAnchors::Reset() { runs_.assign(runs_.size(), {}); }

std::vector<int> WheelAnchors::Update(const measure::FrameMeasurements& frame,
                                      const std::map<int, int>& wheel_joint_of_link,
                                      const Eigen::VectorXd& predicted,
                                      const Eigen::VectorXd& sd_pred) {
  std::vector<int> out;
  if (passes_needed_ <= 0 || !use_correction_) return out;
  for (const measure::Measurement& m : frame.measurements) {
    if (m.type != MeasurementType::kCorrectionMarker) continue;
    const auto w = wheel_joint_of_link.find(m.link);
    if (w == wheel_joint_of_link.end()) continue;
    const int s = rover_.joint_state_index[std::size_t(w->second)];
    Run& d = runs_[std::size_t(s)];
    const double measured = m.wheel_angle - rover_.joints[std::size_t(w->second)].zero_offset;
    const double offset = std::remainder(measured - predicted[s], 2 * kPi);
    if (CorrectionAgrees(sd_pred[s], offset, m.wheel_angle_sigma)) {
      d = {};
      continue;
    }
    const bool new_pass = d.passes == 0 || std::abs(predicted[s] - d.pass_at) >= kPi;
    if (new_pass && d.passes > 0) {
      const double tol = 3 * std::hypot(d.sigma, m.wheel_angle_sigma) + tolerance_;
      if (std::abs(std::remainder(offset - d.offset, 2 * kPi)) > tol) d.passes = 0;
    }
    if (new_pass) {
      ++d.passes;
      d.pass_at = predicted[s];
    }
    d.offset = offset;
    d.sigma = m.wheel_angle_sigma;
    if (d.passes >= passes_needed_ && std::find(out.begin(), out.end(), s) == out.end()) {
      out.push_back(s);
      d = {};
    }
  }
  return out;
}

}  // namespace optikin::estimate
