// `optikin demo`: the README's main job. Until the estimator and the replay exist it exercises
// what optikin has end to end: it loads the default rover camera, round-trips every valid pixel
// through the model, maps pixel noise onto the sphere across the field of view, and converts the
// file to every writable format and back.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include <Eigen/Eigenvalues>

#include <chrono>
#include "commands.h"
#include "optikin/camera/sphere.h"
#include "optikin/core/error.h"
#include "optikin/core/types.h"
#include "optikin/io/camera_io.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/sim/renderer.h"
#include "optikin/sim/trajectory.h"

namespace optikin::tools {
namespace {

struct DemoArgs {
  std::string camera = std::string(OPTIKIN_SOURCE_DIR) + "/calib/fisheye_190.yaml";
  std::string rover = std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml";
  std::string out = "out/demo";
};

// Largest |project(unproject(uv)) - uv| over every `step`-th valid pixel.
double RoundTripError(const camera::Camera& cam, int step, long long* n_valid) {
  double worst = 0;
  *n_valid = 0;
  for (int v = 0; v < cam.height(); v += step) {
    for (int u = 0; u < cam.width(); u += step) {
      const Vec2d uv(u, v);
      Vec3d b;
      if (!cam.Unproject(uv, &b)) continue;
      Vec2d back;
      if (!cam.Project(b, &back)) {
        worst = INFINITY;
        continue;
      }
      ++*n_valid;
      worst = std::max(worst, (back - uv).norm());
    }
  }
  return worst;
}

// Largest pixel difference between two cameras' projections of the same bearings.
double ProjectionDifference(const camera::Camera& a, const camera::Camera& b) {
  double worst = 0;
  for (int v = 0; v < a.height(); v += 16) {
    for (int u = 0; u < a.width(); u += 16) {
      Vec3d ray;
      if (!a.Unproject(Vec2d(u, v), &ray)) continue;
      Vec2d pa, pb;
      if (!a.Project(ray, &pa) || !b.Project(ray, &pb)) return INFINITY;
      worst = std::max(worst, (pa - pb).norm());
    }
  }
  return worst;
}

void RunDemo(const DemoArgs& a) {
  const camera::Camera cam = io::ReadCamera(a.camera);
  const camera::FieldOfView fov = camera::ComputeFieldOfView(cam);
  std::printf(
      "optikin demo: camera model end to end (the replay demo arrives with the estimator)\n\n");
  std::printf("camera      %s\n", a.camera.c_str());
  std::printf("model       %s, %d x %d px, field of view %.1f deg (%.1f deg off axis)\n",
              cam.model_name().c_str(), cam.width(), cam.height(), 2 * RadToDeg(fov.max_angle_rad),
              RadToDeg(fov.max_angle_rad));
  long long n = 0;
  const double rt = RoundTripError(cam, 2, &n);
  std::printf(
      "round trip %lld valid pixels (every 2nd), max |project(unproject(uv)) - uv| = %.2e px\n\n",
      n, rt);

  std::printf("0.5 px pixel noise on the sphere, along the centre row:\n");
  std::printf("  %10s  %12s  %12s\n", "off axis", "sigma_1", "sigma_2");
  const Mat2d cov_px = 0.25 * Mat2d::Identity();
  for (double deg : {0.0, 30.0, 60.0, 80.0, 90.0, 95.0}) {
    const double t = DegToRad(deg);
    const Vec3d ray(std::sin(t), 0, std::cos(t));
    Vec2d uv;
    camera::BearingMeasurement m;
    if (!cam.Project(ray, &uv) || !camera::PixelToBearing(cam, uv, cov_px, &m)) {
      std::printf("  %8.0f deg  (outside the model's domain)\n", deg);
      continue;
    }
    const Eigen::SelfAdjointEigenSolver<Mat2d> es(m.cov_tangent);
    std::printf("  %8.0f deg  %9.3f mrad  %9.3f mrad\n", deg, 1e3 * std::sqrt(es.eigenvalues()[1]),
                1e3 * std::sqrt(es.eigenvalues()[0]));
  }

  std::filesystem::create_directories(a.out);
  std::printf("\nconversions (written to %s, read back, max projection difference):\n",
              a.out.c_str());
  for (io::CameraFormat f :
       {io::CameraFormat::kOpenCv, io::CameraFormat::kKalibr, io::CameraFormat::kRos}) {
    const std::string path = a.out + "/camera." + io::CameraFormatName(f) + ".yaml";
    try {
      io::WriteCamera(cam, path, f);
      const camera::Camera back = io::ReadCamera(path);
      std::printf("  %-8s %-40s %.2e px\n", io::CameraFormatName(f), path.c_str(),
                  ProjectionDifference(cam, back));
    } catch (const UnsupportedError& e) {
      std::printf("  %-8s (%s)\n", io::CameraFormatName(f), e.what());
    }
  }

  // The rover through that camera: one rendered frame, and where its markers project.
  const io::RoverSetup setup = io::ReadRoverSetup(a.rover);
  const sim::Trajectory traj(setup.rover, sim::PresetOptions("short", 1));
  const std::vector<double> q = traj.StateAt(4.0);
  const auto t0 = std::chrono::steady_clock::now();
  const sim::Renderer renderer(setup.rover, setup.camera, sim::RenderOptions());
  const auto t1 = std::chrono::steady_clock::now();
  const Image frame = renderer.Render(q.data(), traj.GroundAt(4.0), {}, 0);
  const auto t2 = std::chrono::steady_clock::now();
  const std::string frame_path = a.out + "/rover_frame.png";
  io::WriteImage(frame_path, frame);
  std::printf("\nrover %s (%d joints) at t = 4 s of the `short` trajectory, rendered through %s:\n",
              setup.rover.name.c_str(), setup.rover.num_states(), setup.rover.camera_file.c_str());
  std::printf("  %s (%.0f ms set-up, %.0f ms per frame)\n", frame_path.c_str(),
              std::chrono::duration<double, std::milli>(t1 - t0).count(),
              std::chrono::duration<double, std::milli>(t2 - t1).count());
  std::vector<kinematics::Rigid3d> poses;
  kinematics::ForwardKinematics(setup.rover, q.data(), &poses);
  std::printf("  %-10s %-17s %10s %9s\n", "marker", "on link", "u, v [px]", "off axis");
  for (std::size_t l = 0; l < setup.rover.links.size(); ++l) {
    for (const auto& m : setup.rover.links[l].colour_markers) {
      const Vec3d p = setup.rover.cam_from_mount * (poses[l] * m.p_in_link);
      Vec2d uv;
      if (!setup.camera.Project(p, &uv)) continue;
      std::printf("  %-10s %-17s %5.0f,%4.0f %6.1f deg\n", m.name.c_str(),
                  setup.rover.links[l].name.c_str(), uv[0], uv[1],
                  RadToDeg(std::atan2(std::hypot(p[0], p[1]), p[2])));
    }
  }
}

}  // namespace

void RegisterDemoCommand(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* d =
      app.add_subcommand("demo", "Run the built-in demonstration (the README's main job)");
  d->add_option("--camera", args->camera, "Camera file to demonstrate")->capture_default_str();
  d->add_option("--rover", args->rover, "Rover file to render")->capture_default_str();
  d->add_option("--out", args->out, "Folder for the files it writes")->capture_default_str();
  d->callback([args] { RunDemo(*args); });
}

}  // namespace optikin::tools
