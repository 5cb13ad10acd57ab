// The calibration solver (docs/calibration.md): one batch Ceres problem over many frames of a log
// that estimates the camera-to-mount pose and the joints' systematic zero offsets, with the
// frames' joint states as nuisance parameters and the rover's own sensor readings as priors
// weighted by their stated noise. The residuals are the per-frame estimator's bearing residuals
// on the unit sphere (estimate/costs.h). It reports every parameter's uncertainty and which
// parameters the data could not see; those are held at the rover file's values, never returned
// as silent garbage. No images here: the frames come measured.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "optikin/io/log.h"
#include "optikin/kinematics/rover_model.h"
#include "optikin/measure/measurement.h"

namespace optikin::calibrate {

// One frame of a calibration log.
struct CalibrationFrame {
  measure::FrameMeasurements measurements;  // bound to the rover (measure::BindToModel)
  // Where the frame's state starts (e.g. the joint estimator's estimate with the nominal
  // model); NaN entries start at the reference, else at 0.
  Eigen::VectorXd start;
  // The rover's own reading of each state joint at the frame time, and its standard deviation
  // (NaN or sigma <= 0: no reading). See ReferenceAtFrames.
  Eigen::VectorXd reference, reference_sigma;
};

struct CalibrationOptions {
  bool camera = true;  // estimate cam_from_mount (else hold it)
  // The state joints whose zero offsets are estimated. Unset: every state joint but the wheels
  // (a wheel's zero is where its correction marker is).
  std::optional<std::vector<std::string>> offsets;
  // Parameters to hold at the rover file's values (names as in Parameter::name).
  std::vector<std::string> hold;
  // Gaussian priors around the rover file's values: how far it may plausibly be off.
  double prior_rotation_sigma = DegToRad(5);  // [rad] camera rotation about each axis
  double prior_translation_sigma = 0.05;      // [m] camera translation along each axis
  double prior_angle_offset_sigma = DegToRad(5);
  double prior_length_offset_sigma = 0.02;  // [m]
  // A direction in the parameters is constrained by the data when the data's information along
  // it is at least this many times the prior's (its sigma from the data alone at most
  // 1/sqrt(min_information) of the prior sigma). Weaker directions are held at the prior.
  double min_information = 100;
  // A joint's zero offset is estimated only when the joint moves over at least this range in
  // the frames used: an offset seen at one angle cannot be told from errors that change with the
  // angle (a tilted kingpin, a misplaced marker) and would be wrong elsewhere.
  double min_angle_range = DegToRad(5);  // [rad]
  double min_length_range = 0.01;        // [m]
  // Cauchy loss scales in whitened units (standard deviations).
  double tag_robust_scale = 5;
  double colour_robust_scale = 3;
  // Each tag corner's fixed error [rad per axis of the tangent plane]: the part of its error
  // that is the same in every frame (the lens model's error where the corner is imaged, the
  // edges' fit against that tag's pattern). The frames' own noise averages out over a log, this
  // does not: the reported covariance adds its effect on the estimate (docs/calibration.md).
  // 0: the corners' errors are independent from frame to frame.
  double tag_corner_bias_sigma = 5e-5;
  int min_frames = 20;  // frames with measurements needed
  int max_iterations = 100;
  int threads = 2;
  std::string source;  // the log, for error messages
};

// One calibrated quantity, in the units of `unit` (rad or m).
//   camera.rotation_{x,y,z}: the correction rotation of cam_from_mount about the camera's axes,
//     as an angle-axis vector (cam_from_mount = Exp(w) cam_from_mount_nominal); before = 0.
//   camera.translation_{x,y,z}: cam_from_mount's translation (the mount origin in the camera).
//   <joint>: that joint's zero_offset.
struct Parameter {
  std::string name;
  std::string unit;
  double before = 0, after = 0;
  double sigma = 0;  // standard deviation of `after` (0 when held)
  // The part of sigma that the tag corners' fixed errors make (sigma^2 = noise^2 + fixed^2;
  // CalibrationOptions::tag_corner_bias_sigma).
  double sigma_fixed = 0;
  double prior_sigma = 0;
  bool estimated = false;
  std::string held_because;  // why it was held (empty when estimated)
};

// A combination of parameters the data could not see well enough.
struct WeakDirection {
  std::vector<std::pair<std::string, double>> components;  // unit vector in prior-sigma units
  double information = 0;  // the data's information along it, in units of the prior's
  std::string held;        // the parameter held to remove it
};

struct CalibrationResult {
  kinematics::RoverModel rover;  // the nominal model with the calibrated values
  std::vector<Parameter> parameters;
  // Covariance of the parameters' `after` values in `parameters` order (zero for held ones),
  // scaled by variance_factor when that exceeds 1.
  Eigen::MatrixXd covariance;
  std::vector<WeakDirection> weak_directions;
  int frames = 0;       // given
  int frames_used = 0;  // with measurements used
  int points = 0;       // bearings used (tag corners, colour markers)
  int tag_corners = 0;  // distinct tag corners, each with its own fixed error
  int outliers = 0;     // bearings whose final whitened error exceeds 3 robust scales
  int reference_priors = 0;
  // Whitened RMS of the bearing residuals (per component) and their angular RMS [rad], with the
  // nominal model and with the calibrated one, each with its own best states per frame.
  double rms_before = 0, rms_after = 0;
  double rms_angle_before = 0, rms_angle_after = 0;
  // The a-posteriori variance factor: mean squared whitened residual after calibration.
  double variance_factor = 0;
  int iterations = 0;
  bool converged = false;
  double seconds = 0;
  std::vector<Eigen::VectorXd> states;  // per given frame, its final state (start when unused)
};

// Throws InputError (naming options.source) when too few frames have measurements or nothing
// can be calibrated.
CalibrationResult Calibrate(const kinematics::RoverModel& nominal,
                            const std::vector<CalibrationFrame>& frames,
                            const CalibrationOptions& options = {});

// Throws UsageError for an offset joint or a held parameter the rover does not have (what
// Calibrate would throw), so a command can say so before measuring anything.
void CheckOptions(const kinematics::RoverModel& nominal, const CalibrationOptions& options);

// The reference at the frame times t (increasing), for the calibration's priors: per joint in
// `joints`, a straight line fitted to the readings within +-half_window_ns of t, evaluated at t,
// with its standard deviation from `sensor_sigma` (that joint's; <= 0: no prior). With fewer
// than two readings in the window there is no reading (NaN). Wheel joints are not needed.
void ReferenceAtFrames(const io::JointTable& table, const std::vector<std::string>& joints,
                       const std::vector<double>& sensor_sigma, const std::vector<TimestampNs>& t,
                       TimestampNs half_window_ns, std::vector<Eigen::VectorXd>* value,
                       std::vector<Eigen::VectorXd>* sigma);

// The text report (what `optikin calibrate` prints and writes to FILE.report.txt).
std::string FormatReport(const CalibrationResult& result);

}  // namespace optikin::calibrate
