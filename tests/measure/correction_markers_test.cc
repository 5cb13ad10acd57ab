// Correction markers on rendered frames: seen exactly when visible, with the wheel angle,
// searched where a tracked wheel can put them, and centred on their edges.
#include "optikin/measure/measurer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>

#include "measure/correction_markers.h"
#include "measure/rendered.h"
#include "optikin/core/error.h"
#include "optikin/sim/renderer.h"

namespace optikin::measure {
namespace {

using kinematics::Rigid3d;
using namespace testing_rendered;

TEST(CorrectionMarkers, SeenWhenFacingTheCameraAndGivesTheWheelAngle) {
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

// A marker's sigma widens with what its edges show: when they lie further apart than the
// rover file's marker size says (a file that gives the paint's size wrong, a rim lit on one
// side), the centre is in doubt by as much, and the angle it gives stays within that sigma.
TEST(CorrectionMarkers, EdgesThatDisagreeWithTheMarkersSizeWidenItsSigma) {
  const sim::Renderer r(Rig().rover, Rig().camera, sim::RenderOptions());
  kinematics::RoverModel shorter = Rig().rover;  // the file says 85% of the painted length
  const int link = shorter.LinkIndex("wheel_fl");
  for (kinematics::CorrectionMarker& cm : shorter.links[std::size_t(link)].correction_markers)
    cm.length *= 0.85;
  const int fl = Rig().rover.StateIndex("wheel_fl");
  auto measure = [&](const kinematics::RoverModel& rover, const Image& im, const double* q,
                     double* sigma, double* error) {
    Measurer meas(rover, Rig().camera);
    const FrameMeasurements f = meas.Measure(im, 0, q);
    for (const Measurement* m : OfType(f, MeasurementType::kCorrectionMarker))
      if (m->link_name == "wheel_fl") {
        *sigma = m->wheel_angle_sigma;
        *error = std::remainder(m->wheel_angle - q[fl], 2 * kPi);
        return true;
      }
    return false;
  };
  int both = 0;
  for (int k = 0; k < 5; ++k) {
    std::vector<double> q = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (int w = 6; w < 10; ++w) q[std::size_t(w)] = -0.88 + 0.04 * (k - 2);
    const Image im = r.Render(q.data(), {}, {}, std::uint64_t(60 + k));
    double sigma_right = 0, error_right = 0, sigma_wrong = 0, error_wrong = 0;
    const bool a = measure(Rig().rover, im, q.data(), &sigma_right, &error_right);
    const bool b = measure(shorter, im, q.data(), &sigma_wrong, &error_wrong);
    if (!a || !b) continue;
    ++both;
    EXPECT_LT(std::abs(error_right), 3 * sigma_right) << "frame " << k;
    EXPECT_GT(sigma_wrong, 3 * sigma_right) << "frame " << k;
    EXPECT_LT(std::abs(error_wrong), 3 * sigma_wrong) << "frame " << k;
  }
  EXPECT_GE(both, 3);
}

// Once a wheel's flow tracks it, its marker is searched for only where its predicted angle can
// put it (a bright patch on the seen arc while the marker is predicted behind the wheel is not
// it); before that (start-up, a wheel lost), everywhere on the seen arc, whatever the
// prediction says; and a prediction off by less than the margin still finds it.
TEST(CorrectionMarkers, SearchedWhereItsTrackedWheelCanPutIt) {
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

// A marker across the whole tread, longer than the row levels' usual window: every row it
// covers is all marker, so the bare tread's level comes from a window spanning its length.
TEST(CorrectionMarkers, AStripeAcrossTheWholeTreadIsFound) {
  kinematics::RoverModel striped = Rig().rover;
  for (auto& l : striped.links)
    for (auto& cm : l.correction_markers) {
      cm.width = l.wheel->width;
      cm.length = 0.05;
    }
  const sim::Renderer r(striped, Rig().camera, sim::RenderOptions());
  Measurer meas(striped, Rig().camera);
  const std::vector<double> q = {0, 0, 0, 0, 0, 0, -0.88, -0.88 + kPi, 0.88, 0.88 + kPi};
  const FrameMeasurements f = meas.Measure(r.Render(q.data(), {}, {}, 5), 0, q.data());
  std::map<std::string, const Measurement*> seen;
  for (const Measurement* m : OfType(f, MeasurementType::kCorrectionMarker)) seen[m->link_name] = m;
  ASSERT_TRUE(seen.count("wheel_fl"));
  ASSERT_TRUE(seen.count("wheel_rl"));
  EXPECT_NEAR(seen["wheel_fl"]->wheel_angle, 2 * kPi - 0.88, 0.004);
  EXPECT_NEAR(seen["wheel_rl"]->wheel_angle, 0.88, 0.004);
}

// A tracked wheel whose marker has not been found yet has an angle anywhere in a turn (the
// estimator's start): its marker is searched everywhere on the arc. So is one whose marker was
// predicted on the arc frame after frame and never found there (the prediction may be a turn's
// fraction off). Frames without the marker are rendered from the rover without it (the same
// tread otherwise, so the flow tracks on).
TEST(CorrectionMarkers, AWheelWhoseMarkerWasNotFoundIsSearchedEverywhere) {
  kinematics::RoverModel bare = Rig().rover;
  for (auto& l : bare.links) l.correction_markers.clear();
  const sim::Renderer with(Rig().rover, Rig().camera, sim::RenderOptions());
  const sim::Renderer without(bare, Rig().camera, sim::RenderOptions());
  const int frames = CorrectionMarkerFinder::kUnmetFramesBeforeSearchingAll + 2;
  std::vector<std::vector<double>> q(std::size_t(frames), std::vector<double>(10, 0.0));
  for (int k = 0; k < frames; ++k)
    for (int w = 6; w < 10; ++w)
      q[std::size_t(k)][std::size_t(w)] = -0.88 + 0.03 * (k - frames + 1);
  const auto fl_found = [](const FrameMeasurements& f) {
    for (const Measurement* m : OfType(f, MeasurementType::kCorrectionMarker))
      if (m->link_name == "wheel_fl") return true;
    return false;
  };
  const auto off = [&](int k) {
    std::vector<double> p = q[std::size_t(k)];
    p[6] += kPi;
    return p;
  };
  {
    // Never found: tracked, predicted half a turn off, and found.
    Measurer meas(Rig().rover, Rig().camera);
    for (int k = 0; k + 1 < frames; ++k)
      meas.Measure(without.Render(q[std::size_t(k)].data(), {}, {}, std::uint64_t(k)), k,
                   off(k).data());
    const int last = frames - 1;
    EXPECT_TRUE(fl_found(meas.Measure(with.Render(q[std::size_t(last)].data(), {}, {}, 99), last,
                                      off(last).data())));
  }
  {
    // Found once, then predicted on the arc and not seen for the frames the rule counts: the
    // next frame predicted half a turn off still finds it.
    Measurer meas(Rig().rover, Rig().camera);
    ASSERT_TRUE(fl_found(meas.Measure(with.Render(q[0].data(), {}, {}, 0), 0, q[0].data())));
    for (int k = 1; k + 1 < frames; ++k)
      EXPECT_FALSE(
          fl_found(meas.Measure(without.Render(q[std::size_t(k)].data(), {}, {}, std::uint64_t(k)),
                                k, q[std::size_t(k)].data())));
    const int last = frames - 1;
    EXPECT_TRUE(fl_found(meas.Measure(with.Render(q[std::size_t(last)].data(), {}, {}, 99), last,
                                      off(last).data())));
  }
}

// Over a revolution of the wheels, the marker is reported exactly in the frames where the
// renderer says all of it is in view and it faces the camera within the detector's limit; frames
// within 0.04 of that limit's cosine could go either way and are not counted.
TEST(CorrectionMarkers, ReportedExactlyWhenVisible) {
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
TEST(CorrectionMarkers, CentredOnTheirEdges) {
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

// A marker drawn on a grid with known sub-cell edges (each cell its covered fraction, as a
// sensor's pixel area averages): its centre from the four edges to a fiftieth of a cell, and
// no centre when an edge runs off the seen cells.
TEST(CorrectionMarkers, TheCentreOfADrawnMarkerFromItsEdges) {
  for (const auto& [top, bottom, left, right] :
       std::vector<std::array<double, 4>>{{20.3, 32.7, 10.2, 25.9}, {15.0, 29.5, 8.75, 30.1}}) {
    Unrolled u;
    u.lin = cv::Mat(60, 40, CV_32F);
    u.seen = cv::Mat(60, 40, CV_8U, cv::Scalar(255));
    // Cell (i, j) covers [i - 0.5, i + 0.5] x [j - 0.5, j + 0.5].
    auto cover = [](double a, double b, int i) {
      return std::clamp(std::min(b, i + 0.5) - std::max(a, i - 0.5), 0.0, 1.0);
    };
    for (int i = 0; i < 60; ++i)
      for (int j = 0; j < 40; ++j)
        u.lin.at<float>(i, j) = float(0.1 + 0.6 * cover(top, bottom, i) * cover(left, right, j));
    const cv::Rect comp(int(std::lround(left)), int(std::lround(top)),
                        int(std::lround(right) - std::lround(left)),
                        int(std::lround(bottom) - std::lround(top)));
    double row = -1, col = -1;
    ASSERT_TRUE(CorrectionMarkerFinder::MarkerCentre(u, comp, &row, &col));
    EXPECT_NEAR(row, 0.5 * (top + bottom), 0.02);
    EXPECT_NEAR(col, 0.5 * (left + right), 0.02);
    // The cells beyond its right edge not seen: no centre, and row and col untouched.
    u.seen.colRange(int(right) + 1, 40).setTo(0);
    row = col = -1;
    EXPECT_FALSE(CorrectionMarkerFinder::MarkerCentre(u, comp, &row, &col));
    EXPECT_EQ(row, -1);
    EXPECT_EQ(col, -1);
  }
}

// Stripes across the whole tread on a drawn tread grid, each row one level (`profile`, blurred
// over a cell): a faint painted stripe (1.5x a light tread, under a ramp of light) is found
// where it lies; what mimics one at such contrasts is not: grousers as long as the marker,
// the lit tread between two shadowed grousers, and a ramp of light for an edge (worlds 19, 4
// and 20 of the randomised worlds, where each gave a wheel angle up to 2.2 rad off).
TEST(CorrectionMarkers, AFaintStripeIsFoundAndWhatMimicsOneIsNot) {
  auto tread = [](const std::function<double(double)>& level) {
    Unrolled u;
    u.lin = cv::Mat(120, 30, CV_32F);
    u.seen = cv::Mat(120, 30, CV_8U, cv::Scalar(255));
    for (int i = 0; i < 120; ++i) {
      double v = 0;  // the level averaged over the cell and a cell of blur either side
      for (int k = -10; k <= 10; ++k) v += level(i + 0.1 * k) / 21;
      u.lin.row(i).setTo(cv::Scalar(v));
    }
    return u;
  };
  auto box = [](double x, double a, double b) { return x >= a && x < b ? 1.0 : 0.0; };
  const MeasureOptions defaults;
  const CorrectionMarkerOptions& opt = defaults.correction_marker;
  cv::Rect comp;
  // Paint: 1.5x the tread on rows [40.3, 66.3), the light falling by a third along the grid.
  const Unrolled paint =
      tread([&](double x) { return (0.4 - 0.0011 * x) * (1 + 0.5 * box(x, 40.3, 66.3)); });
  ASSERT_TRUE(CorrectionMarkerFinder::FindStripe(paint, 26, opt, &comp));
  EXPECT_NEAR(comp.y, 40, 2);
  EXPECT_NEAR(comp.y + comp.height, 66, 2);
  // Grousers 24 rows long every 40 rows, peaked (lit on one face): no stripe of 24 rows.
  const Unrolled grousers = tread([&](double x) {
    const double g = std::fmod(x, 40.0);
    return 0.3 * (1 + (g < 24 ? 0.7 * std::sin(kPi * g / 24) : 0.0));
  });
  EXPECT_FALSE(CorrectionMarkerFinder::FindStripe(grousers, 24, opt, &comp));
  // Narrow grousers, the tread after each in shadow for 10 rows: the lit tread between them
  // rises and falls as a 20-row stripe would, but sinks to the shadow's level in between.
  const Unrolled shadows = tread([&](double x) {
    const double g = std::fmod(x, 30.0);
    return g < 3 ? 0.55 : g < 13 ? 0.3 : 0.4;
  });
  EXPECT_FALSE(CorrectionMarkerFinder::FindStripe(shadows, 24, opt, &comp));
  // A stripe's rise, then the light falling off over 7 rows: no fall, no stripe.
  const Unrolled ramp = tread([&](double x) {
    return x < 40 ? 0.3 : x < 58 ? 0.45 : std::max(0.3, 0.45 - 0.15 * (x - 58) / 7);
  });
  EXPECT_FALSE(CorrectionMarkerFinder::FindStripe(ramp, 24, opt, &comp));
  // The same paint at 2.5x: found as before, whatever the plateau's shape.
  const Unrolled bright = tread([&](double x) { return 0.2 * (1 + 1.5 * box(x, 40.3, 66.3)); });
  EXPECT_TRUE(CorrectionMarkerFinder::FindStripe(bright, 26, opt, &comp));
}

}  // namespace
}  // namespace optikin::measure
