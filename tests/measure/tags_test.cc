// AprilTags on rendered frames: tracked tags' corners where the models put them, fitted from
// an inexact prediction or found by the detector in the view, full-frame detection with the
// right ids, tags from 0 to 85 degrees off axis, and tags that must not be reported.
#include "optikin/measure/measurer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>

#include "measure/rendered.h"
#include "optikin/core/error.h"
#include "optikin/sim/renderer.h"
#include "sim/tag_ring.h"

namespace optikin::measure {
namespace {

using kinematics::Rigid3d;
using namespace testing_rendered;

TEST(Tags, TrackedCornersLandOnTheTruth) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  Measurer meas(Rig().rover, Rig().camera);
  double sum2 = 0, worst = 0, nees = 0;
  int n = 0;
  for (std::size_t k = 0; k < kStates.size(); ++k) {
    const Image im = r.Render(kStates[k].data(), {}, {}, k);
    meas.Reset();
    const FrameMeasurements f = meas.Measure(im, 0, kStates[k].data());
    const auto truth = Truth(kStates[k].data());
    const auto corners = OfType(f, MeasurementType::kTagCorner);
    EXPECT_EQ(corners.size(), 16u) << "state " << k;
    for (const Measurement* m : corners) {
      ASSERT_TRUE(truth.count(m->id)) << m->id;
      const double e = PixelError(*m, truth.at(m->id));
      sum2 += e * e;
      worst = std::max(worst, e);
      const Vec2d d = camera::TangentError(m->obs.tangent_basis, truth.at(m->id).obs.bearing);
      nees += d.dot(m->obs.cov_tangent.inverse() * d) / 2;
      ++n;
    }
    // Each tag's corners share edges: their joint covariance is positive definite, and the two
    // ends of an edge are anti-correlated across it.
    for (std::size_t t = 0; t + 4 <= corners.size(); t += 4) {
      Eigen::Matrix<double, 8, 8> C = Eigen::Matrix<double, 8, 8>::Zero();
      for (int a = 0; a < 4; ++a) {
        const Measurement& m = *corners[t + std::size_t(a)];
        ASSERT_EQ(m.id.back(), char('0' + a));
        ASSERT_FALSE(m.cov_tangent_next.isZero(0)) << m.id;
        const int b = (a + 1) % 4;
        C.block<2, 2>(2 * a, 2 * a) = m.obs.cov_tangent;
        C.block<2, 2>(2 * a, 2 * b) = m.cov_tangent_next;
        C.block<2, 2>(2 * b, 2 * a) = m.cov_tangent_next.transpose();
        C.block<2, 2>(2 * a, 2 * ((a + 2) % 4)) = m.cov_tangent_opposite;
        // Across the edge from this corner to the next, on the sphere.
        const Vec3d e3 = corners[t + std::size_t(b)]->obs.bearing - m.obs.bearing;
        const Vec3d n3 = m.obs.bearing.cross(e3).normalized();
        const Vec2d na = m.obs.tangent_basis.transpose() * n3;
        const Vec2d nb = corners[t + std::size_t(b)]->obs.tangent_basis.transpose() * n3;
        EXPECT_LT(na.dot(m.cov_tangent_next * nb), 0) << m.id;
      }
      EXPECT_TRUE(C.isApprox(C.transpose(), 1e-9)) << corners[t]->id;
      EXPECT_EQ(C.llt().info(), Eigen::Success) << corners[t]->id;
    }
  }
  const double rms = std::sqrt(sum2 / n);
  std::printf("tracked corners: RMS %.3f px, max %.3f px, mean NEES/dof %.2f over %d\n", rms, worst,
              nees / n, n);
  EXPECT_LT(rms, 0.15);
  EXPECT_LT(worst, 0.5);
}

// Corner errors [px] of the tracked tags in a frame rendered at kStates[1], measured with each of
// `options` from `predicted`, and how many tags went to the detector. One frame: rendering is
// most of the time, and these run under the sanitizers too.
struct TrackedErrors {
  double rms = 0, worst = 0;
  int corners = 0, by_detector = 0, rejected = 0;
};
std::vector<TrackedErrors> TrackFrom(const std::vector<MeasureOptions>& options,
                                     const std::vector<double>& predicted) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  const Image im = r.Render(kStates[1].data(), {}, {}, 1);
  const auto truth = Truth(kStates[1].data());
  std::vector<TrackedErrors> out;
  for (const MeasureOptions& o : options) {
    Measurer meas(Rig().rover, Rig().camera, o);
    const FrameMeasurements f = meas.Measure(im, 0, predicted.data());
    TrackedErrors e;
    double sum2 = 0;
    for (const Measurement* m : OfType(f, MeasurementType::kTagCorner)) {
      const double err = PixelError(*m, truth.at(m->id));
      sum2 += err * err;
      e.worst = std::max(e.worst, err);
      ++e.corners;
    }
    e.by_detector = f.tags_by_detector;
    e.rejected = f.tags_rejected;
    e.rms = std::sqrt(sum2 / std::max(1, e.corners));
    out.push_back(e);
  }
  return out;
}

