// The renderer against the models it renders: markers land where forward kinematics and the
// camera model put them, AprilTags rendered from 0 to 85 degrees off axis are found by
// libapriltag, and the same seed renders the same image.
#include "optikin/sim/renderer.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "optikin/io/rover_io.h"
#include "optikin/sim/synth.h"
#include "sim/tag_ring.h"

namespace optikin::sim {
namespace {

using kinematics::Rigid3d;

const std::string kRover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";

std::vector<std::uint8_t> Gray(const Image& im) {
  std::vector<std::uint8_t> g(std::size_t(im.width) * im.height);
  for (std::size_t i = 0; i < g.size(); ++i)
    g[i] = std::uint8_t((im.rgb[3 * i] * 299 + im.rgb[3 * i + 1] * 587 + im.rgb[3 * i + 2] * 114) /
                        1000);
  return g;
}

struct Detection {
  int id;
  std::array<Vec2d, 4> corners;  // OpenCV pixel convention
};

// Full-frame libapriltag detection; corners converted from its +0.5 px convention.
std::vector<Detection> DetectTags(const Image& im) {
  std::vector<std::uint8_t> g = Gray(im);
  image_u8_t img{im.width, im.height, im.width, g.data()};
  apriltag_family_t* fam = tag36h11_create();
  apriltag_detector_t* det = apriltag_detector_create();
  apriltag_detector_add_family(det, fam);
  det->quad_decimate = 1.0;
  det->nthreads = 1;
  zarray_t* found = apriltag_detector_detect(det, &img);
  std::vector<Detection> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d;
    zarray_get(found, i, &d);
    Detection r;
    r.id = d->id;
    for (int c = 0; c < 4; ++c)
      r.corners[std::size_t(c)] = Vec2d(d->p[c][0] - 0.5, d->p[c][1] - 0.5);
    out.push_back(r);
  }
  apriltag_detections_destroy(found);
  apriltag_detector_destroy(det);
  tag36h11_destroy(fam);
  return out;
}

RenderOptions Clean() {
  RenderOptions o;
  o.noise_sigma = 0;
  o.shadows = false;
  return o;
}

TEST(Renderer, ColourMarkersLandWhereTheModelsProjectThem) {
  const io::RoverSetup s = io::ReadRoverSetup(kRover);
  const Renderer r(s.rover, s.camera, Clean());
  const std::vector<double> q = {0.1, 0.02, -0.06, -0.01, 0.25, -0.25, 0.3, 0.6, 0.9, 1.2};
  const Image im = r.Render(q.data(), {}, {}, 0);
  std::vector<Rigid3d> poses;
  kinematics::ForwardKinematics(s.rover, q.data(), &poses);
  int checked = 0;
  for (std::size_t l = 0; l < s.rover.links.size(); ++l) {
    for (const auto& m : s.rover.links[l].colour_markers) {
      const Vec3d p_in_cam = s.rover.cam_from_mount * (poses[l] * m.p_in_link);
      Vec2d uv;
      ASSERT_TRUE(s.camera.Project(p_in_cam, &uv)) << m.name;
      // Centroid of the pixels of the marker's colour near the prediction, weighted by how
      // close each pixel's colour is to the marker's.
      // The colour as rendered: the sensor applies gamma 1/2.2 to linear radiance.
      const Vec3d want(std::pow(m.rgb[0], 1 / 2.2), std::pow(m.rgb[1], 1 / 2.2),
                       std::pow(m.rgb[2], 1 / 2.2));
      double sw = 0;
      Vec2d c = Vec2d::Zero();
      for (int v = int(uv[1]) - 15; v <= int(uv[1]) + 15; ++v) {
        for (int u = int(uv[0]) - 15; u <= int(uv[0]) + 15; ++u) {
          const std::uint8_t* px = im.at(u, v);
          const Vec3d col(px[0], px[1], px[2]);
          const Vec3d dir = col.normalized();
          const double match = dir.dot(want.normalized());
          if (match < 0.97 || col.norm() < 40) continue;  // not this marker's hue
          const double wgt = match;
          sw += wgt;
          c += wgt * Vec2d(u, v);
        }
      }
      if (sw < 5) continue;  // hidden in this pose (behind a box or a wheel)
      c /= sw;
      EXPECT_LT((c - uv).norm(), 0.5)
          << m.name << " rendered at " << c.transpose() << ", projected at " << uv.transpose();
      ++checked;
    }
  }
  EXPECT_GE(checked, 6) << "too few markers visible to test";
}

TEST(Renderer, CylindersAndSpheresAreDrawnAndHideWhatIsBehindThem) {
  io::RoverSetup s = io::ReadRoverSetup(kRover);
  kinematics::Sphere ball;
  ball.p_in_link = Vec3d(-0.05, 0.55, -0.30);
  ball.radius = 0.03;
  ball.rgb = {0.9, 0.1, 0.1};
  kinematics::Cylinder post;  // lying along the mount's x
  post.link_from_cylinder.t = Vec3d(0.12, 0.55, -0.30);
  post.link_from_cylinder.R = kinematics::RotationAboutAxis(Vec3d::UnitY(), kPi / 2);
  post.radius = 0.02;
  post.length = 0.12;
  post.rgb = {0.1, 0.2, 0.9};
  s.rover.links[0].spheres.push_back(ball);
  s.rover.links[0].cylinders.push_back(post);
  const Renderer r(s.rover, s.camera, Clean());
  const std::vector<double> q(std::size_t(s.rover.num_states()), 0.0);
  const Image im = r.Render(q.data(), {}, {}, 0);
  auto pixel_at = [&](const Vec3d& p_in_mount) {
    Vec2d uv;
    EXPECT_TRUE(s.camera.Project(s.rover.cam_from_mount * p_in_mount, &uv));
    const std::uint8_t* px = im.at(int(std::lround(uv[0])), int(std::lround(uv[1])));
    return Vec3d(px[0], px[1], px[2]);
  };
  const Vec3d red = pixel_at(ball.p_in_link);
  EXPECT_GT(red[0], 2 * red[1]) << red.transpose();
  EXPECT_GT(red[0], 2 * red[2]) << red.transpose();
  for (const double x : {0.08, 0.12, 0.16}) {  // along the cylinder's length
    const Vec3d blue = pixel_at(Vec3d(x, 0.55, -0.30));
    EXPECT_GT(blue[2], 2 * blue[0]) << x << ": " << blue.transpose();
  }
  const Vec3d ground = pixel_at(Vec3d(0.12, 0.55 + 0.05, -0.36));  // beside the cylinder
  EXPECT_LT(std::abs(ground[2] - ground[0]), 30) << ground.transpose();
  // The ground behind the sphere is hidden from the camera; beside it, seen.
  const Vec3d behind = ball.p_in_link * (0.36 / 0.30), beside = behind + Vec3d(-0.1, 0, 0);
  const std::vector<bool> seen = r.Visible(q.data(), {behind, beside});
  EXPECT_FALSE(seen[0]);
  EXPECT_TRUE(seen[1]);
}

TEST(Renderer, TagCornersLandWhereTheModelsProjectThem) {
  const io::RoverSetup s = io::ReadRoverSetup(kRover);
  const Renderer r(s.rover, s.camera, Clean());
  const std::vector<double> q(10, 0.0);
  const Image im = r.Render(q.data(), {}, {}, 0);
  const auto dets = DetectTags(im);
  std::vector<Rigid3d> poses;
  kinematics::ForwardKinematics(s.rover, q.data(), &poses);
  std::map<int, std::array<Vec2d, 4>> predicted;
  for (std::size_t l = 0; l < s.rover.links.size(); ++l) {
    for (const auto& t : s.rover.links[l].tags) {
      // libapriltag's corner order for an upright tag: (-1, -1), (1, -1), (1, 1), (-1, 1) in its
      // image coordinates, i.e. bottom-left, bottom-right, top-right, top-left of the printed tag.
      const double hs = 0.5 * t.size;
      const std::array<Vec3d, 4> corners = {Vec3d(-hs, -hs, 0), Vec3d(hs, -hs, 0), Vec3d(hs, hs, 0),
                                            Vec3d(-hs, hs, 0)};
      for (int c = 0; c < 4; ++c) {
        Vec2d uv;
        ASSERT_TRUE(s.camera.Project(
            Vec3d(s.rover.cam_from_mount * (poses[l] * (t.link_from_tag * corners[c]))), &uv));
        predicted[t.id][std::size_t(c)] = uv;
      }
    }
  }
  ASSERT_EQ(dets.size(), 4u);
  for (const auto& d : dets) {
    ASSERT_TRUE(predicted.count(d.id)) << d.id;
    // The tag centre (mean of the corners): measured 0.33-0.38 px outward from the image centre,
    // the detector fitting straight lines to edges the lens curves (docs/renderer.md).
    Vec2d dc = Vec2d::Zero(), pc = Vec2d::Zero();
    for (int c = 0; c < 4; ++c) {
      dc += 0.25 * d.corners[std::size_t(c)];
      pc += 0.25 * predicted[d.id][std::size_t(c)];
    }
    EXPECT_LT((dc - pc).norm(), 0.5) << "tag " << d.id << " centre";
    // Each corner: libapriltag on a gamma-encoded image pulls the corners of the black square
    // ~0.5 px inwards (edge pixels mix black and white linearly, then gamma brightens them), so
    // corners are held to 1 px; the detector may start the list anywhere.
    for (const Vec2d& c : d.corners) {
      double best = 1e9;
      for (const Vec2d& p : predicted[d.id]) best = std::min(best, (c - p).norm());
      EXPECT_LT(best, 1.0) << "tag " << d.id;
    }
  }
}

TEST(Renderer, TagsFromZeroToEightyFiveDegreesOffAxisAreDetected) {
  const io::RoverSetup s = io::ReadRoverSetup(kRover);
  const std::vector<double> angles = {0, 20, 40, 60, 70, 80, 85};
  const kinematics::RoverModel ring = testing_scenes::TagRing(angles);
  RenderOptions o;  // default realism: noise, shadows, supersampling
  const Renderer r(ring, s.camera, o);
  const Image im = r.Render(nullptr, {}, {}, 3);
  std::set<int> ids;
  for (const auto& d : DetectTags(im)) ids.insert(d.id);
  for (std::size_t i = 0; i < angles.size(); ++i)
    EXPECT_TRUE(ids.count(int(i))) << "tag at " << angles[i] << " deg off axis not detected";
}

// Half-size images (a quarter of the pixels) where a test compares whole images: the same code,
// a quarter of the time.
io::RoverSetup HalfSize() {
  io::RoverSetup s = io::ReadRoverSetup(kRover);
  s.camera = ScaleCamera(s.camera, s.camera.width() / 2, s.camera.height() / 2);
  return s;
}

TEST(Renderer, SameSeedSameImage) {
  const io::RoverSetup s = HalfSize();
  RenderOptions o;
  o.seed = 42;
  const std::vector<double> q = {0.05, 0, 0, 0, 0.1, -0.1, 1, 2, 3, 4};
  const Image a = Renderer(s.rover, s.camera, o).Render(q.data(), {0.3, 0.1, 0.2}, {}, 7);
  const Image b = Renderer(s.rover, s.camera, o).Render(q.data(), {0.3, 0.1, 0.2}, {}, 7);
  EXPECT_EQ(a.rgb, b.rgb);
  const Image c = Renderer(s.rover, s.camera, o).Render(q.data(), {0.3, 0.1, 0.2}, {}, 8);
  EXPECT_NE(a.rgb, c.rgb) << "sensor noise must differ from frame to frame";
  o.seed = 43;
  const Image d = Renderer(s.rover, s.camera, o).Render(q.data(), {0.3, 0.1, 0.2}, {}, 7);
  EXPECT_NE(a.rgb, d.rgb);
}

TEST(Renderer, ShadowsDarkenWhatTheSunCannotSee) {
  const io::RoverSetup s = HalfSize();
  RenderOptions lit = Clean(), shadowed = Clean();
  shadowed.shadows = true;
  const std::vector<double> q(10, 0.0);
  const Image a = Renderer(s.rover, s.camera, lit).Render(q.data(), {}, {}, 0);
  const Image b = Renderer(s.rover, s.camera, shadowed).Render(q.data(), {}, {}, 0);
  long darker = 0, brighter = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    darker += b.rgb[i] + 10 < a.rgb[i];
    brighter += b.rgb[i] > a.rgb[i] + 10;
  }
  EXPECT_GT(darker, 5000) << "the rover casts no shadow";  // 24 684 measured
  EXPECT_EQ(brighter, 0);
}

