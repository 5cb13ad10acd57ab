// The camera's response from its frames (measure/response_estimate.h): the default rover
// rendered through each curve, its camera file silent, the curve told from the tags' edges.
#include "optikin/measure/response_estimate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "optikin/sim/renderer.h"
#include "rendered.h"

namespace optikin::measure {
namespace {

using testing_rendered::kStates;
using testing_rendered::Rig;

// The estimate from the three test states rendered through `response` (noise as the renderer's
// default), with `supersampling` samples per axis on tag edges.
ResponseEstimate EstimateFromRenders(const camera::Response& response, int supersampling = 3) {
  camera::Camera cam = Rig().camera;
  cam.set_response(response);
  sim::RenderOptions o;
  o.supersampling = supersampling;
  const sim::Renderer r(Rig().rover, cam, o);
  // The estimator is given the camera as its file says it: no response.
  ResponseEstimator estimator(Rig().rover, Rig().camera);
  int used = 0;
  for (std::size_t k = 0; k < kStates.size(); ++k)
    used += estimator.Add(r.Render(kStates[k].data(), {}, {}, k + 1));
  EXPECT_GE(used, 9);
  const ResponseEstimate e = estimator.Estimate();
  std::printf("%s rendered (supersampling %d): %s\n", camera::ResponseName(response).c_str(),
              supersampling, e.summary.c_str());
  return e;
}

TEST(ResponseEstimate, ALinearCameraIsToldLinear) {
  const ResponseEstimate e = EstimateFromRenders(camera::ParseResponse("linear"));
  ASSERT_TRUE(e.ok) << e.summary;
  EXPECT_EQ(e.response.curve, camera::Response::Curve::kLinear) << e.summary;
  EXPECT_NEAR(e.gamma, 1.0, 0.25);
  EXPECT_GT(e.gamma_sigma, 0);
  EXPECT_GE(e.edges, 12);
}

// A gamma 2.2 camera and an sRGB one are both gamma-encoded: the edges do not tell them apart
// (nor the corners much), and sRGB, what most pipelines encode, is taken for both; never linear.
// The renderer's 3 x 3 samples per tag-edge pixel pull the fitted exponent up (measured
// 2.46-2.87 on the default rover's renders); with 8 x 8 it is 2.31 on the short preset.
TEST(ResponseEstimate, GammaAndSrgbCamerasAreToldGammaEncoded) {
  for (const char* curve : {"gamma 2.2", "srgb"}) {
    const ResponseEstimate e = EstimateFromRenders(camera::ParseResponse(curve));
    ASSERT_TRUE(e.ok) << e.summary;
    EXPECT_EQ(e.response.curve, camera::Response::Curve::kSrgb) << curve << ": " << e.summary;
    EXPECT_FALSE(e.response.specified);  // the frames', not the file's
    EXPECT_GT(e.gamma, 1.8) << curve;
    EXPECT_LT(e.gamma, 3.2) << curve;
  }
}

// Between linear and the gamma cameras an exponent of its own is taken.
TEST(ResponseEstimate, AGammaOneAndAHalfCameraGetsItsOwnExponent) {
  const ResponseEstimate e = EstimateFromRenders(camera::ParseResponse("gamma 1.5"), 8);
  ASSERT_TRUE(e.ok) << e.summary;
  EXPECT_EQ(e.response.curve, camera::Response::Curve::kGamma) << e.summary;
  EXPECT_NEAR(e.response.gamma, 1.5, 0.25) << e.summary;
}

// Read through the response its frames show, a linear camera's tags come out unbiased (through
// the gamma 2.2 otherwise assumed they are 0.26 px too large, Tags.ALinearCameras...).
TEST(ResponseEstimate, TheEstimatedResponseLeavesALinearCamerasCornersUnbiased) {
  camera::Camera linear = Rig().camera;
  linear.set_response(camera::ParseResponse("linear"));
  const sim::Renderer r(Rig().rover, linear, sim::RenderOptions());
  ResponseEstimator estimator(Rig().rover, Rig().camera);
  for (std::size_t k = 0; k < kStates.size(); ++k)
    estimator.Add(r.Render(kStates[k].data(), {}, {}, k + 1));
  camera::Camera as_estimated = Rig().camera;
  as_estimated.set_response(estimator.Estimate().response);
  const Image im = r.Render(kStates[1].data(), {}, {}, 7);
  const auto truth = testing_rendered::Truth(kStates[1].data());
  Measurer meas(Rig().rover, as_estimated);
  const FrameMeasurements f = meas.Measure(im, 0, kStates[1].data());
  const auto corners = testing_rendered::OfType(f, MeasurementType::kTagCorner);
  ASSERT_EQ(corners.size(), 16u);
  double outward = 0;
  for (std::size_t t = 0; t + 4 <= corners.size(); t += 4) {
    Vec2d centre = Vec2d::Zero();
    for (std::size_t a = 0; a < 4; ++a) centre += 0.25 * truth.at(corners[t + a]->id).pixel;
    for (std::size_t a = 0; a < 4; ++a) {
      Vec2d uv;
      ASSERT_TRUE(as_estimated.Project(corners[t + a]->obs.bearing, &uv));
      outward += (uv - centre).norm() - (truth.at(corners[t + a]->id).pixel - centre).norm();
    }
  }
  outward /= double(corners.size());
  std::printf("linear camera through the estimated response: corners %.3f px out\n", outward);
  EXPECT_LT(std::abs(outward), 0.03);
}

// Frames without a tag big enough say so and keep the default: never a guess.
TEST(ResponseEstimate, FramesWithoutTagsKeepTheDefaultAndSaySo) {
  ResponseEstimator estimator(Rig().rover, Rig().camera);
  Image black;
  black.width = Rig().camera.width();
  black.height = Rig().camera.height();
  black.rgb.assign(std::size_t(black.width) * black.height * 3, 0);
  EXPECT_EQ(estimator.Add(black), 0);
  Image wrong_size;
  wrong_size.width = 8;
  wrong_size.height = 8;
  wrong_size.rgb.assign(8 * 8 * 3, 128);
  EXPECT_EQ(estimator.Add(wrong_size), 0);
  const ResponseEstimate e = estimator.Estimate();
  EXPECT_FALSE(e.ok);
  EXPECT_EQ(e.response.curve, camera::Response::Curve::kGamma);
  EXPECT_DOUBLE_EQ(e.response.gamma, 2.2);
  EXPECT_NE(e.summary.find("too few tag edges"), std::string::npos) << e.summary;
}

}  // namespace
}  // namespace optikin::measure