TEST(Tags, TrackedEdgesFittedFromAnInexactPredictionAndCloserThanTheDetector) {
  // The axles rolled by 0.01 rad and raised by 2 mm from the truth: the tags' corners predicted
  // ~1-2 px off.
  std::vector<double> off = kStates[1];
  off[0] += 0.01;
  off[1] += 0.002;
  off[2] -= 0.01;
  off[3] -= 0.002;
  MeasureOptions by_detector;
  by_detector.tag.fit_edges = false;
  const std::vector<TrackedErrors> e = TrackFrom({MeasureOptions(), by_detector}, off);
  const TrackedErrors &fit = e[0], &det = e[1];
  std::printf(
      "from an inexact prediction: fitted edges RMS %.3f px (max %.3f, %d corners, %d "
      "tags by the detector); detector RMS %.3f px (max %.3f, %d corners)\n",
      fit.rms, fit.worst, fit.corners, fit.by_detector, det.rms, det.worst, det.corners);
  EXPECT_EQ(fit.corners, 16);
  EXPECT_EQ(fit.by_detector, 0) << "every tag fitted without libapriltag";
  EXPECT_LT(fit.rms, 0.06);
  EXPECT_LT(fit.worst, 0.15);
  EXPECT_EQ(det.corners, 16);
  EXPECT_EQ(det.by_detector, 4);
  EXPECT_LT(fit.rms, 0.7 * det.rms) << "the fitted corners are the better ones";
}

TEST(Tags, TrackedTagFarFromItsPredictionIsFoundByTheDetector) {
  // 0.06 rad of roll off: the tags' corners predicted several pixels away, mostly beyond the
  // edge search, yet inside the 10 px gate.
  std::vector<double> off = kStates[1];
  off[0] += 0.06;
  off[2] -= 0.06;
  double nearest = 1e9, farthest = 0;  // how far the prediction puts the tags' corners
  const auto truth = Truth(kStates[1].data());
  for (const auto& [id, m] : Truth(off.data())) {
    if (m.type != MeasurementType::kTagCorner) continue;
    const double d = (m.pixel - truth.at(id).pixel).norm();
    nearest = std::min(nearest, d);
    farthest = std::max(farthest, d);
  }
  ASSERT_GT(nearest, 3.0);
  ASSERT_LT(farthest, MeasureOptions().tag.gate_px);
  const TrackedErrors e = TrackFrom({MeasureOptions()}, off)[0];
  std::printf(
      "far from the prediction (corners %.1f-%.1f px off): RMS %.3f px, %d corners, %d "
      "tags by the detector, %d rejected\n",
      nearest, farthest, e.rms, e.corners, e.by_detector, e.rejected);
  EXPECT_GE(e.by_detector, 3) << "of the 4 tags";
  EXPECT_GE(e.corners, 12);
  EXPECT_LT(e.rms, 0.15) << "wherever they came from, the corners are right";
}

