#include "optikin/camera/camera.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace optikin::camera {

std::string ModelName(const Model& model) {
  return std::visit([](const auto& m) { return std::string(m.kName); }, model);
}

std::string ValidateModel(const Model& model) {
  return std::visit([](const auto& m) { return m.Validate(); }, model);
}

namespace {
template <typename M>
std::vector<std::pair<std::string, double>> Named(const M& m) {
  std::vector<std::pair<std::string, double>> out;
  for (int i = 0; i < M::kNumParams; ++i) out.emplace_back(M::kParamNames[i], m.params()[i]);
  return out;
}
std::vector<std::pair<std::string, double>> Named(const Scaramuzza& m) {
  const auto& p = m.params();
  std::vector<std::pair<std::string, double>> out = {
      {"cx", p.cx}, {"cy", p.cy}, {"c", p.c}, {"d", p.d}, {"e", p.e}};
  for (std::size_t i = 0; i < p.pol.size(); ++i)
    out.emplace_back("pol" + std::to_string(i), p.pol[i]);
  for (std::size_t i = 0; i < p.invpol.size(); ++i)
    out.emplace_back("invpol" + std::to_string(i), p.invpol[i]);
  return out;
}
}  // namespace

std::vector<std::pair<std::string, double>> NamedParameters(const Model& model) {
  return std::visit([](const auto& m) { return Named(m); }, model);
}

Camera::Camera(Model model, int width, int height, std::string name)
    : model_(std::move(model)), width_(width), height_(height), name_(std::move(name)) {
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("image size must be positive, got " + std::to_string(width) + "x" +
                                std::to_string(height));
  const std::string problem = ValidateModel(model_);
  if (!problem.empty()) throw std::invalid_argument(ModelName(model_) + ": " + problem);
}

void Camera::ProjectMany(const std::vector<Vec3d>& p_in_cam, std::vector<Vec2d>* uv,
                         std::vector<unsigned char>* valid) const {
  uv->resize(p_in_cam.size());
  valid->resize(p_in_cam.size());
  std::visit(
      [&](const auto& m) {
        const Vec2d nan(std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::quiet_NaN());
        for (std::size_t i = 0; i < p_in_cam.size(); ++i) {
          const bool ok = m.Project(p_in_cam[i], &(*uv)[i]);
          (*valid)[i] = ok ? 1 : 0;
          if (!ok) (*uv)[i] = nan;
        }
      },
      model_);
}

void Camera::UnprojectMany(const std::vector<Vec2d>& uv, std::vector<Vec3d>* bearings,
                           std::vector<unsigned char>* valid) const {
  bearings->resize(uv.size());
  valid->resize(uv.size());
  std::visit(
      [&](const auto& m) {
        const double nan = std::numeric_limits<double>::quiet_NaN();
        for (std::size_t i = 0; i < uv.size(); ++i) {
          const bool ok = m.Unproject(uv[i], &(*bearings)[i]);
          (*valid)[i] = ok ? 1 : 0;
          if (!ok) (*bearings)[i] = Vec3d(nan, nan, nan);
        }
      },
      model_);
}

namespace {
double AngleOffAxis(const Vec3d& b) { return std::atan2(std::hypot(b[0], b[1]), b[2]); }

// Field of view along a line of pixels through the image: the angle between the two extreme
// valid bearings, measured through the optical axis (it may exceed pi for a fisheye).
double FovAlong(const Camera& camera, bool horizontal) {
  const int n = horizontal ? camera.width() : camera.height();
  const double fixed = horizontal ? 0.5 * (camera.height() - 1) : 0.5 * (camera.width() - 1);
  double lo = 0, hi = 0;  // signed angles off axis at the two ends
  bool any = false;
  for (int i = 0; i < n; ++i) {
    const Vec2d uv = horizontal ? Vec2d(i, fixed) : Vec2d(fixed, i);
    Vec3d b;
    if (!camera.Unproject(uv, &b)) continue;
    const double lateral = horizontal ? b[0] : b[1];
    const double a = std::copysign(AngleOffAxis(b), lateral);
    if (!any) lo = hi = a;
    lo = std::min(lo, a);
    hi = std::max(hi, a);
    any = true;
  }
  return any ? hi - lo : 0.0;
}
}  // namespace

FieldOfView ComputeFieldOfView(const Camera& camera, int step) {
  FieldOfView fov;
  step = std::max(1, step);
  long long total = 0, valid = 0;
  fov.valid_u_min = camera.width();
  fov.valid_v_min = camera.height();
  for (int v = 0; v < camera.height(); v += step) {
    for (int u = 0; u < camera.width(); u += step) {
      ++total;
      Vec3d b;
      if (!camera.Unproject(Vec2d(u, v), &b)) continue;
      ++valid;
      fov.max_angle_rad = std::max(fov.max_angle_rad, AngleOffAxis(b));
      fov.valid_u_min = std::min(fov.valid_u_min, u);
      fov.valid_u_max = std::max(fov.valid_u_max, u);
      fov.valid_v_min = std::min(fov.valid_v_min, v);
      fov.valid_v_max = std::max(fov.valid_v_max, v);
    }
  }
  fov.valid_fraction = total > 0 ? double(valid) / double(total) : 0.0;
  fov.horizontal_rad = FovAlong(camera, true);
  fov.vertical_rad = FovAlong(camera, false);
  return fov;
}

}  // namespace optikin::camera
