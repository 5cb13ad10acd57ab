// The camera's response (optikin/camera/response.h): each curve and its inverse round trip, the
// sRGB curve has its published values, a gamma is the power law, and ParseResponse reads what
// the camera files may say and refuses the rest with what it expects.
#include "optikin/camera/response.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace optikin::camera {
namespace {

TEST(Response, EachCurveAndItsInverseRoundTrip) {
  for (const char* name : {"linear", "srgb", "gamma 2.2", "gamma 1.8", "gamma 3"}) {
    const Response r = ParseResponse(name);
    for (int i = 0; i <= 100; ++i) {
      const double v = i / 100.0;
      EXPECT_NEAR(r.FromLinear(r.ToLinear(v)), v, 1e-12) << name << " " << v;
    }
    EXPECT_EQ(r.ToLinear(0), 0) << name;
    EXPECT_NEAR(r.ToLinear(1), 1, 1e-12) << name;
  }
}

TEST(Response, TheCurvesHaveTheirPublishedValues) {
  const Response srgb = ParseResponse("sRGB");
  EXPECT_NEAR(srgb.ToLinear(0.5), 0.21404, 1e-5);        // mid-grey code: 21% of the light
  EXPECT_NEAR(srgb.ToLinear(0.04045), 0.0031308, 1e-7);  // where the linear toe ends
  EXPECT_NEAR(srgb.FromLinear(0.18), 0.46135, 1e-5);
  const Response g = ParseResponse("gamma:2.2");
  EXPECT_NEAR(g.ToLinear(0.5), std::pow(0.5, 2.2), 1e-15);
  EXPECT_EQ(ParseResponse("linear").ToLinear(0.37), 0.37);
  // The default is optikin's assumption before the key existed: gamma 2.2, not from a file.
  const Response d;
  EXPECT_FALSE(d.specified);
  EXPECT_EQ(ResponseName(d), "gamma 2.2");
  EXPECT_TRUE(ParseResponse("linear").specified);
}

TEST(Response, NamesParseBackAndOthersAreRefused) {
  for (const char* name : {"linear", "srgb", "gamma 1.8", "gamma 2.4"})
    EXPECT_EQ(ResponseName(ParseResponse(name)), name);
  for (const char* bad : {"", "log", "gamma", "gamma 0.5", "gamma 5", "gamma 2.2x", "srgb2"}) {
    try {
      ParseResponse(bad);
      ADD_FAILURE() << "accepted `" << bad << "`";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("expected `linear`, `srgb` or `gamma G`"),
                std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace optikin::camera