TEST(Tags, TagWhoseCodeIsNotTheRoverFilesIdIsNotReported) {
  // The rover file's front-axle tags swapped: each predicted tag carries the other's code.
  io::RoverSetup swapped = Rig();
  for (auto& link : swapped.rover.links)
    for (auto& t : link.tags) t.id = t.id == 0 ? 1 : t.id == 1 ? 0 : t.id;
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  Measurer meas(swapped.rover, swapped.camera);
  const Image im = r.Render(kStates[1].data(), {}, {}, 1);
  const FrameMeasurements f = meas.Measure(im, 0, kStates[1].data());
  int front = 0, rear = 0;
  for (const Measurement* m : OfType(f, MeasurementType::kTagCorner))
    ++(m->id[0] == '0' || m->id[0] == '1' ? front : rear);
  EXPECT_EQ(front, 0) << "a tag that reads as another id is not this one";
  EXPECT_EQ(rear, 8);
  EXPECT_EQ(f.tags_by_detector, 2) << "the fit refused both; the detector found the wrong ids";
  EXPECT_GE(f.tags_rejected, 2);
}

TEST(Tags, FullFrameDetectionFindsEveryTagWithItsId) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  Measurer meas(Rig().rover, Rig().camera);
  const Image im = r.Render(kStates[1].data(), {}, {}, 1);
  const FrameMeasurements f = meas.Measure(im, 0, nullptr);
  EXPECT_TRUE(f.full_frame_tags);
  const auto truth = Truth(kStates[1].data());
  const auto corners = OfType(f, MeasurementType::kTagCorner);
  EXPECT_EQ(corners.size(), 16u);
  double sum2 = 0;
  for (const Measurement* m : corners) {
    ASSERT_TRUE(truth.count(m->id)) << m->id;
    const double e = PixelError(*m, truth.at(m->id));
    sum2 += e * e;
    EXPECT_LT(e, 1.0) << m->id;
  }
  std::printf("full-frame corners: RMS %.3f px\n", std::sqrt(sum2 / double(corners.size())));
  // Without a prediction nothing is gated: no markers, no flow.
  EXPECT_TRUE(OfType(f, MeasurementType::kColourMarker).empty());
}

// Corner error [px] of every tag corner of a TagRing frame, tracked (from the exact pose) and
// detected in the full frame; ids not found are missing from the maps.
struct RingErrors {
  std::map<std::string, double> tracked, full_frame;
};
RingErrors MeasureRing(const kinematics::RoverModel& ring) {
  const sim::Renderer r(ring, Rig().camera, sim::RenderOptions());
  const Image im = r.Render(nullptr, {}, {}, 7);
  std::map<std::string, Measurement> truth;
  for (const auto& m : ProjectModelPoints(ring, Rig().camera, nullptr)) truth[m.id] = m;
  RingErrors out;
  for (const bool full : {false, true}) {
    Measurer meas(ring, Rig().camera);
    static const double kNoJoints = 0;  // the ring has no joints: any non-null prediction
    const FrameMeasurements f = meas.Measure(im, 0, full ? nullptr : &kNoJoints);
    for (const Measurement* m : OfType(f, MeasurementType::kTagCorner)) {
      EXPECT_TRUE(truth.count(m->id)) << m->id;
      if (truth.count(m->id))
        (full ? out.full_frame : out.tracked)[m->id] = PixelError(*m, truth.at(m->id));
    }
  }
  return out;
}

