// The calibration's batch problem (docs/calibration.md), private to src/calibrate/: the frames'
// bearing costs and reference priors, the global parameters (the camera pose w, tau, then the
// candidate zero offsets), the solve, the information the data hold on the globals, and what
// the log cannot tell. calibrator.cc runs it; observability.cc decides what is held.
#pragma once

#include <ceres/solver.h>

#include <Eigen/Core>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "optikin/calibrate/calibrator.h"
#include "optikin/estimate/costs.h"

namespace optikin::calibrate::detail {

using estimate::FrameCalibrationCost;
using estimate::GaussianPriorCost;
using estimate::LinkPoint;
using kinematics::Rigid3d;
using measure::MeasurementType;

// The global parameters: w (3), tau (3), then the candidate zero offsets.
constexpr int kCamera = 6;

struct Frame {
  std::size_t index = 0;  // in the input
  std::unique_ptr<FrameCalibrationCost> cost;
  std::unique_ptr<GaussianPriorCost> prior;  // reference readings (null: none)
  std::vector<int> free;                     // the states the frame's points depend on
  Eigen::VectorXd x;                         // its state
  // Tag corners with a fixed error: (point, corner) pairs, and for each the map from the
  // corner's fixed tangent-plane basis to this frame's (B^T B_corner).
  std::vector<std::pair<int, int>> corners;
  std::vector<Mat2d> corner_maps;
};

inline std::string Join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

inline std::string Fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

class Solver {
 public:
  Solver(const kinematics::RoverModel& nominal, const std::vector<CalibrationFrame>& frames,
         const CalibrationOptions& o)
      : model_(nominal), input_(frames), opt_(o), n_(nominal.num_states()) {}

  CalibrationResult Run();
  void ParseOptions();  // throws UsageError for unknown names

 private:
  void Setup();
  void FitFramesAtNominal();
  void Solve();
  // The data's information on the free globals, the frames' states eliminated (Schur
  // complement), in the globals' own units; the squared residuals (bearings and readings) and
  // their count come back in sum_sq and num_residuals. With `cross`: the information between
  // the free globals and the tag corners' fixed errors (G x 2 per corner), the same way.
  Eigen::MatrixXd Information(double* sum_sq, int* num_residuals, Eigen::MatrixXd* cross = nullptr);
  void Evaluate(bool nominal, double* rms, double* rms_angle, int* outliers);
  // What the log cannot tell (observability.cc). Holds each offset whose joint the log does not
  // move over min_angle_range / min_length_range, and starts the others at the median
  // difference between the nominal model's states and the readings.
  void HoldUnexcited();
  // After a solve with the priors: holds each parameter the data do not see apart from those
  // kept before it, and says what it moves together with. Throws InputError (naming `src`)
  // when nothing is left.
  std::vector<WeakDirection> HoldUnobserved(const std::string& src);
  // The report's parameters from the solution and its covariance over the free globals.
  void FillParameters(const std::vector<int>& free, const Eigen::MatrixXd& C,
                      const Eigen::MatrixXd& C_fixed, CalibrationResult* res) const;
  std::vector<int> FreeGlobals() const {
    std::vector<int> f;
    for (int g = 0; g < int(held_.size()); ++g)
      if (held_[std::size_t(g)].empty()) f.push_back(g);
    return f;
  }
  double PriorSigma(int g) const {
    if (g < 3) return opt_.prior_rotation_sigma;
    if (g < 6) return opt_.prior_translation_sigma;
    return angle_[std::size_t(offset_state_[std::size_t(g - kCamera)])]
               ? opt_.prior_angle_offset_sigma
               : opt_.prior_length_offset_sigma;
  }
  std::string GlobalName(int g) const {
    static const char* cam[] = {"camera.rotation_x",    "camera.rotation_y",
                                "camera.rotation_z",    "camera.translation_x",
                                "camera.translation_y", "camera.translation_z"};
    if (g < kCamera) return cam[g];
    return model_.state_names[std::size_t(offset_state_[std::size_t(g - kCamera)])];
  }
  // Global g's value in the blocks (w, tau, dz).
  double& GlobalValue(int g) {
    if (g < 3) return w_[g];
    if (g < 6) return tau_[g - 3];
    return dz_[offset_state_[std::size_t(g - kCamera)]];
  }

  const kinematics::RoverModel& model_;
  const std::vector<CalibrationFrame>& input_;
  CalibrationOptions opt_;
  int n_;
  std::vector<bool> wheel_, angle_;
  std::vector<int> offset_state_;  // candidate offsets, as state indices
  std::vector<std::string> held_;  // per global: why it is held ("" = estimated)
  std::vector<Frame> frames_;
  Eigen::VectorXd dz_;
  double w_[3] = {0, 0, 0}, tau_[3] = {0, 0, 0};
  int points_ = 0, reference_priors_ = 0;
  // The tag corners seen (link and id), each with its tangent basis where first seen.
  std::map<std::string, int> corner_index_;
  std::vector<Mat32d> corner_basis_;
  ceres::Solver::Summary summary_;
  int iterations_ = 0;
  bool use_priors_ = true;
};

}  // namespace optikin::calibrate::detail
