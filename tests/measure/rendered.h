// Shared by the image layer's tests on rendered frames: the default rover and its camera, the
// truth a state projects to, and the error of a measured bearing against it.
#pragma once

#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "optikin/io/rover_io.h"
#include "optikin/measure/measurer.h"

namespace optikin::measure::testing_rendered {

using kinematics::Rigid3d;

inline const std::string kRover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";

inline const io::RoverSetup& Rig() {
  static const io::RoverSetup s = io::ReadRoverSetup(kRover);
  return s;
}

inline std::map<std::string, Measurement> Truth(const double* q) {
  std::map<std::string, Measurement> out;
  for (const auto& m : ProjectModelPoints(Rig().rover, Rig().camera, q)) out[m.id] = m;
  return out;
}

// Pixel distance between a measured bearing and the truth's.
inline double PixelError(const Measurement& m, const Measurement& truth) {
  Vec2d uv;
  EXPECT_TRUE(Rig().camera.Project(m.obs.bearing, &uv));
  return (uv - truth.pixel).norm();
}

inline std::vector<const Measurement*> OfType(const FrameMeasurements& f, MeasurementType t) {
  std::vector<const Measurement*> out;
  for (const auto& m : f.measurements)
    if (m.type == t) out.push_back(&m);
  return out;
}

inline const std::vector<std::vector<double>> kStates = {
    {0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
    {0.1, 0.02, -0.06, -0.01, 0.25, -0.25, 0.3, 0.6, 0.9, 1.2},
    {-0.15, -0.03, 0.12, 0.03, -0.35, 0.3, 2.0, 2.2, 4.0, 5.0},
};

}  // namespace optikin::measure::testing_rendered
