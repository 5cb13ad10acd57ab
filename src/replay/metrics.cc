#include "optikin/replay/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "optikin/core/error.h"

namespace optikin::replay {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A wheel angle is known once its sd is under this [rad]: a correction marker seen (a marker's
// fix is 0.001-0.05 rad; flow alone from an unknown start stays at pi, and a frame whose wheel
// went unobserved a while climbs towards a radian).
constexpr double kKnownWheelSigma = 0.1;

// Non-finite numbers as JSON null (JSON has no NaN).
nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

// Display scale and unit: degrees for angles, millimetres for lengths.
double Scale(const JointInfo& j) { return j.angle ? 180 / kPi : 1000; }
const char* DisplayUnit(const JointInfo& j) { return j.angle ? "deg" : "mm"; }

}  // namespace

std::vector<JointInfo> DescribeJoints(const kinematics::RoverModel& rover) {
  std::vector<JointInfo> out;
  for (const std::string& name : rover.state_names) {
    JointInfo info;
    info.name = name;
    const int j = rover.JointIndex(name);
    if (j >= 0) {
      const kinematics::Joint& joint = rover.joints[std::size_t(j)];
      info.angle = joint.type != kinematics::JointType::kPrismatic;
      info.wheel =
          info.angle &&
          rover.links[std::size_t(rover.joint_child_link[std::size_t(j)])].wheel.has_value();
    }
    out.push_back(info);
  }
  return out;
}

double Median(std::vector<double> v) { return Percentile(std::move(v), 50); }

double Percentile(std::vector<double> v, double p) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  // Nearest rank: the smallest value with at least p% of the values at or below it.
  const double rank = std::ceil(p / 100 * double(v.size()));
  const std::size_t i = std::size_t(std::clamp(rank, 1.0, double(v.size()))) - 1;
  return v[i];
}

std::vector<std::vector<double>> AlignReference(const io::JointTable& reference,
                                                const std::vector<JointInfo>& joints,
                                                const std::vector<TimestampNs>& t,
                                                const AlignOptions& options) {
  std::vector<std::vector<double>> out(t.size(), std::vector<double>(joints.size(), kNaN));
  for (std::size_t j = 0; j < joints.size(); ++j) {
    const auto col = std::find(reference.joints.begin(), reference.joints.end(), joints[j].name);
    if (col == reference.joints.end()) continue;
    const std::size_t c = std::size_t(col - reference.joints.begin());
    // This sensor's readings, in time order (the table's rows are sorted).
    std::vector<TimestampNs> ts;
    std::vector<double> vs;
    for (std::size_t r = 0; r < reference.rows.size(); ++r) {
      const double v = reference.rows[r][c];
      if (!std::isfinite(v)) continue;
      ts.push_back(reference.timestamps_ns[r]);
      vs.push_back(v);
    }
    if (ts.empty()) continue;
    if (joints[j].wheel) {
      double offset = 0;
      for (std::size_t k = 1; k < vs.size(); ++k) {
        const double raw = vs[k] + offset;
        const double jump = raw - vs[k - 1];
        if (std::abs(jump) > kPi) offset -= 2 * kPi * std::round(jump / (2 * kPi));
        vs[k] += offset;
      }
    }
    std::vector<double> periods;
    for (std::size_t k = 1; k < ts.size(); ++k) periods.push_back(double(ts[k] - ts[k - 1]));
    const double median_period = periods.empty() ? 0 : Median(periods);
    const double max_gap = std::max(double(options.max_gap_ns), options.gap_factor * median_period);
    std::size_t k = 0;  // ts[k] <= t[f] < ts[k + 1], advanced with f
    for (std::size_t f = 0; f < t.size(); ++f) {
      if (t[f] < ts.front() || t[f] > ts.back()) continue;
      while (k + 1 < ts.size() && ts[k + 1] <= t[f]) ++k;
      if (ts[k] == t[f] || k + 1 == ts.size()) {
        if (ts[k] == t[f]) out[f][j] = vs[k];
        continue;
      }
      const double gap = double(ts[k + 1] - ts[k]);
      if (gap > max_gap) continue;
      const double a = double(t[f] - ts[k]) / gap;
      out[f][j] = vs[k] + a * (vs[k + 1] - vs[k]);
    }
  }
  return out;
}

