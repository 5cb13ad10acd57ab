// The rocker-bogie (calib/rocker_bogie.yaml) in the estimator's costs: the tag corners of every
// link, seen through the differential (the right rocker a linear mimic of the left), the bogies
// and the knuckles, through ceres::GradientChecker; its kinematics Jacobian against numeric
// derivatives of the forward kinematics.
#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <string>

#include "estimate/gradient_check.h"
#include "estimate/projected.h"
#include "optikin/estimate/costs.h"
#include "optikin/estimate/kinematics_jacobian.h"

namespace optikin::estimate {
namespace {

using testing_projected::ExpectGradientsOk;

const io::RoverSetup& RockerBogie() {
  static const io::RoverSetup r =
      io::ReadRoverSetup(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rocker_bogie.yaml");
  return r;
}

// Every joint away from zero: the rockers and bogies tilted, the corners steered.
std::vector<double> Tilted() {
  return {0.06, -0.11, 0.08, 0.21, 0.18, -0.2, -0.17, 0.4, -1.2, 2.0, 0.3, -0.7, 1.1};
}

TEST(RockerBogieCosts, EveryTaggedLinksCornersThroughTheGradientChecker) {
  const kinematics::RoverModel& rover = RockerBogie().rover;
  std::vector<double> x = Tilted();
  ASSERT_EQ(x.size(), std::size_t(rover.num_states()));
  std::mt19937_64 rng(11);
  testing_projected::ProjectOptions po;
  po.sigma_px = 0.3;
  po.tag_edge_ends_corr = -0.55;
  po.tag_edge_common_sigma_px = 0.03;
  po.correction = false;
  po.flow = false;
  const measure::FrameMeasurements frame =
      testing_projected::Project(rover, RockerBogie().camera, x, nullptr, 0, 0, po, rng);
  std::map<int, std::vector<PointObservation>> points;
  std::map<int, std::vector<const measure::Measurement*>> sources;
  for (const measure::Measurement& m : frame.measurements) {
    PointObservation o;
    ASSERT_TRUE(MakeSphereObservation(m.obs, 1.0, &o));
    o.p_in_link = m.p_in_link;
    points[m.link].push_back(o);
    sources[m.link].push_back(&m);
  }
  int links = 0;
  for (const char* name : {"rocker_left", "rocker_right", "bogie_left", "bogie_right", "knuckle_fl",
                           "knuckle_fr", "knuckle_rl", "knuckle_rr"}) {
    SCOPED_TRACE(name);
    const int l = rover.LinkIndex(name);
    std::vector<PointObservation> pts = points[l];
    std::vector<const measure::Measurement*> ms = sources[l];
    ASSERT_EQ(pts.size(), 4u) << "its tag's four corners in view";
    const std::vector<CorrelatedPoints> groups = GroupTagCorners(&ms, &pts);
    LinkBearingsCost cost(std::make_shared<KinematicsCache>(rover), rover.cam_from_mount, l, pts,
                          groups);
    ExpectGradientsOk(cost, {x.data()});
    ++links;
  }
  EXPECT_EQ(links, 8);
}

TEST(RockerBogieCosts, TheKinematicsJacobianThroughTheDifferential) {
  const kinematics::RoverModel& rover = RockerBogie().rover;
  KinematicsJacobian kin(rover);
  const std::vector<double> x = Tilted();
  kin.Update(x.data());
  const int n = rover.num_states();
  const int right = rover.LinkIndex("knuckle_fr"), rocker = rover.StateIndex("rocker_left");
  for (std::size_t l = 0; l < rover.links.size(); ++l) {
    const Vec3d p_in_link(0.01, -0.02, 0.03);
    const Vec3d p = kin.mount_from_link(int(l)) * p_in_link;
    std::vector<double> J(std::size_t(3 * n));
    kin.PointJacobian(int(l), p, J.data());
    for (int s = 0; s < n; ++s) {
      const Vec3d d = testing_projected::NumericPointDerivative(rover, x, l, p_in_link, s);
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(J[std::size_t(k * n + s)], d[k], 1e-8) << rover.links[l].name << " " << s;
      if (int(l) == right && s == rocker) {
        EXPECT_GT(d.norm(), 0.1) << "the left rocker's state moves the right front knuckle";
      }
    }
  }
}

}  // namespace
}  // namespace optikin::estimate
