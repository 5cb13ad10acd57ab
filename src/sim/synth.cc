#include "optikin/sim/synth.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "optikin/core/error.h"
#include "optikin/io/camera_io.h"
#include "optikin/io/log.h"
#include "optikin/io/measurements_io.h"
#include "optikin/kinematics/tag_family.h"
#include "optikin/measure/measurer.h"

namespace optikin::sim {

namespace fs = std::filesystem;

Perturbation CalibrationPerturbation() {
  Perturbation p;
  p.cam_rotation_deg = Vec3d(1, 1, 1);
  p.cam_translation_mm = Vec3d(5, 5, 5) / std::sqrt(3.0);  // 5 mm in all
  p.steer_offset_deg = 2;
  p.roll_offset_deg = 1;
  return p;
}

kinematics::RoverModel Perturb(const kinematics::RoverModel& nominal, const Perturbation& p) {
  kinematics::RoverModel r = nominal;
  const Vec3d w = p.cam_rotation_deg * (kPi / 180.0);
  kinematics::Rigid3d delta;
  delta.R = kinematics::RotationAboutAxis(Vec3d::UnitZ(), w[2]) *
            kinematics::RotationAboutAxis(Vec3d::UnitY(), w[1]) *
            kinematics::RotationAboutAxis(Vec3d::UnitX(), w[0]);
  delta.t = p.cam_translation_mm * 1e-3;
  r.cam_from_mount = delta * nominal.cam_from_mount;
  // Steering joints take +, -, +, ... the steering offset in state order; revolute suspension
  // joints (axle roll, rockers, bogies) the roll offset likewise.
  const std::vector<DriveRole> roles = DriveRoles(nominal);
  double steer_sign = 1, roll_sign = 1;
  for (std::size_t s = 0; s < roles.size(); ++s) {
    kinematics::Joint& joint = r.joints[std::size_t(r.JointIndex(r.state_names[s]))];
    if (roles[s] == DriveRole::kSteering) {
      joint.zero_offset += steer_sign * p.steer_offset_deg * kPi / 180.0;
      steer_sign = -steer_sign;
    } else if (roles[s] == DriveRole::kSuspension &&
               joint.type == kinematics::JointType::kRevolute) {
      joint.zero_offset += roll_sign * p.roll_offset_deg * kPi / 180.0;
      roll_sign = -roll_sign;
    }
  }
  return r;
}

camera::Camera ScaleCamera(const camera::Camera& cam, int width, int height) {
  if (width == cam.width() && height == cam.height()) return cam;
  const double sx = double(width) / cam.width(), sy = double(height) / cam.height();
  auto scale = [&](auto params) {
    params[0] *= sx;
    params[1] *= sy;
    params[2] = (params[2] + 0.5) * sx - 0.5;
    params[3] = (params[3] + 0.5) * sy - 0.5;
    return params;
  };
  return std::visit(
      [&](const auto& m) -> camera::Camera {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, camera::Scaramuzza>) {
          throw UnsupportedError("cannot rescale a Scaramuzza camera; render at its own size");
        } else {
          camera::Camera out(M(scale(m.params())), width, height, cam.name());
          out.set_response(cam.response());
          return out;
        }
      },
      cam.model());
}

