// The rover's own readings of its joints at the frames' times (ReferenceAtFrames).
#include <algorithm>
#include <cmath>

#include "optikin/calibrate/calibrator.h"

namespace optikin::calibrate {

void ReferenceAtFrames(const io::JointTable& table, const std::vector<std::string>& joints,
                       const std::vector<double>& sensor_sigma, const std::vector<TimestampNs>& t,
                       TimestampNs half_window_ns, std::vector<Eigen::VectorXd>* value,
                       std::vector<Eigen::VectorXd>* sigma) {
  const int n = int(joints.size());
  value->assign(t.size(), Eigen::VectorXd::Constant(n, NAN));
  sigma->assign(t.size(), Eigen::VectorXd::Constant(n, NAN));
  for (int j = 0; j < n; ++j) {
    const double sd = j < int(sensor_sigma.size()) ? sensor_sigma[std::size_t(j)] : 0;
    if (!(sd > 0)) continue;
    const auto col = std::find(table.joints.begin(), table.joints.end(), joints[std::size_t(j)]);
    if (col == table.joints.end()) continue;
    const std::size_t c = std::size_t(col - table.joints.begin());
    std::vector<TimestampNs> ts;
    std::vector<double> ys;
    for (std::size_t r = 0; r < table.rows.size(); ++r) {
      const double y = c < table.rows[r].size() ? table.rows[r][c] : NAN;
      if (std::isfinite(y)) {
        ts.push_back(table.timestamps_ns[r]);
        ys.push_back(y);
      }
    }
    std::size_t lo = 0;
    for (std::size_t f = 0; f < t.size(); ++f) {
      while (lo < ts.size() && ts[lo] < t[f] - half_window_ns) ++lo;
      // y = a + b d, d = time from the frame [s]: least squares, a and its variance.
      double s0 = 0, s1 = 0, s2 = 0, sy = 0, sdy = 0;
      for (std::size_t i = lo; i < ts.size() && ts[i] <= t[f] + half_window_ns; ++i) {
        const double d = double(ts[i] - t[f]) * 1e-9;
        s0 += 1;
        s1 += d;
        s2 += d * d;
        sy += ys[i];
        sdy += d * ys[i];
      }
      const double det = s0 * s2 - s1 * s1;
      if (s0 < 2 || !(det > 1e-12 * std::max(1.0, s0 * s2))) continue;
      (*value)[f][j] = (s2 * sy - s1 * sdy) / det;
      (*sigma)[f][j] = sd * std::sqrt(s2 / det);
    }
  }
}

}  // namespace optikin::calibrate