TEST(Renderer, MotionBlurAveragesSubFramesAndExposureScales) {
  const io::RoverSetup s = HalfSize();
  const Renderer r(s.rover, s.camera, Clean());
  std::vector<double> q0(10, 0.0), q1(10, 0.0);
  q1[6] = q1[7] = q1[8] = q1[9] = 0.4;  // the wheels turn during the exposure
  const Image sharp = r.Render(q0.data(), {}, {}, 0);
  const Image one = r.RenderBlurred({q0}, {GroundPose{}}, {}, 0);
  int max_diff = 0;  // the blur path accumulates in float: at most one step of rounding apart
  for (std::size_t i = 0; i < sharp.rgb.size(); ++i)
    max_diff = std::max(max_diff, std::abs(int(sharp.rgb[i]) - int(one.rgb[i])));
  EXPECT_LE(max_diff, 1) << "one sub-frame is no blur";
  const Image blurred = r.RenderBlurred({q0, q1}, {GroundPose{}, GroundPose{0, 0.05, 0}}, {}, 0);
  long changed = 0;
  for (std::size_t i = 0; i < sharp.rgb.size(); ++i) changed += sharp.rgb[i] != blurred.rgb[i];
  EXPECT_GT(changed, 50000) << "the moving ground and wheels must smear";  // 35% measured
  EXPECT_THROW(r.RenderBlurred({q0, q1}, {GroundPose{}}, {}, 0), std::invalid_argument);
  // A brighter exposure brightens every lit pixel (no noise: exactly monotonic).
  FrameLighting bright;
  bright.exposure = 1.3;
  const Image b = r.Render(q0.data(), {}, bright, 0);
  long darker = 0, brighter = 0;
  for (std::size_t i = 0; i < sharp.rgb.size(); ++i) {
    darker += b.rgb[i] < sharp.rgb[i];
    brighter += b.rgb[i] > sharp.rgb[i];
  }
  EXPECT_EQ(darker, 0);
  EXPECT_GT(brighter, 400000);  // of 983 040 values; 614 316 measured
}

