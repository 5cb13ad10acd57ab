// One frame through the Measurer: bad images give errors or nothing, a rover it cannot
// measure is refused, and measurements survive the JSON-lines file.
#include "optikin/measure/measurer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>

#include <fstream>
#include "measure/rendered.h"
#include "optikin/core/error.h"
#include "optikin/io/measurements_io.h"
#include "optikin/sim/renderer.h"

namespace optikin::measure {
namespace {

using kinematics::Rigid3d;
using namespace testing_rendered;

TEST(Measurer, BadImagesGiveErrorsOrNothing) {
  Measurer meas(Rig().rover, Rig().camera);
  const auto& q = kStates[0];
  Image wrong;
  wrong.width = 640;
  wrong.height = 512;
  wrong.rgb.assign(640 * 512 * 3, 0);
  EXPECT_THROW(meas.Measure(wrong, 0, q.data()), InputError);
  EXPECT_THROW(meas.Measure(Image{}, 0, q.data()), InputError);
  Image black;
  black.width = Rig().camera.width();
  black.height = Rig().camera.height();
  black.rgb.assign(std::size_t(black.width) * black.height * 3, 0);
  EXPECT_TRUE(meas.Measure(black, 0, q.data()).measurements.empty());
  EXPECT_TRUE(meas.Measure(black, 1, nullptr).measurements.empty());
  Image white = black;
  std::fill(white.rgb.begin(), white.rgb.end(), 255);
  EXPECT_TRUE(meas.Measure(white, 2, q.data()).measurements.empty());
}

TEST(Measurer, AMalformedMeasurementsFileNamesTheLine) {
  const std::string path = testing::TempDir() + "/bad.jsonl";
  for (const std::string& second :
       {std::string("{\"timestamp_ns\": 1"), std::string("{\"timestamp_ns\": 1, \"measurements\": "
                                                         "[{\"type\": \"blob\"}]}")}) {
    {
      std::ofstream f(path);
      f << "{\"timestamp_ns\": 0, \"measurements\": []}\n" << second << "\n";
    }
    try {
      io::ReadMeasurements(path);
      ADD_FAILURE() << "accepted " << second;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
    }
  }
  std::remove(path.c_str());
}

TEST(Measurer, AWheelThatDoesNotSpinAboutItsAxleIsRefused) {
  kinematics::RoverModel rover = Rig().rover;
  rover.joints[std::size_t(rover.JointIndex("wheel_fl"))].axis = Vec3d::UnitZ();
  try {
    Measurer meas(rover, Rig().camera);
    ADD_FAILURE() << "accepted";
  } catch (const UnsupportedError& e) {
    EXPECT_NE(std::string(e.what()).find("wheel_fl"), std::string::npos) << e.what();
  }
}

TEST(Measurer, JsonLinesRoundTrip) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  Measurer meas(Rig().rover, Rig().camera);
  std::vector<FrameMeasurements> frames;
  frames.push_back(meas.Measure(r.Render(kStates[0].data(), {}, {}, 0), 5, kStates[0].data()));
  frames.push_back(meas.Measure(r.Render(kStates[0].data(), {}, {}, 1), 9, kStates[0].data()));
  const std::string path = testing::TempDir() + "/m.jsonl";
  {
    io::MeasurementsWriter w(path);
    for (const auto& f : frames) w.Append(f);
    w.Close();
  }
  const auto back = io::ReadMeasurements(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].timestamp_ns, 9);
  ASSERT_EQ(back[1].measurements.size(), frames[1].measurements.size());
  for (std::size_t i = 0; i < back[1].measurements.size(); ++i) {
    const auto &a = back[1].measurements[i], &b = frames[1].measurements[i];
    EXPECT_EQ(a.type, b.type);
    EXPECT_EQ(a.id, b.id);
    EXPECT_NEAR((a.obs.bearing - b.obs.bearing).norm(), 0, 1e-12);
    EXPECT_NEAR((a.obs.cov_tangent - b.obs.cov_tangent).norm(), 0, 1e-18);
    if (a.type == MeasurementType::kFlow) {
      EXPECT_NEAR((a.pixel_prev - b.pixel_prev).norm(), 0, 1e-9);
    }
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace optikin::measure
