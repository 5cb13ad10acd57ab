// The kinematics Jacobian (estimate/kinematics_jacobian.h) every estimator differentiates
// through: against numeric derivatives of the forward kinematics on the default rover (its
// Ackermann mimics) and on a linear mimic (a rocker-bogie's differential), and its state limit.
#include "optikin/estimate/kinematics_jacobian.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "estimate/projected.h"
#include "optikin/core/error.h"
#include "optikin/io/rover_io.h"

namespace optikin::estimate {
namespace {

using kinematics::Rigid3d;
using testing_projected::StateAt;

const kinematics::RoverModel& DefaultRover() {
  static const kinematics::RoverModel r =
      io::ReadRover(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml");
  return r;
}

TEST(KinematicsJacobian, MatchesNumericDerivatives) {
  KinematicsJacobian kin(DefaultRover());
  const std::vector<double> x = StateAt(1.3);
  kin.Update(x.data());
  const int n = DefaultRover().num_states();
  for (std::size_t l = 0; l < DefaultRover().links.size(); ++l) {
    const Vec3d p_in_link(0.01, -0.02, 0.03);
    const Vec3d p = kin.mount_from_link(int(l)) * p_in_link;
    std::vector<double> J(std::size_t(3 * n));
    kin.PointJacobian(int(l), p, J.data());
    for (int s = 0; s < n; ++s) {
      const Vec3d d = testing_projected::NumericPointDerivative(DefaultRover(), x, l, p_in_link, s);
      for (int r = 0; r < 3; ++r)
        EXPECT_NEAR(J[std::size_t(r * n + s)], d[r], 1e-7)
            << DefaultRover().links[l].name << " " << s;
    }
  }
}

// A rocker-bogie's differential as a linear mimic (the right rocker = -1 x the left + 0.01), a
// bogie on the mimic: the point Jacobian through the mimic is the numeric one.
TEST(KinematicsJacobian, ALinearMimicsJacobianMatchesNumericDerivatives) {
  kinematics::RoverModel r;
  r.links.resize(4);
  r.links[0].name = "mount";
  r.links[1].name = "rocker_left";
  r.links[2].name = "rocker_right";
  r.links[3].name = "bogie_right";
  auto joint = [](const char* name, const char* parent, const char* child, const Vec3d& at,
                  const Vec3d& axis) {
    kinematics::Joint j;
    j.name = name;
    j.type = kinematics::JointType::kRevolute;
    j.parent = parent;
    j.child = child;
    j.parent_from_joint.t = at;
    j.axis = axis.normalized();
    return j;
  };
  r.joints.push_back(joint("rocker_l", "mount", "rocker_left", Vec3d(-0.3, 0, 0), Vec3d::UnitX()));
  r.joints.push_back(joint("rocker_r", "mount", "rocker_right", Vec3d(0.3, 0, 0), Vec3d::UnitX()));
  r.joints.back().mimic = kinematics::LinearMimic{"rocker_l", -1, 0.01};
  r.joints.push_back(
      joint("bogie_r", "rocker_right", "bogie_right", Vec3d(0, -0.2, -0.1), Vec3d(1, 0.1, 0)));
  r.state_names = {"rocker_l", "bogie_r"};
  ASSERT_EQ(r.Finalize(), "");
  KinematicsJacobian kin(r);
  const std::vector<double> x = {0.17, -0.4};
  kin.Update(x.data());
  for (int l = 1; l < 4; ++l) {
    const Vec3d p_in_link(0.05, -0.12, 0.03);
    const Vec3d p = kin.mount_from_link(l) * p_in_link;
    std::vector<double> J(6);
    kin.PointJacobian(l, p, J.data());
    for (int s = 0; s < 2; ++s) {
      std::vector<double> xp = x, xm = x;
      xp[std::size_t(s)] += 1e-6;
      xm[std::size_t(s)] -= 1e-6;
      std::vector<Rigid3d> pp, pm;
      kinematics::ForwardKinematics(r, xp.data(), &pp);
      kinematics::ForwardKinematics(r, xm.data(), &pm);
      const Vec3d d = (pp[std::size_t(l)] * p_in_link - pm[std::size_t(l)] * p_in_link) / 2e-6;
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(J[std::size_t(k * 2 + s)], d[k], 1e-8) << r.links[std::size_t(l)].name;
      if (l >= 2 && s == 0) {
        EXPECT_GT(d.norm(), 0.01) << "the mimic moves the right side";
      }
    }
  }
}

TEST(KinematicsJacobian, RefusesARoverOfTooManyStates) {
  kinematics::RoverModel r;
  r.name = "centipede";
  r.links.push_back({});
  r.links[0].name = "mount";
  for (int i = 0; i <= kMaxStates; ++i) {
    kinematics::Link l;
    l.name = "l" + std::to_string(i);
    r.links.push_back(l);
    kinematics::Joint j;
    j.name = "j" + std::to_string(i);
    j.type = kinematics::JointType::kPrismatic;
    j.parent = i == 0 ? "mount" : "l" + std::to_string(i - 1);
    j.child = l.name;
    r.joints.push_back(j);
    r.state_names.push_back(j.name);
  }
  ASSERT_EQ(r.Finalize(), "");
  EXPECT_THROW(KinematicsJacobian kin(r), UnsupportedError);
}

}  // namespace
}  // namespace optikin::estimate