TEST(Renderer, OutsideTheLensCircleIsBlack) {
  const io::RoverSetup s = io::ReadRoverSetup(kRover);
  const Renderer r(s.rover, s.camera, RenderOptions());
  const std::vector<double> q(10, 0.0);
  const Image im = r.Render(q.data(), {}, {}, 0);
  const std::uint8_t* corner = im.at(0, 0);
  EXPECT_EQ(corner[0] + corner[1] + corner[2], 0);
}

// The renderer encodes the light through the camera's response: with no sensor noise, every
// pixel of a linear camera's frame is what the gamma 2.2 camera's code means in light (to the
// codes' rounding), and an sRGB camera's likewise through its own curve.
TEST(Renderer, DrawsThroughTheCamerasResponse) {
  const io::RoverSetup s = HalfSize();
  RenderOptions o;
  o.noise_sigma = 0;
  const std::vector<double> q = {0.05, 0, 0, 0, 0.1, -0.1, 1, 2, 3, 4};
  const Image gamma = Renderer(s.rover, s.camera, o).Render(q.data(), {}, {}, 1);
  for (const char* name : {"linear", "srgb"}) {
    camera::Camera cam = s.camera;
    cam.set_response(camera::ParseResponse(name));
    const Image im = Renderer(s.rover, cam, o).Render(q.data(), {}, {}, 1);
    ASSERT_EQ(im.rgb.size(), gamma.rgb.size());
    const camera::Response g22;
    int compared = 0, off = 0;
    for (std::size_t i = 0; i < im.rgb.size(); i += 97) {
      if (gamma.rgb[i] < 20) continue;  // the dark end, where a code spans many of the other's
      const double light = g22.ToLinear(gamma.rgb[i] / 255.0);
      const double expected = 255 * cam.response().FromLinear(light);
      // Half a code of each camera's rounding, carried through the curves.
      const double tol =
          0.5 + 0.5 *
                    std::abs(cam.response().FromLinear(g22.ToLinear((gamma.rgb[i] + 1) / 255.0)) -
                             cam.response().FromLinear(light)) *
                    255;
      off += std::abs(im.rgb[i] - expected) > tol + 0.5;
      ++compared;
    }
    EXPECT_GT(compared, 1000) << name;
    EXPECT_EQ(off, 0) << name;
  }
}

}  // namespace
}  // namespace optikin::sim