MethodMetrics Compare(const std::string& method, const io::StatesTable& states,
                      const std::vector<std::vector<double>>& reference_at_frames,
                      const std::vector<double>& reference_sigma,
                      const std::vector<JointInfo>& joints,
                      const std::vector<double>& ms_per_frame) {
  if (reference_at_frames.size() != states.timestamps_ns.size())
    throw Error(ErrorCode::kInternal,
                "replay::Compare: " + std::to_string(reference_at_frames.size()) +
                    " reference rows for " + std::to_string(states.timestamps_ns.size()) +
                    " frames");
  MethodMetrics m;
  m.method = method;
  m.frames = int(states.timestamps_ns.size());
  m.errors.assign(states.timestamps_ns.size(), std::vector<double>(joints.size(), kNaN));
  for (std::size_t f = 0; f < states.values.size(); ++f) {
    const auto& row = states.values[f];
    if (std::any_of(row.begin(), row.end(), [](double v) { return std::isfinite(v); }))
      ++m.frames_estimated;
  }
  for (std::size_t j = 0; j < joints.size(); ++j) {
    const auto col = std::find(states.joints.begin(), states.joints.end(), joints[j].name);
    JointMetrics jm;
    jm.unit = joints[j].angle ? "rad" : "m";
    const double sigma_ref = j < reference_sigma.size() ? reference_sigma[j] : 0;
    double sum_abs = 0, sum_sq = 0, sum = 0, first = kNaN, turns = 0, sum_abs_known = 0;
    int within = 0, known = 0;
    // A wheel's whole turns are taken at the first frame that knows its angle (sd under
    // kKnownWheelSigma: a correction marker seen), else at the first compared one. Before that
    // its angle is unknown, and the whole turns of an error near half a turn are anyone's.
    std::size_t anchor = 0;    // the drift counts from that frame on
    bool found_known = false;  // a frame with the angle known (else every frame counts)
    if (joints[j].wheel && col != states.joints.end()) {
      const std::size_t c = std::size_t(col - states.joints.begin());
      bool found = false;
      for (int pass = 0; pass < 2 && !found; ++pass)
        for (std::size_t f = 0; f < states.timestamps_ns.size() && !found; ++f) {
          const double ref = reference_at_frames[f][j], est = states.values[f][c];
          const double sd = states.sigmas[f][c];
          if (!std::isfinite(ref) || !std::isfinite(est)) continue;
          if (pass == 0 && !(sd < kKnownWheelSigma)) continue;
          turns = 2 * kPi * std::round((est - ref) / (2 * kPi));
          first = est - ref - turns;
          anchor = f;
          found = true;
          found_known = pass == 0;
        }
    }
    for (std::size_t f = 0; f < states.timestamps_ns.size(); ++f) {
      const double ref = reference_at_frames[f][j];
      if (!std::isfinite(ref)) continue;
      ++jm.frames_with_reference;
      if (col == states.joints.end()) continue;
      const std::size_t c = std::size_t(col - states.joints.begin());
      const double est = states.values[f][c];
      if (!std::isfinite(est)) continue;
      double e = est - ref;
      if (joints[j].wheel) e -= turns;
      if (!std::isfinite(first)) first = e;
      m.errors[f][j] = e;
      ++jm.frames_compared;
      sum_abs += std::abs(e);
      sum_sq += e * e;
      sum += e;
      jm.max_abs = std::max(jm.max_abs, std::abs(e));
      const double s = states.sigmas[f][c];
      // The drift: how far the error wanders while the method says it knows the angle (a frame
      // whose sd says it does not is the 2 sigma share's to judge, not the drift's).
      if (joints[j].wheel && f >= anchor &&
          (!std::isfinite(s) || s < kKnownWheelSigma || !found_known))
        jm.max_drift = std::max(jm.max_drift, std::abs(e - first));
      if (joints[j].wheel && std::isfinite(s) && s < kKnownWheelSigma) {
        sum_abs_known += std::abs(e);
        ++known;
      }
      if (std::isfinite(s) && std::abs(e) <= 2 * std::sqrt(s * s + sigma_ref * sigma_ref)) ++within;
    }
    const int n = jm.frames_compared;
    if (n > 0) {
      jm.mae = sum_abs / n;
      jm.rmse = std::sqrt(sum_sq / n);
      jm.bias = sum / n;
      jm.coverage_2sigma = double(within) / n;
    } else {
      jm.mae = jm.rmse = jm.bias = jm.max_abs = jm.coverage_2sigma = kNaN;
    }
    jm.mae_known = known > 0 ? sum_abs_known / known : kNaN;
    jm.known_fraction = n > 0 ? double(known) / n : kNaN;
    if (!joints[j].wheel) jm.max_drift = jm.mae_known = jm.known_fraction = kNaN;
    jm.valid_fraction = jm.frames_with_reference ? double(n) / jm.frames_with_reference : kNaN;
    m.joints.push_back(jm);
  }
  m.median_ms_per_frame = Median(ms_per_frame);
  m.p99_ms_per_frame = Percentile(ms_per_frame, 99);
  return m;
}