TEST(Tags, FromZeroToEightyFiveDegreesOffAxisTrackedToATenthOfAPixel) {
  const std::vector<double> angles = {0, 20, 40, 60, 70, 80, 85};
  const RingErrors e = MeasureRing(testing_scenes::TagRing(angles));
  EXPECT_EQ(e.tracked.size(), 4 * angles.size()) << "every corner of every tag tracked";
  double s2 = 0, f2 = 0;
  for (const auto& [id, err] : e.tracked) s2 += err * err;
  for (const auto& [id, err] : e.full_frame) f2 += err * err;
  const double rms = std::sqrt(s2 / double(e.tracked.size()));
  std::printf("0-85 deg: tracked RMS %.3f px (%zu corners), full frame RMS %.3f px (%zu)\n", rms,
              e.tracked.size(),
              std::sqrt(f2 / double(std::max<std::size_t>(1, e.full_frame.size()))),
              e.full_frame.size());
  EXPECT_LT(rms, 0.15);
}

// Every family libapriltag decodes (kinematics/tag_family.h): drawn from its own bit patterns,
// found in the full frame and tracked, its corners where the model puts them.
class TagFamilyRing : public ::testing::TestWithParam<const char*> {};

TEST_P(TagFamilyRing, FromZeroToEightyFiveDegreesOffAxisDetectedAndTracked) {
  const std::vector<double> angles = {0, 20, 40, 60, 70, 80, 85};
  const RingErrors e = MeasureRing(testing_scenes::TagRing(angles, GetParam()));
  EXPECT_EQ(e.tracked.size(), 4 * angles.size()) << "every corner of every tag tracked";
  double s2 = 0, f2 = 0;
  for (const auto& [id, err] : e.tracked) s2 += err * err;
  for (const auto& [id, err] : e.full_frame) f2 += err * err;
  const double rms = std::sqrt(s2 / double(std::max<std::size_t>(1, e.tracked.size())));
  const double rms_full = std::sqrt(f2 / double(std::max<std::size_t>(1, e.full_frame.size())));
  std::printf("%s 0-85 deg: tracked RMS %.3f px (%zu corners), full frame RMS %.3f px (%zu)\n",
              GetParam(), rms, e.tracked.size(), rms_full, e.full_frame.size());
  EXPECT_LT(rms, 0.15);
  // The detector alone, in the whole image: every tag to 60 degrees off axis.
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k)
      EXPECT_TRUE(e.full_frame.count(std::to_string(i) + ":" + std::to_string(k)))
          << GetParam() << " tag " << i << " corner " << k << " not found in the full frame";
  EXPECT_LT(rms_full, 0.5);
}

INSTANTIATE_TEST_SUITE_P(Libapriltag, TagFamilyRing,
                         ::testing::Values("tag36h11", "tag36h10", "tag25h9", "tag16h5",
                                           "tagStandard41h12", "tagStandard52h13", "tagCircle21h7",
                                           "tagCircle49h12", "tagCustom48h12"));

TEST(Tags, TagsOutOfViewFacingAwayOrHiddenAreNotReported) {
  // Tag 0 at 40 deg: in view. Tag 1 at 100 deg: beyond the 190 deg lens. Tag 2 faces away.
  // Tag 3 at 30 deg with a box between it and the camera.
  kinematics::RoverModel ring = testing_scenes::TagRing({40, 100, 60, 30});
  auto& mount = ring.links[0];
  mount.tags[2].link_from_tag.R =
      mount.tags[2].link_from_tag.R * kinematics::RotationAboutAxis(Vec3d::UnitX(), kPi);
  kinematics::Box blocker;
  blocker.link_from_box.t = 0.6 * mount.tags[3].link_from_tag.t;
  blocker.size = Vec3d(0.12, 0.12, 0.12);
  mount.boxes.push_back(blocker);
  ASSERT_EQ(ring.Finalize(), "");
  const RingErrors e = MeasureRing(ring);
  for (const auto* set : {&e.tracked, &e.full_frame}) {
    for (const auto& [id, err] : *set) EXPECT_EQ(id.substr(0, 2), "0:") << id;
    EXPECT_EQ(set->size(), 4u);
  }
}

