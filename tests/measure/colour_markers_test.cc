// Colour markers on rendered frames: centred where the models put them, and dropped (not
// shifted) when half shadowed or partly behind a tag plate.
#include "optikin/measure/measurer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>

#include "measure/rendered.h"
#include "optikin/core/error.h"
#include "optikin/sim/renderer.h"

namespace optikin::measure {
namespace {

using kinematics::Rigid3d;
using namespace testing_rendered;

TEST(ColourMarkers, LandOnTheirCentres) {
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

TEST(ColourMarkers, HalfShadowedMarkerIsDroppedNotShifted) {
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

TEST(ColourMarkers, MarkerPartlyBehindATagPlateIsDroppedNotShifted) {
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

}  // namespace
}  // namespace optikin::measure
