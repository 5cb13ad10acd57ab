// The per-frame consistency check (JointOptions::chi2_inflation): marker points whose stated
// noise is three times too small (a noise model too hopeful for the images) give a covariance
// nine times too small without it; with it, the frame's chi-square divides their information and
// the estimate lands inside its covariance again. Data as noisy as stated are left alone. A tag
// fitted off its edges (the tag robust loss, JointOptions::tag_robust_scale) does not pull
// the state with it.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "estimate/projected.h"
#include "optikin/estimate/joint_estimator.h"
#include "optikin/io/rover_io.h"

namespace optikin::estimate {
namespace {

struct Consistency {
  double nees_per_dof = 0;  // over the axles' and steering's states
  double mean_factor = 0;   // the points' variance factor, per frame
};

// `stated_scale`: the marker points' stated sigma over their true one.
Consistency RunChecked(double stated_scale, bool inflation) {
  const kinematics::RoverModel& rover = testing_projected::DefaultRig().rover;
  const std::vector<int> states = {
      rover.StateIndex("front_axle_roll"), rover.StateIndex("front_axle_height"),
      rover.StateIndex("rear_axle_roll"),  rover.StateIndex("rear_axle_height"),
      rover.StateIndex("front_steer"),     rover.StateIndex("rear_steer")};
  testing_projected::ProjectOptions po;
  po.sigma_px = 0.3;
  po.correction_sigma_px = 0.5;
  po.flow_sigma_px = 0.3;
  JointOptions jo;
  jo.chi2_inflation = inflation;
  Consistency c;
  int samples = 0;
  constexpr TimestampNs kStep = 100'000'000;
  for (int seed = 0; seed < 8; ++seed) {
    JointEstimator est(rover, jo);
    std::mt19937_64 rng(700 + std::uint64_t(seed));
    std::vector<double> prev;
    for (int k = 0; k < 15; ++k) {
      const std::vector<double> x = testing_projected::StateAt(0.1 * k);
      measure::FrameMeasurements f =
          testing_projected::Project(rover, testing_projected::DefaultRig().camera, x,
                                     k > 0 ? &prev : nullptr, k * kStep, (k - 1) * kStep, po, rng);
      for (measure::Measurement& m : f.measurements)
        if (m.type != measure::MeasurementType::kFlow)
          m.obs.cov_tangent *= stated_scale * stated_scale;
      const StateEstimate e = est.Estimate(f);
      prev = x;
      EXPECT_TRUE(e.status.estimated);
      if (k < 3) continue;  // the start's prior
      Eigen::VectorXd err(states.size());
      Eigen::MatrixXd cov(states.size(), states.size());
      for (std::size_t i = 0; i < states.size(); ++i) {
        err[int(i)] = e.state[states[i]] - x[std::size_t(states[i])];
        for (std::size_t j = 0; j < states.size(); ++j)
          cov(int(i), int(j)) = e.covariance(states[i], states[j]);
      }
      c.nees_per_dof += err.dot(cov.ldlt().solve(err)) / double(states.size());
      c.mean_factor += e.status.variance_factor_points;
      ++samples;
    }
  }
  c.nees_per_dof /= samples;
  c.mean_factor /= samples;
  return c;
}

TEST(Consistency, AFrameWhoseResidualsExceedTheirNoiseModelWidensItsCovariance) {
  const Consistency hopeful = RunChecked(1.0 / 3, false), checked = RunChecked(1.0 / 3, true);
  std::printf(
      "stated sigma a third of the true: NEES/dof %.2f unchecked, %.2f checked (factor %.1f)\n",
      hopeful.nees_per_dof, checked.nees_per_dof, checked.mean_factor);
  EXPECT_GT(hopeful.nees_per_dof, 4.0);
  EXPECT_LT(checked.nees_per_dof, 2.0);
  EXPECT_GT(checked.mean_factor, 4.0);
}

TEST(Consistency, DataAsNoisyAsStatedAreLeftAlone) {
  const Consistency c = RunChecked(1.0, true);
  std::printf("stated sigma right: NEES/dof %.2f, mean factor %.3f\n", c.nees_per_dof,
              c.mean_factor);
  EXPECT_LT(c.mean_factor, 1.05);
  EXPECT_NEAR(c.nees_per_dof, 1.0, 0.5);
}

// One of the front axle's two tags seen 1.2 px off (its edges fitted onto a shadow or a plate's
// rim beside them: world 7's knuckle tag, docs/estimation.md) in every frame, the other tags
// as noisy as stated (0.1 px). Plain least squares splits the difference; with the Cauchy loss
// on each corner's innovation the tag that disagrees with the rest weighs little.
TEST(Consistency, ATagFittedOffItsEdgesDoesNotPullTheState) {
  const kinematics::RoverModel& rover = testing_projected::DefaultRig().rover;
  const int roll = rover.StateIndex("front_axle_roll"),
            height = rover.StateIndex("front_axle_height");
  auto run = [&](double scale) {
    testing_projected::ProjectOptions po;
    po.sigma_px = 0.1;
    JointOptions jo;
    jo.tag_robust_scale = scale;
    JointEstimator est(rover, jo);
    const auto e =
        testing_projected::RunDrive(est, 10, po, 77, [](int, measure::FrameMeasurements* f) {
          for (measure::Measurement& m : f->measurements) {
            if (m.type != measure::MeasurementType::kTagCorner || m.id.rfind("0:", 0) != 0)
              continue;
            const double px = 1.2 / 330;  // ~1.2 px at the camera's ~330 px per radian there
            m.obs.bearing = (m.obs.bearing + px * m.obs.tangent_basis.col(0)).normalized();
            m.obs.tangent_basis = camera::TangentBasis(m.obs.bearing);
          }
        });
    for (const StateEstimate& s : e) EXPECT_TRUE(s.status.estimated);
    const std::vector<double> x = testing_projected::StateAt(0.9);
    return std::make_pair(std::abs(e.back().state[roll] - x[std::size_t(roll)]),
                          std::abs(e.back().state[height] - x[std::size_t(height)]));
  };
  const auto plain = run(0), robust = run(3);
  std::printf("a tag 1.2 px off: front roll %.5f / height %.6f off plain, %.5f / %.6f robust\n",
              plain.first, plain.second, robust.first, robust.second);
  EXPECT_LT(robust.first, 0.4 * plain.first);
  EXPECT_LT(robust.second, 0.5 * plain.second);
}

}  // namespace
}  // namespace optikin::estimate
