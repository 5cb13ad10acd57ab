#include "optikin/io/states_io.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "optikin/core/error.h"
#include "text.h"

namespace optikin::io {

namespace {

std::string Number(double v) {
  if (!std::isfinite(v)) return "";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

// Free text for a CSV cell: no commas, quotes or line breaks.
std::string Cell(std::string s) {
  for (char& c : s)
    if (c == ',' || c == '\n' || c == '\r' || c == '"') c = c == ',' ? ';' : ' ';
  return s;
}

}  // namespace

StatesWriter::StatesWriter(const std::string& states_path, const std::string& covariance_path,
                           const std::vector<std::string>& joints)
    : states_path_(states_path),
      covariance_path_(covariance_path),
      joints_(joints),
      states_(states_path + ".partial", std::ios::trunc) {
  if (!states_) throw IoError("cannot write " + states_path + ".partial");
  if (!covariance_path.empty()) {
    covariance_.open(covariance_path + ".partial", std::ios::trunc);
    if (!covariance_) throw IoError("cannot write " + covariance_path + ".partial");
  }
  states_ << "#timestamp [ns]";
  for (const auto& j : joints_) states_ << ',' << j << ',' << j << "_sigma";
  states_ << ",status,iterations,final_cost,tag_corners,colour_markers,correction_markers,"
             "flow_tracks,frame_dropped,unobserved,message\n";
}

StatesWriter::~StatesWriter() = default;

void StatesWriter::Append(TimestampNs t, const estimate::StateEstimate* e,
                          const std::string& status_if_none, const std::string& message) {
  const bool ok = e && e->status.estimated;
  const std::size_t n = joints_.size();
  if (ok && std::size_t(e->state.size()) != n)
    throw Error(ErrorCode::kInternal, "StatesWriter: an estimate of " +
                                          std::to_string(e->state.size()) +
                                          " joints for a table of " + std::to_string(n));
  states_ << t;
  for (std::size_t j = 0; j < n; ++j) {
    if (ok)
      states_ << ',' << Number(e->state[long(j)]) << ',' << Number(e->sigma(int(j)));
    else
      states_ << ",,";
  }
  std::string unobserved;
  if (ok)
    for (std::size_t j = 0; j < n; ++j)
      if (!e->observed[j]) unobserved += (unobserved.empty() ? "" : ";") + joints_[j];
  const std::string status =
      ok ? (e->status.initialised ? "initialised" : "ok") : Cell(status_if_none);
  states_ << ',' << status;
  if (e) {
    const auto& s = e->status;
    states_ << ',' << s.iterations << ',' << Number(s.final_cost) << ',' << s.used[0] << ','
            << s.used[1] << ',' << s.used[2] << ',' << s.used[3] << ',' << int(s.frame_dropped);
  } else {
    states_ << ",,,,,,,";
  }
  states_ << ',' << unobserved << ','
          << Cell(e && !e->status.message.empty() ? e->status.message : message) << '\n';
  if (!states_) throw IoError("cannot write " + states_path_ + ".partial (disk full?)");
  if (!covariance_.is_open()) return;
  nlohmann::json j = {{"timestamp_ns", t}, {"estimated", ok}};
  if (ok) {
    j["joints"] = joints_;
    std::vector<double> x(e->state.data(), e->state.data() + n);
    j["state"] = x;
    nlohmann::json rows = nlohmann::json::array();
    for (std::size_t r = 0; r < n; ++r) {
      std::vector<double> row(n);
      for (std::size_t c = 0; c < n; ++c) row[c] = e->covariance(long(r), long(c));
      rows.push_back(row);
    }
    j["covariance"] = rows;
    j["observed"] = e->observed;
    j["status"] = {{"converged", e->status.converged},
                   {"initialised", e->status.initialised},
                   {"covariance_ok", e->status.covariance_ok},
                   {"at_limit", e->status.at_limit},
                   {"frame_dropped", e->status.frame_dropped},
                   {"iterations", e->status.iterations},
                   {"final_cost", e->status.final_cost},
                   {"num_residuals", e->status.num_residuals},
                   {"wheels_reanchored", e->status.wheels_reanchored},
                   {"flow_wheels_against_others", e->status.flow_wheels_against_others},
                   {"variance_factor_points", e->status.variance_factor_points},
                   {"variance_factor_flow", e->status.variance_factor_flow},
                   {"used",
                    {{"tag_corner", e->status.used[0]},
                     {"colour_marker", e->status.used[1]},
                     {"correction_marker", e->status.used[2]},
                     {"flow", e->status.used[3]}}}};
  }
  const std::string why = e && !e->status.message.empty() ? e->status.message : message;
  if (!ok) j["status"] = status_if_none;
  if (!why.empty()) j["message"] = why;
  covariance_ << j.dump() << '\n';
  if (!covariance_) throw IoError("cannot write " + covariance_path_ + ".partial (disk full?)");
}

void StatesWriter::Close() {
  if (closed_) return;
  states_.close();
  if (!states_ || std::rename((states_path_ + ".partial").c_str(), states_path_.c_str()) != 0)
    throw IoError("cannot write " + states_path_);
  if (covariance_.is_open()) {
    covariance_.close();
    if (!covariance_ ||
        std::rename((covariance_path_ + ".partial").c_str(), covariance_path_.c_str()) != 0)
      throw IoError("cannot write " + covariance_path_);
  }
  closed_ = true;
}

StatesTable ReadStates(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read " + path);
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw IoError(path + ": read failed");
  return ParseStates(text.str(), path);
}

StatesTable ParseStates(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  StatesTable t;
  std::string line;
  if (!std::getline(in, line) || line.rfind("#timestamp [ns]", 0) != 0)
    throw InputError(path, "line 1",
                     "expected the header '#timestamp [ns],<joint>,<joint>_sigma,...'");
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) header.push_back(cell);
  }
  std::size_t c = 1;
  while (c + 1 < header.size() && header[c + 1] == header[c] + "_sigma") {
    t.joints.push_back(header[c]);
    c += 2;
  }
  const std::size_t status_col = c;
  if (t.joints.empty() || status_col >= header.size() || header[status_col] != "status")
    throw InputError(path, "line 1", "expected <joint>,<joint>_sigma pairs then 'status'");
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (cells.size() < status_col + 1)
      throw InputError(path, "line " + std::to_string(n),
                       "expected " + std::to_string(header.size()) + " columns, got " +
                           std::to_string(cells.size()));
    const std::string& ts = cells[0];
    if (ts.empty() || ts.size() > 19 || ts.find_first_not_of("0123456789") != std::string::npos)
      throw InputError(path, "line " + std::to_string(n) + ": #timestamp [ns]",
                       "expected a time stamp in integer nanoseconds, got '" + ts + "'");
    t.timestamps_ns.push_back(std::stoll(ts));
    std::vector<double> v, s;
    for (std::size_t j = 0; j < t.joints.size(); ++j) {
      for (int k = 0; k < 2; ++k) {
        const std::string& x = cells[1 + 2 * j + std::size_t(k)];
        double d = std::nan("");
        if (!x.empty() && !internal::ParseFiniteDouble(x, &d))
          throw InputError(path,
                           "line " + std::to_string(n) + ": " + header[1 + 2 * j + std::size_t(k)],
                           "expected a finite number or an empty cell, got '" + x + "'");
        (k == 0 ? v : s).push_back(d);
      }
    }
    t.values.push_back(v);
    t.sigmas.push_back(s);
    t.status.push_back(cells[status_col]);
  }
  return t;
}

}  // namespace optikin::io