// Tags so small their cells are ~1.3 px (a quarter of the ring's): libapriltag finds no quad
// at the fisheye's resolution, in the full frame; tracked there, their corners are 0.27 px off.
// In a view upsampled to 3 px cells, and at start-up in the image upsampled 3x, every one is
// found, its corners near the truth.
TEST(Tags, TagsWithOnePixelCellsAreFoundInAnUpsampledView) {
  kinematics::RoverModel ring = testing_scenes::TagRing({0, 30, 50, 65});
  for (auto& t : ring.links[0].tags) t.size *= 0.25;
  for (auto& b : ring.links[0].boxes) b.size.head<2>() *= 0.25;
  ASSERT_EQ(ring.Finalize(), "");
  const sim::Renderer r(ring, Rig().camera, sim::RenderOptions());
  const Image im = r.Render(nullptr, {}, {}, 7);
  std::map<std::string, Measurement> truth;
  for (const auto& m : ProjectModelPoints(ring, Rig().camera, nullptr)) truth[m.id] = m;
  auto corners = [&](const MeasureOptions& o, bool full, double* rms) {
    Measurer meas(ring, Rig().camera, o);
    static const double kNoJoints = 0;
    const FrameMeasurements f = meas.Measure(im, 0, full ? nullptr : &kNoJoints);
    double s2 = 0;
    int n = 0;
    for (const Measurement* m : OfType(f, MeasurementType::kTagCorner)) {
      EXPECT_TRUE(truth.count(m->id)) << m->id;
      if (!truth.count(m->id)) continue;
      s2 += std::pow(PixelError(*m, truth.at(m->id)), 2);
      ++n;
    }
    *rms = std::sqrt(s2 / std::max(1, n));
    return n;
  };
  MeasureOptions native;
  native.tag.view_min_cell_px = 0;
  native.tag.start_upsample = 1;
  double rms_up = 0, rms_native = 0, rms_start = 0, rms_start_native = 0;
  const int up = corners(MeasureOptions(), false, &rms_up);
  const int at_native = corners(native, false, &rms_native);
  const int start = corners(MeasureOptions(), true, &rms_start);
  const int start_native = corners(native, true, &rms_start_native);
  std::printf(
      "1.3 px cells: tracked %d corners (RMS %.3f px) upsampled, %d (RMS %.3f px) at native "
      "resolution; start-up %d (RMS %.3f px) upsampled, %d not\n",
      up, rms_up, at_native, rms_native, start, rms_start, start_native);
  EXPECT_EQ(up, 16);
  EXPECT_LT(rms_up, 0.3);
  EXPECT_EQ(start, 16);
  EXPECT_LT(rms_start, 1.0);
  // At native resolution the edge fit reads the blurred cells' code only with erasures
  // (tag_edges.h), and its corners are twice as far off.
  EXPECT_TRUE(at_native < 16 || rms_up < 0.6 * rms_native)
      << "the scene no longer tests what it should";
  EXPECT_LT(start_native, 16) << "the scene no longer tests what it should";
}