namespace {

// The reference sensors of a real rover: steering and height potentiometers and wheel encoders
// at 50 Hz, axle roll from inclinometers at 100 Hz, each with its own noise.
constexpr double kRollSigma = 0.0026;            // 0.15 deg
constexpr double kHeightSigma = 0.0005;          // 0.5 mm
constexpr double kSteerSigma = 0.0035;           // 0.2 deg
constexpr double kEncoderTick = 2 * kPi / 4096;  // 12-bit wheel encoder

bool IsRoll(const std::string& name) { return name.find("roll") != std::string::npos; }
bool IsHeight(const std::string& name) { return name.find("height") != std::string::npos; }
bool IsSteer(const std::string& name) { return name.find("steer") != std::string::npos; }

// What reference/sensors.yaml says of them; an encoder's quantisation as tick / sqrt(12).
std::map<std::string, io::ReferenceSensor> ReferenceSensors(const kinematics::RoverModel& rover) {
  std::map<std::string, io::ReferenceSensor> out;
  for (const std::string& name : rover.state_names) {
    if (IsRoll(name))
      out[name] = {kRollSigma, 100};
    else if (IsHeight(name))
      out[name] = {kHeightSigma, 50};
    else if (IsSteer(name))
      out[name] = {kSteerSigma, 50};
    else
      out[name] = {kEncoderTick / std::sqrt(12.0), 50};
  }
  return out;
}

io::JointTable ReferenceReadings(const kinematics::RoverModel& rover, const Trajectory& traj,
                                 std::uint64_t seed) {
  io::JointTable t;
  t.joints = rover.state_names;
  std::mt19937_64 rng(seed ^ 0x5EEDull);
  std::normal_distribution<double> n(0, 1);
  const double period = 0.01;  // 100 Hz grid, offset 3 ms from the camera's clock
  for (int k = 0;; ++k) {
    const double ts = 0.003 + k * period;
    if (ts > traj.duration_s()) break;
    const std::vector<double> q = traj.StateAt(ts);
    std::vector<double> row(q.size(), io::JointTable::kEmpty);
    for (std::size_t s = 0; s < q.size(); ++s) {
      const std::string& name = rover.state_names[s];
      const bool roll = IsRoll(name);
      if (!roll && k % 2 == 1) continue;  // 50 Hz sensors
      if (roll) {
        row[s] = q[s] + kRollSigma * n(rng);
      } else if (IsHeight(name)) {
        row[s] = q[s] + kHeightSigma * n(rng);
      } else if (IsSteer(name)) {
        row[s] = q[s] + kSteerSigma * n(rng);
      } else {
        row[s] = std::round(q[s] / kEncoderTick) * kEncoderTick;
      }
    }
    t.timestamps_ns.push_back(TimestampNs(std::llround(ts * 1e9)));
    t.rows.push_back(row);
  }
  return t;
}

void WriteCameraFor(const camera::Camera& cam, const std::string& path) {
  try {
    io::WriteCamera(cam, path, io::CameraFormat::kOpenCv);
  } catch (const UnsupportedError&) {
    io::WriteCamera(cam, path, io::CameraFormat::kKalibr);
  }
}

}  // namespace

namespace {

// truth/measurements.jsonl: the exact projection of every tag corner, colour marker and
// correction marker the camera sees in each frame, in the schema `optikin measure` writes
// (docs/measurements.md), with zero covariance. A correction marker counts as seen when its
// centre and its four corners are, facing the camera (kCorrectionMarkerMinCos).
void WriteTruthMeasurements(const io::RoverSetup& truth, const RenderOptions& ropt,
                            const io::JointTable& table, const std::string& path) {
  RenderOptions light = ropt;
  light.supersampling = 1;
  const Renderer renderer(truth.rover, truth.camera, light);
  io::MeasurementsWriter writer(path);
  for (std::size_t k = 0; k < table.rows.size(); ++k) {
    const double* q = table.rows[k].data();
    std::vector<kinematics::Rigid3d> poses;
    kinematics::ForwardKinematics(truth.rover, q, &poses);
    measure::FrameMeasurements fm;
    fm.timestamp_ns = table.timestamps_ns[k];
    const auto points = measure::ProjectModelPoints(truth.rover, truth.camera, q);
    std::vector<Vec3d> in_mount;
    std::vector<std::size_t> first(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      const measure::Measurement& m = points[i];
      const kinematics::Rigid3d& mount_from_link = poses[std::size_t(m.link)];
      first[i] = in_mount.size();
      in_mount.push_back(mount_from_link * m.p_in_link);
      if (m.type == measure::MeasurementType::kCorrectionMarker) {
        // Seen only facing the camera within the detector's limit (measurer.h).
        const Vec3d p_cam = truth.rover.cam_from_mount * in_mount.back();
        const Vec3d n_cam =
            truth.rover.cam_from_mount.R *
            (mount_from_link.R * Vec3d(0, m.p_in_link[1], m.p_in_link[2]).normalized());
        if (n_cam.dot(-p_cam) < measure::kCorrectionMarkerMinCos * p_cam.norm())
          in_mount.push_back(Vec3d::Zero());  // the camera centre: never seen
        const kinematics::Link& link = truth.rover.links[std::size_t(m.link)];
        const double r = link.wheel->radius;
        const double a = std::atan2(m.p_in_link[1], m.p_in_link[2]);
        for (const auto& cm : link.correction_markers) {
          if (std::abs(std::remainder(cm.angle - a, 2 * kPi)) > 1e-9) continue;
          const double dl = 0.5 * cm.length / r;
          for (const double da : {-dl, dl})
            for (const double x : {-0.5 * cm.width, 0.5 * cm.width})
              in_mount.push_back(mount_from_link *
                                 Vec3d(x, r * std::sin(a + da), r * std::cos(a + da)));
          break;
        }
      }
    }
    const std::vector<bool> seen = renderer.Visible(q, in_mount);
    for (std::size_t i = 0; i < points.size(); ++i) {
      const std::size_t end = i + 1 < points.size() ? first[i + 1] : in_mount.size();
      bool all = true;
      for (std::size_t j = first[i]; j < end; ++j) all = all && seen[j];
      if (all) fm.measurements.push_back(points[i]);
    }
    writer.Append(fm);
  }
  writer.Close();
}

}  // namespace