void WriteErrors(const std::string& path, const std::vector<TimestampNs>& t,
                 const std::vector<JointInfo>& joints,
                 const std::vector<std::vector<double>>& reference_at_frames,
                 const std::vector<std::vector<double>>& errors) {
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial);
    if (!out) throw IoError("cannot write " + partial);
    out.precision(10);
    out << "#timestamp [ns]";
    for (const JointInfo& j : joints) out << ',' << j.name << "_reference," << j.name << "_error";
    out << '\n';
    for (std::size_t f = 0; f < t.size(); ++f) {
      out << t[f];
      for (std::size_t j = 0; j < joints.size(); ++j) {
        out << ',';
        if (std::isfinite(reference_at_frames[f][j])) out << reference_at_frames[f][j];
        out << ',';
        if (std::isfinite(errors[f][j])) out << errors[f][j];
      }
      out << '\n';
    }
    if (!out.flush()) throw IoError("cannot write " + partial);
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) throw IoError("cannot write " + path);
}

namespace {

nlohmann::json MethodJson(const Report& r, const MethodMetrics& m) {
  nlohmann::json j;
  j["frames"] = m.frames;
  j["frames_estimated"] = m.frames_estimated;
  nlohmann::json& joints = j["joints"] = nlohmann::json::object();
  nlohmann::json& wheels = j["wheels"] = nlohmann::json::object();
  for (std::size_t k = 0; k < r.joints.size(); ++k) {
    const JointMetrics& jm = m.joints[k];
    joints[r.joints[k].name] = {{"unit", jm.unit},
                                {"mae", Num(jm.mae)},
                                {"rmse", Num(jm.rmse)},
                                {"bias", Num(jm.bias)},
                                {"max_abs", Num(jm.max_abs)},
                                {"coverage_2sigma", Num(jm.coverage_2sigma)},
                                {"valid_fraction", Num(jm.valid_fraction)},
                                {"frames_compared", jm.frames_compared}};
    if (r.joints[k].wheel)
      wheels[r.joints[k].name] = {{"max_drift_rad", Num(jm.max_drift)},
                                  {"mae_known", Num(jm.mae_known)},
                                  {"known_fraction", Num(jm.known_fraction)}};
  }
  j["timing"] = {{"median_ms_per_frame", Num(m.median_ms_per_frame)},
                 {"p99_ms_per_frame", Num(m.p99_ms_per_frame)}};
  return j;
}

}  // namespace

void WriteMetricsJson(const std::string& path, const Report& r) {
  nlohmann::json j;
  j["log"] = r.log;
  j["reference"] = r.reference;
  j["frames"] = r.frames;
  j["duration_s"] = r.duration_s;
  j["frames_processed"] = r.frames_processed;
  j["frames_skipped"] = r.frames_skipped;
  j["interrupted"] = r.interrupted;
  nlohmann::json skipped = nlohmann::json::array();
  for (const auto& [t, why] : r.skipped_frames)
    skipped.push_back({{"timestamp_ns", t}, {"reason", why}});
  j["skipped_frames"] = skipped;
  j["warnings"] = r.warnings;
  j["smoothing"] = {{"states", r.smoothed},
                    {"lag_frames", r.smoothed == "none" ? 0 : r.smooth_lag}};
  nlohmann::json& sig = j["reference_sigma"] = nlohmann::json::object();
  for (std::size_t k = 0; k < r.joints.size(); ++k)
    if (k < r.reference_sigma.size() && r.reference_sigma[k] > 0)
      sig[r.joints[k].name] = r.reference_sigma[k];
  j["methods"] = nlohmann::json::object();
  for (const MethodMetrics& m : r.methods) j["methods"][m.method] = MethodJson(r, m);
  if (!r.against_truth.empty()) {
    j["truth"] = {{"methods", nlohmann::json::object()}};
    for (const MethodMetrics& m : r.against_truth)
      j["truth"]["methods"][m.method] = MethodJson(r, m);
  }
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial);
    out << j.dump(2) << '\n';
    if (!out.flush()) throw IoError("cannot write " + partial);
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) throw IoError("cannot write " + path);
}

