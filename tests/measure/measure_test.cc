// The image layer on rendered frames with known truth: tags found with the right ids and
// corners where the models put them (tracked in rectified views and full frame), colour markers
// found and half-shadowed ones dropped, correction markers exactly when visible, wheel flow at a
// known spin, and bad images handled.
#include "optikin/measure/measurer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <random>

#include "optikin/core/error.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/rover_io.h"
#include "optikin/sim/renderer.h"
#include "sim/tag_ring.h"

namespace optikin::measure {
namespace {

using kinematics::Rigid3d;

const std::string kRover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";

const io::RoverSetup& Rig() {
  static const io::RoverSetup s = io::ReadRoverSetup(kRover);
  return s;
}

std::map<std::string, Measurement> Truth(const double* q) {
  std::map<std::string, Measurement> out;
  for (const auto& m : ProjectModelPoints(Rig().rover, Rig().camera, q)) out[m.id] = m;
  return out;
}

// Pixel distance between a measured bearing and the truth's.
double PixelError(const Measurement& m, const Measurement& truth) {
  Vec2d uv;
  EXPECT_TRUE(Rig().camera.Project(m.obs.bearing, &uv));
  return (uv - truth.pixel).norm();
}

std::vector<const Measurement*> OfType(const FrameMeasurements& f, MeasurementType t) {
  std::vector<const Measurement*> out;
  for (const auto& m : f.measurements)
    if (m.type == t) out.push_back(&m);
  return out;
}

const std::vector<std::vector<double>> kStates = {
    {0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
    {0.1, 0.02, -0.06, -0.01, 0.25, -0.25, 0.3, 0.6, 0.9, 1.2},
    {-0.15, -0.03, 0.12, 0.03, -0.35, 0.3, 2.0, 2.2, 4.0, 5.0},
};

TEST(Measure, TrackedTagCornersLandOnTheTruth) {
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

TEST(Measure, TrackedTagEdgesFittedFromAnInexactPredictionAndCloserThanTheDetector) {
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

TEST(Measure, TrackedTagFarFromItsPredictionIsFoundByTheDetector) {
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

TEST(Measure, TagWhoseCodeIsNotTheRoverFilesIdIsNotReported) {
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

TEST(Measure, FullFrameDetectionFindsEveryTagWithItsId) {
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

TEST(Measure, TagsFromZeroToEightyFiveDegreesOffAxisTrackedToATenthOfAPixel) {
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

TEST(Measure, TagsOutOfViewFacingAwayOrHiddenAreNotReported) {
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

TEST(Measure, ColourMarkersLandOnTheirCentres) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  Measurer meas(Rig().rover, Rig().camera);
  int n = 0;
  for (std::size_t k = 0; k < kStates.size(); ++k) {
    const Image im = r.Render(kStates[k].data(), {}, {}, k);
    const FrameMeasurements f = meas.Measure(im, 0, kStates[k].data());
    const auto truth = Truth(kStates[k].data());
    for (const Measurement* m : OfType(f, MeasurementType::kColourMarker)) {
      // The renderer's own contract for marker positions (tests/sim/renderer_test.cc).
      EXPECT_LT(PixelError(*m, truth.at(m->id)), 0.5)
          << m->id << " state " << k << " px " << m->pixel.transpose();
      ++n;
    }
  }
  EXPECT_GE(n, 18) << "most of the 8 markers should be seen in each of 3 frames";
}

TEST(Measure, HalfShadowedColourMarkerIsDroppedNotShifted) {
  sim::RenderOptions o;
  o.shadows = false;
  const sim::Renderer r(Rig().rover, Rig().camera, o);
  const auto& q = kStates[0];
  Image im = r.Render(q.data(), {}, {}, 0);
  const auto truth = Truth(q.data());
  const Measurement& a = truth.at("A_left");
  // A shadow edge through the marker's centre: the left half darkened to a third of its light.
  for (int v = int(a.pixel[1]) - 20; v <= int(a.pixel[1]) + 20; ++v)
    for (int u = int(a.pixel[0]) - 20; u <= int(std::lround(a.pixel[0])); ++u) {
      std::uint8_t* p = im.at(u, v);
      for (int c = 0; c < 3; ++c) p[c] = std::uint8_t(p[c] * 0.6);  // ~1/3 in linear light
    }
  Measurer meas(Rig().rover, Rig().camera);
  const FrameMeasurements f = meas.Measure(im, 0, q.data());
  bool seen_a = false, seen_other = false;
  for (const Measurement* m : OfType(f, MeasurementType::kColourMarker)) {
    seen_a = seen_a || m->id == "A_left";
    seen_other = seen_other || m->id == "A_right";
  }
  EXPECT_FALSE(seen_a);
  EXPECT_TRUE(seen_other);
  EXPECT_GE(f.markers_dropped, 1);
}

TEST(Measure, ColourMarkerPartlyBehindATagPlateIsDroppedNotShifted) {
  // A tag plate on the mount, halfway to marker A_left and facing the camera, its edge a third
  // of the marker's radius short of the marker's centre line: about a quarter of the marker is
  // hidden, too little for the area test, enough to pull the centroid by ~1 px.
  io::RoverSetup rig = Rig();
  kinematics::RoverModel& rover = rig.rover;
  const auto& q = kStates[0];
  std::vector<Rigid3d> poses;
  kinematics::ForwardKinematics(rover, q.data(), &poses);
  const int l = rover.LinkIndex("front_axle");
  const kinematics::ColourMarker* a = nullptr;
  for (const auto& mk : rover.links[std::size_t(l)].colour_markers)
    if (mk.name == "A_left") a = &mk;
  ASSERT_NE(a, nullptr);
  const Vec3d c = rover.cam_from_mount * poses[std::size_t(l)] * a->p_in_link;  // camera frame
  const double f = 0.5, size = 0.04, half = 0.625 * size;
  const Vec3d z = -c.normalized();  // the plate faces the camera
  const Vec3d u = z.unitOrthogonal(), v = z.cross(u);
  kinematics::AprilTagMarker plate;
  plate.id = 300;
  plate.size = size;
  Rigid3d cam_from_plate;
  cam_from_plate.R.col(0) = u;
  cam_from_plate.R.col(1) = v;
  cam_from_plate.R.col(2) = z;
  cam_from_plate.t = f * c + (f * a->radius / 3 + half) * u;
  plate.link_from_tag = rover.cam_from_mount.Inverse() * cam_from_plate;  // mount = link 0
  rover.links[0].tags.push_back(plate);

  sim::RenderOptions o;
  o.shadows = false;
  const sim::Renderer r(rover, rig.camera, o);
  const Image im = r.Render(q.data(), {}, {}, 0);
  auto seen = [&](const kinematics::RoverModel& model, const std::string& id) {
    Measurer meas(model, rig.camera);
    const FrameMeasurements fm = meas.Measure(im, 0, q.data());
    for (const Measurement* m : OfType(fm, MeasurementType::kColourMarker))
      if (m->id == id) return PixelError(*m, Truth(q.data()).at(id));
    return -1.0;
  };
  EXPECT_LT(seen(rover, "A_left"), 0) << "reported although a quarter of it is hidden";
  EXPECT_GE(seen(rover, "A_right"), 0);
  // A measurer that does not know of the plate sees the marker, off its centre.
  EXPECT_GT(seen(Rig().rover, "A_left"), 0.3);
}

TEST(Measure, CorrectionMarkerSeenWhenFacingTheCameraAndGivesTheWheelAngle) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  Measurer meas(Rig().rover, Rig().camera);
  // The camera sees each tread best where its normal points back up at the mast: -0.88 rad on
  // the front wheels, +0.88 on the rear. Markers there on fl and rl, underneath on fr and rr.
  const std::vector<double> q = {0, 0, 0, 0, 0, 0, -0.88, -0.88 + kPi, 0.88, 0.88 + kPi};
  const FrameMeasurements f = meas.Measure(r.Render(q.data(), {}, {}, 3), 0, q.data());
  std::map<std::string, const Measurement*> seen;
  for (const Measurement* m : OfType(f, MeasurementType::kCorrectionMarker)) seen[m->link_name] = m;
  ASSERT_TRUE(seen.count("wheel_fl"));
  ASSERT_TRUE(seen.count("wheel_rl"));
  EXPECT_FALSE(seen.count("wheel_fr"));
  EXPECT_FALSE(seen.count("wheel_rr"));
  EXPECT_NEAR(seen["wheel_fl"]->wheel_angle, 2 * kPi - 0.88, 0.02);
  EXPECT_NEAR(seen["wheel_rl"]->wheel_angle, 0.88, 0.02);
  EXPECT_GT(seen["wheel_fl"]->wheel_angle_sigma, 0);
}

// Once a wheel's flow tracks it, its marker is searched for only where its predicted angle can
// put it (a bright patch on the seen arc while the marker is predicted behind the wheel is not
// it); before that (start-up, a wheel lost), everywhere on the seen arc, whatever the
// prediction says; and a prediction off by less than the margin still finds it.
TEST(Measure, CorrectionMarkerIsSearchedWhereItsTrackedWheelCanPutIt) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  // The marker of wheel_fl faces the camera at -0.88 rad (first test above); three frames
  // turning towards it.
  std::vector<std::vector<double>> q(3, std::vector<double>{0, 0, 0, 0, 0, 0, 0, 0, 0, 0});
  std::vector<Image> im;
  for (int k = 0; k < 3; ++k) {
    for (int w = 6; w < 10; ++w) q[std::size_t(k)][std::size_t(w)] = -0.88 + 0.08 * (k - 2);
    im.push_back(r.Render(q[std::size_t(k)].data(), {}, {}, std::uint64_t(40 + k)));
  }
  auto fl_marker = [&](bool tracked, double wheel_error) {
    Measurer meas(Rig().rover, Rig().camera);
    if (tracked) {
      meas.Measure(im[0], 0, q[0].data());
      const FrameMeasurements f1 = meas.Measure(im[1], 1, q[1].data());
      int fl_tracks = 0;
      for (const Measurement* m : OfType(f1, MeasurementType::kFlow))
        fl_tracks += m->link_name == "wheel_fl";
      EXPECT_GE(fl_tracks, 20) << "the wheel should be tracked before the test frame";
    }
    std::vector<double> predicted = q[2];
    predicted[6] += wheel_error;
    const FrameMeasurements f = meas.Measure(im[2], 2, predicted.data());
    for (const Measurement* m : OfType(f, MeasurementType::kCorrectionMarker))
      if (m->link_name == "wheel_fl") return true;
    return false;
  };
  EXPECT_TRUE(fl_marker(true, 0.0));
  EXPECT_TRUE(fl_marker(true, 0.2));   // within the margin
  EXPECT_FALSE(fl_marker(true, kPi));  // predicted behind the wheel: not searched
  EXPECT_TRUE(fl_marker(false, kPi));  // not tracked yet: searched everywhere
  EXPECT_TRUE(fl_marker(false, 0.0));
}

// Over a revolution of the wheels, the marker is reported exactly in the frames where the
// renderer says all of it is in view and it faces the camera within the detector's limit; frames
// within 0.04 of that limit's cosine could go either way and are not counted.
TEST(Measure, CorrectionMarkerReportedExactlyWhenVisible) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  Measurer meas(Rig().rover, Rig().camera);
  const auto& rover = Rig().rover;
  int agree = 0, seen = 0;
  for (int step = 0; step < 24; ++step) {
    std::vector<double> q = {0.05, 0.01, -0.04, 0, 0.1, -0.1, 0, 0, 0, 0};
    for (int w = 0; w < 4; ++w) q[std::size_t(6 + w)] = 2 * kPi * step / 24 + 0.4 * w;
    meas.Reset();
    const FrameMeasurements f =
        meas.Measure(r.Render(q.data(), {}, {}, std::uint64_t(step)), 0, q.data());
    std::vector<Rigid3d> poses;
    kinematics::ForwardKinematics(rover, q.data(), &poses);
    for (const char* name : {"wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"}) {
      const int l = rover.LinkIndex(name);
      const auto& link = rover.links[std::size_t(l)];
      const double rr = link.wheel->radius, dl = 0.5 * link.correction_markers[0].length / rr,
                   hw = 0.5 * link.correction_markers[0].width;
      std::vector<Vec3d> pts = {poses[std::size_t(l)] * Vec3d(0, 0, rr)};
      for (const double da : {-dl, dl})
        for (const double x : {-hw, hw})
          pts.push_back(poses[std::size_t(l)] * Vec3d(x, rr * std::sin(da), rr * std::cos(da)));
      bool all = true;
      for (bool b : r.Visible(q.data(), pts)) all = all && b;
      const Vec3d pc = rover.cam_from_mount * pts[0];
      const Vec3d n = rover.cam_from_mount.R * (poses[std::size_t(l)].R * Vec3d::UnitZ());
      const double cosv = n.dot(-pc) / pc.norm();
      Vec2d uv;
      const bool in_image = Rig().camera.Project(pc, &uv) && Rig().camera.InImage(uv);
      const bool truth = all && in_image && cosv >= kCorrectionMarkerMinCos;
      if (all && std::abs(cosv - kCorrectionMarkerMinCos) < 0.04) continue;  // borderline
      bool reported = false;
      for (const Measurement* m : OfType(f, MeasurementType::kCorrectionMarker))
        reported = reported || m->link_name == name;
      EXPECT_EQ(reported, truth) << name << " step " << step << " cos " << cosv;
      agree += reported == truth;
      seen += truth;
    }
  }
  EXPECT_GE(seen, 20) << "the sweep should show the markers in many frames";
  std::printf("correction markers: %d agreeing decisions, %d visible\n", agree, seen);
}

// Over a revolution of the wheels, the correction markers' bearings are where the model puts
// them: no lag along the way the wheel turns (a thresholded centroid leans towards the brighter
// tread beside the marker, 0.1-0.3 px on dataset3, fixed per marker), and the errors fit their
// reported covariance.
TEST(Measure, CorrectionMarkersAreCentredOnTheirEdges) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  Measurer meas(Rig().rover, Rig().camera);
  double along = 0, along2 = 0, across2 = 0, nees = 0;
  int n = 0;
  for (int step = 0; step < 48; ++step) {
    std::vector<double> q = {0.03, 0.01, -0.02, 0, 0.08, -0.06, 0, 0, 0, 0};
    for (int w = 0; w < 4; ++w) q[std::size_t(6 + w)] = 2 * kPi * step / 48 + 0.4 * w;
    std::vector<double> q_on = q;  // the wheels turned on a little: the way a marker moves
    for (int w = 6; w < 10; ++w) q_on[std::size_t(w)] += 1e-3;
    meas.Reset();
    const FrameMeasurements f =
        meas.Measure(r.Render(q.data(), {}, {}, std::uint64_t(step)), 0, q.data());
    const auto truth = Truth(q.data()), truth_on = Truth(q_on.data());
    for (const Measurement* m : OfType(f, MeasurementType::kCorrectionMarker)) {
      ASSERT_TRUE(truth.count(m->id) && truth_on.count(m->id)) << m->id;
      Vec2d uv;
      ASSERT_TRUE(Rig().camera.Project(m->obs.bearing, &uv));
      const Vec2d e = uv - truth.at(m->id).pixel;
      const Vec2d way = (truth_on.at(m->id).pixel - truth.at(m->id).pixel).normalized();
      along += e.dot(way);
      along2 += e.dot(way) * e.dot(way);
      across2 += std::pow(way[0] * e[1] - way[1] * e[0], 2);
      const Vec2d d = camera::TangentError(m->obs.tangent_basis, truth.at(m->id).obs.bearing);
      nees += d.dot(m->obs.cov_tangent.inverse() * d) / 2;
      ++n;
    }
  }
  ASSERT_GE(n, 40) << "the sweep should show the markers in many frames";
  const double mean = along / n;
  std::printf(
      "correction markers: %d, along the turn mean %.3f px, RMS %.3f px, across RMS %.3f px, "
      "NEES/dof %.2f\n",
      n, mean, std::sqrt(along2 / n), std::sqrt(across2 / n), nees / n);
  EXPECT_LT(std::abs(mean), 0.04);
  EXPECT_LT(std::sqrt(along2 / n), 0.1);
  EXPECT_LT(std::sqrt(across2 / n), 0.1);
  EXPECT_GT(nees / n, 0.25);
  EXPECT_LT(nees / n, 2.5);
}

// Per wheel, the residual spin of each flow track between two frames of wheels spinning by
// `spin` from `q0`, measured with a prediction whose wheel angles are off by `seed_error` in the
// second frame: the change of the material angle (in the wheel frame) of the tread point under
// its previous and current bearing, zero when the track stays on its material point. A frame at
// q0 - spin comes first, so that the wheels have tracks and the measured frame is seeded by the
// prediction (as when driving), not by the start-up search. `paint` changes every image the
// same way (something that does not turn with the wheels).
std::map<std::string, std::vector<double>> FlowResiduals(
    std::vector<double> q0, double spin, double seed_error,
    const std::function<void(Image*)>& paint = {}) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  Measurer meas(Rig().rover, Rig().camera);
  std::vector<double> q1 = q0;
  for (int w = 6; w < 10; ++w) q1[std::size_t(w)] += spin;
  std::vector<double> predicted = q1;
  for (int w = 6; w < 10; ++w) predicted[std::size_t(w)] += seed_error;
  std::vector<double> q_before = q0;
  for (int w = 6; w < 10; ++w) q_before[std::size_t(w)] -= spin;
  Image im_before = r.Render(q_before.data(), {}, {}, 2), im0 = r.Render(q0.data(), {}, {}, 0),
        im1 = r.Render(q1.data(), {}, {}, 1);
  if (paint) {
    paint(&im_before);
    paint(&im0);
    paint(&im1);
  }
  meas.Measure(im_before, 0, q_before.data());
  meas.Measure(im0, 1, q0.data());
  const FrameMeasurements f = meas.Measure(im1, 2, predicted.data());
  std::map<std::string, std::vector<double>> per_wheel;
  const auto& rover = Rig().rover;
  for (const Measurement* m : OfType(f, MeasurementType::kFlow)) {
    EXPECT_GE(rover.JointIndex(m->link_name), 0);
    auto material_angle = [&](const std::vector<double>& q, const Vec3d& b) {
      std::vector<Rigid3d> poses;
      kinematics::ForwardKinematics(rover, q.data(), &poses);
      const Rigid3d link_from_cam = (rover.cam_from_mount * poses[std::size_t(m->link)]).Inverse();
      const Vec3d o = link_from_cam.t, d = link_from_cam.R * b;
      const double a = d[1] * d[1] + d[2] * d[2], bb = o[1] * d[1] + o[2] * d[2];
      const double c = o[1] * o[1] + o[2] * o[2] - 0.11 * 0.11;
      const double t = (-bb - std::sqrt(std::max(0.0, bb * bb - a * c))) / a;
      const Vec3d p = o + t * d;
      return std::atan2(p[1], p[2]);
    };
    const double d = material_angle(q1, m->obs.bearing) - material_angle(q0, m->bearing_prev);
    per_wheel[m->link_name].push_back(std::remainder(d, 2 * kPi));
  }
  return per_wheel;
}

const std::vector<double> kFlowStart = {0, 0, 0, 0, 0.1, -0.1, 1.0, 1.0, 1.0, 1.0};

// Each track stays on its material point of the tread.
void CheckFlow(double spin, double seed_error) {
  auto per_wheel = FlowResiduals(kFlowStart, spin, seed_error);
  EXPECT_EQ(per_wheel.size(), 4u);
  for (auto& [name, v] : per_wheel) {
    EXPECT_GE(v.size(), 30u) << name;
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    // A tracked point stays on its material point: residual spin near zero against 0.12.
    EXPECT_LT(std::abs(v[v.size() / 2]), 1e-3) << name;  // 0.1 mm of tread
    std::printf("%s: %zu tracks, median residual %.5f rad of a %.2f rad spin (seed off by %.2f)\n",
                name.c_str(), v.size(), v[v.size() / 2], spin, seed_error);
  }
}

TEST(Measure, WheelFlowFollowsTheTread) { CheckFlow(0.12, 0.0); }

// At driving speed the tread moves more than half a grouser spacing per frame; the seed from the
// prediction keeps LK off the neighbouring grouser, and LK corrects a seed that is off by 0.03
// rad (3 mm of tread).
TEST(Measure, WheelFlowFollowsTheTreadFromAnInexactSeed) { CheckFlow(0.3, 0.03); }

// A textured patch fixed in the image over each tread (a cable or a shadow that moves with the
// axle, not with the wheel) while the wheels turn by 0.05 rad, under the 8-cell gate: its points
// stand still, nearer to standing still than to the predicted motion, and are not tracked; and
// its corners, far stronger than the tread's, do not set the features' floor (with the floor at
// 1% of the strongest corner the front wheels kept no tracks at all).
TEST(Measure, WheelFlowIgnoresWhatDoesNotTurnWithTheWheel) {
  const auto& rover = Rig().rover;
  std::vector<Rigid3d> poses;
  kinematics::ForwardKinematics(rover, kFlowStart.data(), &poses);
  std::vector<Vec2d> centres;  // per wheel: the tread point that faces the camera most
  for (const char* name : {"wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"}) {
    const int l = rover.LinkIndex(name);
    const double rr = rover.links[std::size_t(l)].wheel->radius;
    double best = -1;
    Vec2d best_uv;
    for (int k = 0; k < 72; ++k) {
      const double phi = 2 * kPi * k / 72;
      const Vec3d p = rover.cam_from_mount *
                      (poses[std::size_t(l)] * Vec3d(0, rr * std::sin(phi), rr * std::cos(phi)));
      const Vec3d n = rover.cam_from_mount.R *
                      (poses[std::size_t(l)].R * Vec3d(0, std::sin(phi), std::cos(phi)));
      Vec2d uv;
      if (n.dot(-p) / p.norm() > best && Rig().camera.Project(p, &uv)) {
        best = n.dot(-p) / p.norm();
        best_uv = uv;
      }
    }
    centres.push_back(best_uv);
  }
  constexpr int kPatch = 20;  // px
  std::vector<std::uint8_t> patch(kPatch * kPatch);
  std::mt19937 rng(7);
  for (std::uint8_t& v : patch) v = std::uint8_t(rng() % 256);
  auto paint = [&](Image* im) {
    for (const Vec2d& c : centres)
      for (int y = 0; y < kPatch; ++y)
        for (int x = 0; x < kPatch; ++x) {
          const int u = int(c[0]) - kPatch / 2 + x, v = int(c[1]) - kPatch / 2 + y;
          if (u < 0 || v < 0 || u >= im->width || v >= im->height) continue;
          for (int ch = 0; ch < 3; ++ch)
            im->rgb[(std::size_t(v) * std::size_t(im->width) + std::size_t(u)) * 3 +
                    std::size_t(ch)] = patch[std::size_t(y * kPatch + x)];
        }
  };
  const double spin = 0.05;
  const auto per_wheel = FlowResiduals(kFlowStart, spin, 0.0, paint);
  EXPECT_EQ(per_wheel.size(), 4u);
  for (const auto& [name, v] : per_wheel) {
    EXPECT_GE(v.size(), 25u) << name;
    int static_tracks = 0;  // residual -spin: the point stood still while the tread turned
    for (const double d : v) static_tracks += std::abs(d) > 0.5 * spin;
    EXPECT_EQ(static_tracks, 0) << name << " of " << v.size() << " tracks";
    std::printf("%s beside a fixed patch: %zu tracks, %d standing still\n", name.c_str(), v.size(),
                static_tracks);
  }
}

TEST(Measure, BadImagesGiveErrorsOrNothing) {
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

TEST(Measure, AMalformedMeasurementsFileNamesTheLine) {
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

TEST(Measure, AWheelThatDoesNotSpinAboutItsAxleIsRefused) {
  kinematics::RoverModel rover = Rig().rover;
  rover.joints[std::size_t(rover.JointIndex("wheel_fl"))].axis = Vec3d::UnitZ();
  try {
    Measurer meas(rover, Rig().camera);
    ADD_FAILURE() << "accepted";
  } catch (const UnsupportedError& e) {
    EXPECT_NE(std::string(e.what()).find("wheel_fl"), std::string::npos) << e.what();
  }
}

TEST(Measure, JsonLinesRoundTrip) {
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
