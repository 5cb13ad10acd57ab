// A calibrated camera: one of the models, chosen at run time, plus the image size.
//
// The model is held in a std::variant, so choosing it costs one jump-table dispatch per call and
// no virtual call; the *Many functions dispatch once for a whole batch. Project is templated on
// the point's scalar so ceres::Jet flows through for autodiff.
#pragma once

#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "optikin/camera/double_sphere.h"
#include "optikin/camera/extended_unified.h"
#include "optikin/camera/kannala_brandt.h"
#include "optikin/camera/pinhole_radtan.h"
#include "optikin/camera/response.h"
#include "optikin/camera/scaramuzza.h"
#include "optikin/camera/unified.h"

namespace optikin::camera {

using Model =
    std::variant<KannalaBrandt, DoubleSphere, Unified, ExtendedUnified, Scaramuzza, PinholeRadTan>;

// Name of the model held ("kannala_brandt", "double_sphere", ...).
std::string ModelName(const Model& model);
// The model's own check of its parameters: "" when valid, else what is wrong.
std::string ValidateModel(const Model& model);

// The model's parameters by name, in the model's order (Scaramuzza: cx, cy, c, d, e, pol0..,
// invpol0..). For reports; the models' own params() are the typed access.
std::vector<std::pair<std::string, double>> NamedParameters(const Model& model);

class Camera {
 public:
  Camera() = default;
  // Throws std::invalid_argument when the size is not positive or the model's parameters are
  // invalid (the readers in optikin/io turn this into an error naming the file).
  Camera(Model model, int width, int height, std::string name = "");

  const Model& model() const { return model_; }
  std::string model_name() const { return ModelName(model_); }
  int width() const { return width_; }
  int height() const { return height_; }
  // Free-form name (e.g. Kalibr's `cam0` or ROS `camera_name`); may be empty.
  const std::string& name() const { return name_; }
  // How its code values relate to light (the camera file's `response`; gamma 2.2 unless it says).
  const Response& response() const { return response_; }
  void set_response(const Response& response) { response_ = response; }

  // Point (or bearing) in the camera frame -> pixel (OpenCV convention, docs/conventions.md).
  // False outside the model's domain. The pixel may still lie outside the image: see InImage.
  template <typename T>
  bool Project(const Vec3<T>& p_in_cam, Vec2<T>* uv, Mat23<T>* d_uv_d_p = nullptr) const {
    return std::visit([&](const auto& m) { return m.Project(p_in_cam, uv, d_uv_d_p); }, model_);
  }
  // Pixel -> unit bearing in the camera frame. False for pixels outside the model's valid region.
  bool Unproject(const Vec2d& uv, Vec3d* bearing) const {
    return std::visit([&](const auto& m) { return m.Unproject(uv, bearing); }, model_);
  }
  // True when uv lies on the image: -0.5 <= u < width - 0.5, -0.5 <= v < height - 0.5.
  bool InImage(const Vec2d& uv) const {
    return uv[0] >= -0.5 && uv[1] >= -0.5 && uv[0] < width_ - 0.5 && uv[1] < height_ - 0.5;
  }

  // Batch versions: valid[i] is 1 where point i was in the domain, 0 otherwise (uv[i] is then
  // NaN). The outputs are resized to the input's size.
  void ProjectMany(const std::vector<Vec3d>& p_in_cam, std::vector<Vec2d>* uv,
                   std::vector<unsigned char>* valid) const;
  void UnprojectMany(const std::vector<Vec2d>& uv, std::vector<Vec3d>* bearings,
                     std::vector<unsigned char>* valid) const;

 private:
  Model model_;
  int width_ = 0;
  int height_ = 0;
  std::string name_;
  Response response_;
};

// What `optikin camera info` reports about a camera's view, found by unprojecting a grid of
// pixels (every `step` px) over the image.
struct FieldOfView {
  double max_angle_rad = 0;   // largest angle off the optical axis seen by a valid pixel
  double horizontal_rad = 0;  // field of view along the centre row
  double vertical_rad = 0;    // field of view along the centre column
  double valid_fraction = 0;  // share of the image's pixels with a valid unprojection
  int valid_u_min = 0, valid_u_max = -1, valid_v_min = 0, valid_v_max = -1;  // bounding box
};
FieldOfView ComputeFieldOfView(const Camera& camera, int step = 4);

}  // namespace optikin::camera