namespace {

std::string Cell(double v, int width, int precision, const char* suffix = "") {
  char buf[64];
  if (!std::isfinite(v))
    std::snprintf(buf, sizeof buf, "%*s", width, "-");
  else
    std::snprintf(buf, sizeof buf, "%*.*f%s", width, precision, v, suffix);
  return buf;
}

// Roll joints, then steering joints, then the other non-wheel joints: the poster's columns first.
std::vector<std::size_t> PosterColumns(const std::vector<JointInfo>& joints) {
  std::vector<std::size_t> cols;
  auto add = [&](auto pred) {
    for (std::size_t k = 0; k < joints.size(); ++k)
      if (!joints[k].wheel && pred(joints[k].name) &&
          std::find(cols.begin(), cols.end(), k) == cols.end())
        cols.push_back(k);
  };
  add([](const std::string& n) { return n.find("roll") != std::string::npos; });
  add([](const std::string& n) { return n.find("steer") != std::string::npos; });
  add([](const std::string&) { return true; });
  return cols;
}

}  // namespace

std::string FormatPosterTable(const Report& r, const std::vector<MethodMetrics>& methods,
                              const std::string& title) {
  std::ostringstream o;
  const std::vector<std::size_t> cols = PosterColumns(r.joints);
  o << title << "\n";
  o << "MAE per joint (deg, mm) and maximum wheel drift (rad), " << r.frames << " frames, "
    << Cell(r.duration_s, 0, 1) << " s\n";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%-12s", "method");
  o << buf;
  for (std::size_t k : cols) {
    std::snprintf(buf, sizeof buf, " %18s", r.joints[k].name.c_str());
    o << buf;
  }
  o << "   max drift   estimated\n";
  for (const MethodMetrics& m : methods) {
    std::snprintf(buf, sizeof buf, "%-12s", m.method.c_str());
    o << buf;
    for (std::size_t k : cols) {
      const JointInfo& j = r.joints[k];
      o << ' ' << Cell(m.joints[k].mae * Scale(j), 14, j.angle ? 3 : 2) << ' ' << DisplayUnit(j);
    }
    double drift = kNaN;
    for (std::size_t k = 0; k < r.joints.size(); ++k)
      if (r.joints[k].wheel && std::isfinite(m.joints[k].max_drift))
        drift =
            std::isfinite(drift) ? std::max(drift, m.joints[k].max_drift) : m.joints[k].max_drift;
    o << Cell(drift, 10, 3, " rad");
    std::snprintf(buf, sizeof buf, "   %5.1f%%\n",
                  m.frames ? 100.0 * m.frames_estimated / m.frames : 0.0);
    o << buf;
  }
  return o.str();
}

std::string FormatJointTable(const Report& r, const std::vector<MethodMetrics>& methods) {
  std::ostringstream o;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-18s %-11s %-4s %10s %10s %10s %10s %8s %7s %10s\n", "joint",
                "method", "unit", "MAE", "RMSE", "bias", "max", "in 2σ", "valid", "drift rad");
  o << buf;
  for (std::size_t k = 0; k < r.joints.size(); ++k) {
    const JointInfo& j = r.joints[k];
    for (const MethodMetrics& m : methods) {
      const JointMetrics& jm = m.joints[k];
      const double s = Scale(j);
      const int p = j.angle ? 4 : 3;
      std::snprintf(buf, sizeof buf, "%-18s %-11s %-4s %s %s %s %s %s%% %s%% %s\n", j.name.c_str(),
                    m.method.c_str(), DisplayUnit(j), Cell(jm.mae * s, 10, p).c_str(),
                    Cell(jm.rmse * s, 10, p).c_str(), Cell(jm.bias * s, 10, p).c_str(),
                    Cell(jm.max_abs * s, 10, p).c_str(),
                    Cell(100 * jm.coverage_2sigma, 6, 1).c_str(),
                    Cell(100 * jm.valid_fraction, 6, 1).c_str(),
                    j.wheel ? Cell(jm.max_drift, 10, 4).c_str() : "");
      o << buf;
    }
  }
  for (const MethodMetrics& m : methods) {
    std::snprintf(
        buf, sizeof buf, "%s: %d of %d frames estimated, %s ms per frame median, %s p99\n",
        m.method.c_str(), m.frames_estimated, m.frames, Cell(m.median_ms_per_frame, 0, 2).c_str(),
        Cell(m.p99_ms_per_frame, 0, 2).c_str());
    o << buf;
  }
  return o.str();
}

}  // namespace optikin::replay