kinematics::RoverModel WithTagFamily(const kinematics::RoverModel& rover,
                                     const std::string& family) {
  const kinematics::TagFamilyLayout* to = kinematics::FindTagFamily(family);
  if (!to)
    throw UsageError("--tag-family: unknown family '" + family +
                     "' (libapriltag's: " + kinematics::TagFamilyNames() + ")");
  kinematics::RoverModel out = rover;
  for (kinematics::Link& link : out.links) {
    for (kinematics::AprilTagMarker& t : link.tags) {
      const kinematics::TagFamilyLayout* from = kinematics::FindTagFamily(t.family);
      if (!from) throw UsageError("rover: unknown tag family '" + t.family + "'");
      if (t.id >= to->num_codes)
        throw UsageError("--tag-family: tag " + std::to_string(t.id) + " on link '" + link.name +
                         "': " + family + " has ids 0 to " + std::to_string(to->num_codes - 1));
      t.size = kinematics::TagSizeForPrinted(*to, kinematics::TagPrintedSize(*from, t.size));
      t.family = family;
    }
  }
  return out;
}

SynthResult Synthesize(const std::string& nominal_rover_file, const SynthOptions& o,
                       const std::string& out_dir, const std::function<void(int, int)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (!(o.fps > 0 && o.fps <= 1000)) throw UsageError("--fps must lie in (0, 1000]");
  if (o.motion_blur_samples < 1) throw UsageError("--motion-blur must be at least 1");
  if (!(o.frame_drop_probability >= 0 && o.frame_drop_probability < 1))
    throw UsageError("--frame-drop must lie in [0, 1)");
  TrajectoryOptions topt = PresetOptions(o.preset, o.seed);
  // NaN passes no comparison: each test is written so that it fails for NaN too.
  if (!(o.render.noise_sigma >= 0 && o.render.noise_sigma <= 100))
    throw UsageError("--noise must lie in [0, 100] (8-bit digital numbers)");
  if (o.render.supersampling < 1 || o.render.supersampling > 16)
    throw UsageError("--supersampling must lie in [1, 16]");
  if (!(o.exposure_time_s >= 0 && o.exposure_time_s <= 1))
    throw UsageError("--exposure-time must lie in [0, 1] s");
  if (!(o.lighting_variation >= 0 && o.lighting_variation < 1))
    throw UsageError("--lighting-variation must lie in [0, 1)");
  if (o.threads < 1 || o.threads > 256) throw UsageError("--threads must lie in [1, 256]");
  if (o.width && (*o.width < 16 || *o.width > 16384))
    throw UsageError("--width must lie in [16, 16384] px");
  if (o.height && (*o.height < 16 || *o.height > 16384))
    throw UsageError("--height must lie in [16, 16384] px");
  if (o.perturbation) {
    const Perturbation& p = *o.perturbation;
    if (!p.cam_rotation_deg.allFinite() || !(p.cam_rotation_deg.cwiseAbs().maxCoeff() <= 90))
      throw UsageError("--perturb-cam-rot-deg: expected three finite angles within 90 deg");
    if (!p.cam_translation_mm.allFinite() || !(p.cam_translation_mm.cwiseAbs().maxCoeff() <= 1000))
      throw UsageError("--perturb-cam-trans-mm: expected three finite offsets within 1000 mm");
    if (!(std::abs(p.steer_offset_deg) <= 90))
      throw UsageError("--perturb-steer-deg: expected a finite angle within 90 deg");
    if (!(std::abs(p.roll_offset_deg) <= 90))
      throw UsageError("--perturb-roll-deg: expected a finite angle within 90 deg");
  }
  if (o.duration_s) {
    if (!(*o.duration_s > 0 && *o.duration_s <= 24 * 3600))
      throw UsageError("--duration must lie in (0, 86400] s");
    topt.duration_s = *o.duration_s;
  }
  if (o.randomise && !o.true_rover_file.empty())
    throw UsageError("--randomise draws the rover: it cannot be combined with --true-rover");
  std::optional<RandomWorld> world;
  if (o.randomise) world = MakeRandomWorld(*o.randomise, o.render);
  io::RoverSetup nominal =
      world ? io::RoverSetup{world->rover, world->camera} : io::ReadRoverSetup(nominal_rover_file);
  const double fps = world && o.world_fps ? world->fps : o.fps;
  if (world) {
    topt.mean_speed = world->mean_speed;
    topt.wheel_start = world->wheel_start;
  }
  if (o.width || o.height)
    nominal.camera = ScaleCamera(nominal.camera, o.width.value_or(nominal.camera.width()),
                                 o.height.value_or(nominal.camera.height()));
  io::RoverSetup truth = nominal;
  if (!o.true_rover_file.empty()) {
    truth = io::ReadRoverSetup(o.true_rover_file);
    if (truth.rover.state_names != nominal.rover.state_names)
      throw InputError(o.true_rover_file, "state",
                       "the true rover's state must match the nominal rover's");
    if (o.width || o.height)
      truth.camera = ScaleCamera(truth.camera, nominal.camera.width(), nominal.camera.height());
  } else {
    const Perturbation p =
        o.perturbation ? *o.perturbation
                       : (o.preset == "calibration" ? CalibrationPerturbation() : Perturbation());
    truth.rover = Perturb(nominal.rover, p);
  }
  if (o.response) {
    nominal.camera.set_response(*o.response);
    truth.camera.set_response(*o.response);
  }
  if (!o.tag_family.empty()) {
    nominal.rover = WithTagFamily(nominal.rover, o.tag_family);
    truth.rover = WithTagFamily(truth.rover, o.tag_family);
  }

  // A fresh folder: never mix old and new frames.
  if (fs::exists(out_dir) && !fs::is_empty(out_dir))
    throw UsageError(out_dir +
                     ": output folder exists and is not empty; choose a new one or remove it");
  fs::create_directories(out_dir + "/cam0/data");
  fs::create_directories(out_dir + "/reference");
  fs::create_directories(out_dir + "/truth");

  RenderOptions ropt = world ? world->render : o.render;
  ropt.seed = world ? world->render.seed ^ o.seed : o.seed;
  // The ground where the rover's wheels stand at rest (the default rover's is the default).
  if (!world) {
    const double rest = RestGroundZ(nominal.rover, ropt.ground_z);
    if (std::abs(rest - ropt.ground_z) > 1e-9) ropt.ground_z = rest;
  }
  topt.ground_z = ropt.ground_z;
  const Trajectory traj(truth.rover, topt);
  const int n_frames = int(std::floor(topt.duration_s * fps + 1e-9));
  const double frame_period = 1.0 / fps;

  // Which frames drop, decided up front so the result does not depend on the thread count.
  std::mt19937_64 rng(o.seed * 7919 + 17);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<char> drop(std::size_t(n_frames), 0);
  for (int k = 0; k < n_frames; ++k) drop[std::size_t(k)] = u01(rng) < o.frame_drop_probability;
  std::mt19937_64 lrng(o.seed * 104729 + 3);
  std::uniform_real_distribution<double> ph(0, 2 * kPi);
  const double p1 = ph(lrng), p2 = ph(lrng);

  const std::string ext = o.jpeg ? ".jpg" : ".png";
  std::vector<io::CameraFrame> written(static_cast<std::size_t>(n_frames));
  std::atomic<int> next{0}, done{0};
  std::mutex progress_mutex;
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    try {
      const Renderer renderer(truth.rover, truth.camera, ropt);
      Image im;
      for (int k = next++; k < n_frames; k = next++) {
        const double t = k * frame_period;
        FrameLighting light;
        light.exposure = 1.0 + o.lighting_variation * (0.6 * std::sin(2 * kPi * t / 37.0 + p1) +
                                                       0.4 * std::sin(2 * kPi * t / 11.0 + p2));
        if (!drop[std::size_t(k)]) {
          if (o.motion_blur_samples == 1) {
            const std::vector<double> q = traj.StateAt(t);
            renderer.Render(q.data(), traj.GroundAt(t), light, std::uint64_t(k), &im);
          } else {
            std::vector<std::vector<double>> qs;
            std::vector<GroundPose> gs;
            for (int s = 0; s < o.motion_blur_samples; ++s) {
              const double ts = t + o.exposure_time_s * ((s + 0.5) / o.motion_blur_samples - 0.5);
              qs.push_back(traj.StateAt(ts));
              gs.push_back(traj.GroundAt(ts));
            }
            im = renderer.RenderBlurred(qs, gs, light, std::uint64_t(k));
          }
          const TimestampNs ts = TimestampNs(std::llround(t * 1e9));
          const std::string name = std::to_string(ts) + ext;
          io::WriteImage(out_dir + "/cam0/data/" + name, im);
          written[std::size_t(k)] = {ts, name};
        }
        const int d = ++done;
        if (progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          progress(d, n_frames);
        }
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = n_frames;  // stop the other workers
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < std::max(1, o.threads); ++i) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);

  SynthResult result;
  std::vector<io::CameraFrame> frames;
  io::JointTable truth_table;
  truth_table.joints = truth.rover.state_names;
  for (int k = 0; k < n_frames; ++k) {
    if (drop[std::size_t(k)]) {
      ++result.frames_dropped;
      continue;
    }
    frames.push_back(written[std::size_t(k)]);
    truth_table.timestamps_ns.push_back(written[std::size_t(k)].timestamp_ns);
    truth_table.rows.push_back(traj.StateAt(k * frame_period));
  }
  result.frames_written = int(frames.size());
  io::WriteCameraIndex(out_dir + "/cam0/data.csv", frames);
  io::WriteJointTable(out_dir + "/reference/data.csv",
                      ReferenceReadings(truth.rover, traj, o.seed));
  io::WriteReferenceSensors(out_dir + "/reference/sensors.yaml", ReferenceSensors(truth.rover));
  io::WriteJointTable(out_dir + "/truth/data.csv", truth_table);
  WriteTruthMeasurements(truth, ropt, truth_table, out_dir + "/truth/measurements.jsonl");
  WriteCameraFor(nominal.camera, out_dir + "/camera.yaml");
  io::WriteRover(nominal.rover, out_dir + "/rover.yaml", "camera.yaml");
  WriteCameraFor(truth.camera, out_dir + "/truth/camera.yaml");
  io::WriteRover(truth.rover, out_dir + "/truth/rover.yaml", "camera.yaml");
  if (world) {
    std::ofstream f(out_dir + "/truth/world.txt");
    f << "randomise " << *o.randomise << "\nlayout " << world->layout << "\nfps " << fps
      << "\nmean_speed_m_s " << world->mean_speed << "\nresponse "
      << camera::ResponseName(world->camera.response()) << "\ncamera " << world->camera.width()
      << "x" << world->camera.height() << "\nsun_elevation_deg "
      << RadToDeg(std::asin(std::clamp(world->render.sun_in_mount[2], -1.0, 1.0))) << "\nnoise_dn "
      << world->render.noise_sigma << "\n";
    if (!f) throw IoError(out_dir + "/truth/world.txt: cannot write");
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace optikin::sim
