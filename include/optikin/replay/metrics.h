// Comparing estimates with the rover's own sensors (docs/replay.md): the reference aligned to the
// camera frames, per-joint errors, and the poster's figures (MAE, maximum wheel drift).
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "optikin/core/types.h"
#include "optikin/io/log.h"
#include "optikin/io/states_io.h"
#include "optikin/kinematics/rover_model.h"

namespace optikin::replay {

// What a state joint is, for units and for the wheel rules.
struct JointInfo {
  std::string name;
  bool angle = true;   // rad (else m)
  bool wheel = false;  // a wheel's rotation: unwrapped, whole turns at the start not observable
};
std::vector<JointInfo> DescribeJoints(const kinematics::RoverModel& rover);

struct AlignOptions {
  // A reading is interpolated between its two neighbours only when they are at most
  // max(max_gap_ns, gap_factor x that sensor's median period) apart; else the frame has no
  // reference for that joint (a sensor dropout is a gap, not a straight line).
  TimestampNs max_gap_ns = 250'000'000;
  double gap_factor = 5;
};

// The reference at the frame times t (strictly increasing), [frame][joint] in `joints` order:
// each joint linearly interpolated between its readings around t, NaN before its first reading,
// after its last, across a gap, or when the table has no such joint. Wheel readings are
// unwrapped first (a jump of more than pi between readings is a wrap), so encoders that count
// modulo 2 pi work as well as unwrapped ones.
std::vector<std::vector<double>> AlignReference(const io::JointTable& reference,
                                                const std::vector<JointInfo>& joints,
                                                const std::vector<TimestampNs>& t,
                                                const AlignOptions& options = {});

struct JointMetrics {
  std::string unit;         // "rad" or "m"
  int frames_compared = 0;  // frames with both an estimate and a reference
  int frames_with_reference = 0;
  double mae = 0, rmse = 0, bias = 0, max_abs = 0;  // NaN when nothing was compared
  // Fraction of compared frames with |error| <= 2 sqrt(sigma^2 + sigma_reference^2).
  double coverage_2sigma = 0;
  // Fraction of the frames with a reference at which the method gave an estimate.
  double valid_fraction = 0;
  // Wheels only: the largest |error - error at the first compared frame| (the poster's drift).
  double max_drift = 0;
  // Wheels only: the MAE over the frames that claim to know the angle (sd under 0.1 rad, a
  // correction marker seen; NaN when none does), and their share of the compared frames.
  // Before its first marker a wheel's absolute angle is unobservable: `mae` counts those
  // frames, this does not.
  double mae_known = 0, known_fraction = 0;
};

struct MethodMetrics {
  std::string method;
  int frames = 0, frames_estimated = 0;
  std::vector<JointMetrics> joints;                      // in `joints` order
  double median_ms_per_frame = 0, p99_ms_per_frame = 0;  // NaN when no timings were given
  // Per frame and joint: estimate - reference (NaN where either is missing). A wheel's error has
  // the whole turns removed that it has at the first frame whose sd is under 0.1 rad (its
  // first correction marker), else at its first compared frame (the encoder's zero turn is
  // arbitrary, and so is the turn of an angle not known yet).
  std::vector<std::vector<double>> errors;
};

// Compares `states` (one row per camera frame, as `optikin estimate` writes them) with the
// reference at the same frames (AlignReference of states.timestamps_ns). `reference_sigma` per
// joint (0 where unknown) widens the 2-sigma test by the reference's own noise. `ms_per_frame`
// (may be empty) gives the timing figures.
MethodMetrics Compare(const std::string& method, const io::StatesTable& states,
                      const std::vector<std::vector<double>>& reference_at_frames,
                      const std::vector<double>& reference_sigma,
                      const std::vector<JointInfo>& joints,
                      const std::vector<double>& ms_per_frame);

// Median and 99th percentile (nearest rank) of `v`; NaN for an empty vector.
double Median(std::vector<double> v);
double Percentile(std::vector<double> v, double p);

// DIR/<method>/errors.csv: #timestamp [ns], then <joint>_reference,<joint>_error per joint
// (rad, m; empty cells where there is none).
void WriteErrors(const std::string& path, const std::vector<TimestampNs>& t,
                 const std::vector<JointInfo>& joints,
                 const std::vector<std::vector<double>>& reference_at_frames,
                 const std::vector<std::vector<double>>& errors);

// metrics.json (schema in docs/replay.md). `against_truth` may be empty.
struct Report {
  std::string log;
  std::string reference;  // the file compared with
  int frames = 0;
  double duration_s = 0;
  bool interrupted = false;
  int frames_processed = 0;
  int frames_skipped = 0;
  // The frames skipped (time stamp, why: a missing or unreadable image, a wrong size), and
  // what reading the log let pass (io::Log::warnings).
  std::vector<std::pair<TimestampNs, std::string>> skipped_frames;
  std::vector<std::string> warnings;
  std::vector<JointInfo> joints;
  std::vector<double> reference_sigma;
  // The joint method's offline smoothing (RunOptions::smooth): which states, over how many frames.
  std::string smoothed = "none";
  std::size_t smooth_lag = 0;
  std::vector<MethodMetrics> methods;        // against the reference
  std::vector<MethodMetrics> against_truth;  // synthetic logs only
};
void WriteMetricsJson(const std::string& path, const Report& report);

// The poster's table (degrees; rad of drift), one row per method, and the full per-joint table.
std::string FormatPosterTable(const Report& report, const std::vector<MethodMetrics>& methods,
                              const std::string& title);
std::string FormatJointTable(const Report& report, const std::vector<MethodMetrics>& methods);

}  // namespace optikin::replay