// A linear camera (its file says `response: linear`): read through its own response, its tags'
// corners land on the truth; read with the gamma 2.2 assumed when a file says nothing, every
// edge's half-light step is found too far out and each tag comes out larger (measured: the
// corners 0.26 px out from their tag's centre on average, RMS 0.28 px against the truth; through
// its own response 0.00 px out, RMS 0.02 px).
TEST(Tags, ALinearCamerasCornersAreUnbiasedThroughItsOwnResponse) {
  camera::Camera linear = Rig().camera;
  linear.set_response(camera::ParseResponse("linear"));
  const sim::Renderer r(Rig().rover, linear, sim::RenderOptions());
  const Image im = r.Render(kStates[1].data(), {}, {}, 3);
  const auto truth = Truth(kStates[1].data());
  // Per corner: how far further from its tag's centre than the truth [px].
  auto outward = [&](const camera::Camera& as, double* rms) {
    Measurer meas(Rig().rover, as);
    const FrameMeasurements f = meas.Measure(im, 0, kStates[1].data());
    const auto corners = OfType(f, MeasurementType::kTagCorner);
    EXPECT_EQ(corners.size(), 16u);
    double sum = 0, sum2 = 0;
    for (std::size_t t = 0; t + 4 <= corners.size(); t += 4) {
      Vec2d centre = Vec2d::Zero();
      for (std::size_t a = 0; a < 4; ++a) centre += 0.25 * truth.at(corners[t + a]->id).pixel;
      for (std::size_t a = 0; a < 4; ++a) {
        const Measurement& m = *corners[t + a];
        Vec2d uv;
        EXPECT_TRUE(as.Project(m.obs.bearing, &uv));
        sum += (uv - centre).norm() - (truth.at(m.id).pixel - centre).norm();
        sum2 += std::pow(PixelError(m, truth.at(m.id)), 2);
      }
    }
    *rms = std::sqrt(sum2 / std::max<std::size_t>(1, corners.size()));
    return sum / std::max<std::size_t>(1, corners.size());
  };
  double rms_own = 0, rms_assumed = 0;
  const double own = outward(linear, &rms_own);
  const double assumed = outward(Rig().camera, &rms_assumed);
  std::printf(
      "linear camera: corners %.3f px out (RMS %.3f) through its response, %.3f px out "
      "(RMS %.3f) with gamma 2.2 assumed\n",
      own, rms_own, assumed, rms_assumed);
  EXPECT_LT(std::abs(own), 0.03);
  EXPECT_LT(rms_own, 0.15);
  EXPECT_GT(assumed, 0.15);
}

// The narrow-cell term of a tag's edge noise (tag_noise.h): the cells across each edge from the
// corners, and each edge's own sigma in the corners' covariance.
TEST(TagNoise, AnObliqueTagsNarrowCellsWidenItsEdgesAcrossThem) {
  // 80 px wide, 16 px tall: cells 2 px across the long edges, 10 px across the short ones.
  const std::array<Vec2d, 4> q = {Vec2d(0, 16), Vec2d(80, 16), Vec2d(80, 0), Vec2d(0, 0)};
  const std::array<double, 4> cells = CellsAcrossEdges(q, 8);
  EXPECT_NEAR(cells[0], 2.0, 1e-12);   // corner 0 to 1: the bottom edge, 16 px from the top
  EXPECT_NEAR(cells[1], 10.0, 1e-12);  // the right edge, 80 px from the left
  EXPECT_NEAR(cells[2], 2.0, 1e-12);
  EXPECT_NEAR(cells[3], 10.0, 1e-12);
  EXPECT_NEAR(NarrowCellSigma(1.75, 0.25), 0.25, 1e-12);
  EXPECT_GT(NarrowCellSigma(2.0, 0.25), 10 * NarrowCellSigma(10.0, 0.25));
  // Per-edge sigmas: all equal is the scalar form; a wider edge widens its corners across it.
  Eigen::Matrix<double, 8, 8> a, b, c;
  ASSERT_TRUE(TagCornerCovariance(q, 0.05, -0.6, 0.002, &a));
  ASSERT_TRUE(TagCornerCovariance(q, {0.05, 0.05, 0.05, 0.05}, -0.6, 0.002, &b));
  EXPECT_LT((a - b).norm(), 1e-15);
  ASSERT_TRUE(TagCornerCovariance(q, {0.2, 0.05, 0.05, 0.05}, -0.6, 0.002, &c));
  EXPECT_NEAR(c(1, 1), 0.2 * 0.2 + 0.002 * 0.002, 1e-9);  // corner 0 across edge 0 (y)
  EXPECT_NEAR(c(0, 0), a(0, 0), 1e-12);                   // along it: edge 3's
  EXPECT_NEAR(c(5, 5), a(5, 5), 1e-12);                   // corner 2: edges 1 and 2
}

}  // namespace
}  // namespace optikin::measure
