// The calibration report a person reads (FormatReport).
#include <cstdio>
#include <sstream>

#include "optikin/calibrate/calibrator.h"
#include "solver.h"

namespace optikin::calibrate {

namespace {

// A parameter's value in readable units: degrees or millimetres.
double Readable(const Parameter& p, double v) { return p.unit == "rad" ? RadToDeg(v) : v * 1e3; }
const char* ReadableUnit(const Parameter& p) { return p.unit == "rad" ? "deg" : "mm"; }

}  // namespace

std::string FormatReport(const CalibrationResult& r) {
  using detail::Fmt;
  std::ostringstream o;
  char line[256];
  o << "Calibration: " << r.frames_used << " of " << r.frames << " frames used, " << r.points
    << " bearings, " << r.reference_priors << " reference readings\n";
  std::snprintf(line, sizeof line,
                "Residual RMS (whitened): %.3f before -> %.3f after  (%.3f -> %.3f mrad)\n",
                r.rms_before, r.rms_after, r.rms_angle_before * 1e3, r.rms_angle_after * 1e3);
  o << line;
  std::snprintf(line, sizeof line,
                "Solver: %d iterations, %s, %.1f s; variance factor %.2f; %d outliers\n\n",
                r.iterations, r.converged ? "converged" : "NOT converged", r.seconds,
                r.variance_factor, r.outliers);
  o << line;
  if (r.tag_corners > 0)
    o << "Sigma includes " << r.tag_corners
      << " tag corners' fixed errors (the same in every frame; \"of it fixed\")\n\n";
  std::snprintf(line, sizeof line, "%-26s %12s %12s %10s %10s %10s  %s\n", "parameter", "before",
                "after", "sigma", "of it fixed", "change", "");
  o << line;
  for (const Parameter& p : r.parameters) {
    const std::string unit = std::string("[") + ReadableUnit(p) + "]";
    if (p.estimated) {
      std::snprintf(line, sizeof line, "%-26s %12.4f %12.4f %10.4f %10.4f %10.4f  %s\n",
                    (p.name + " " + unit).c_str(), Readable(p, p.before), Readable(p, p.after),
                    Readable(p, p.sigma), Readable(p, p.sigma_fixed),
                    Readable(p, p.after - p.before), "");
    } else {
      std::snprintf(line, sizeof line, "%-26s %12.4f %12s %10s %10s %10s  held: %s\n",
                    (p.name + " " + unit).c_str(), Readable(p, p.before), "(held)", "-", "-", "-",
                    p.held_because.c_str());
    }
    o << line;
  }
  if (!r.weak_directions.empty()) {
    o << "\nNot observable in this log (held at the rover file's values):\n";
    for (const WeakDirection& w : r.weak_directions) {
      o << "  " << w.held << ": the data sees only the combination";
      for (const auto& [name, c] : w.components) o << " " << Fmt("%+.2f", c) << " " << name;
      o << "\n";
    }
  }
  return o.str();
}

}  // namespace optikin::calibrate
