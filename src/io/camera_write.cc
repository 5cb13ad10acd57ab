// Writing a camera in the formats that can hold it.
#include <sstream>

#include "camera_formats.h"
#include "optikin/core/error.h"
#include "text.h"

namespace optikin::io::internal {

using camera::Camera;

namespace {

std::string OpenCvMatrix(const std::string& key, int rows, int cols, const std::vector<double>& d) {
  std::string s = key + ": !!opencv-matrix\n   rows: " + std::to_string(rows) +
                  "\n   cols: " + std::to_string(cols) + "\n   dt: d\n   data: [ ";
  for (std::size_t i = 0; i < d.size(); ++i) s += (i ? ", " : "") + FormatDouble(d[i]);
  return s + " ]\n";
}

std::string Unsupported(const Camera& cam, const char* format, const char* hint) {
  return std::string("the ") + CameraFormatName(ParseCameraFormat(format)) +
         " format has no place for the " + cam.model_name() + " model" + hint;
}

// The `response` line, when the camera's file said one (indented by `indent`).
std::string ResponseLine(const Camera& cam, const char* indent) {
  if (!cam.response().specified) return "";
  return std::string(indent) + "response: " + camera::ResponseName(cam.response()) + "\n";
}

std::vector<double> KVector(double fx, double fy, double cx, double cy) {
  return {fx, 0, cx, 0, fy, cy, 0, 0, 1};
}

std::string RosMatrix(const std::string& key, int rows, int cols, const std::vector<double>& d) {
  return key + ":\n  rows: " + std::to_string(rows) + "\n  cols: " + std::to_string(cols) +
         "\n  data: " + FormatList(d) + "\n";
}

}  // namespace

std::string WriteOpenCv(const Camera& cam) {
  std::string s = "%YAML:1.0\n---\n";
  s += "image_width: " + std::to_string(cam.width()) + "\n";
  s += "image_height: " + std::to_string(cam.height()) + "\n";
  s += ResponseLine(cam, "");
  if (const auto* kb = std::get_if<camera::KannalaBrandt>(&cam.model())) {
    const auto& p = kb->params();
    s += "fisheye_model: 1\n";
    s += OpenCvMatrix("camera_matrix", 3, 3, KVector(p[0], p[1], p[2], p[3]));
    s += OpenCvMatrix("distortion_coefficients", 4, 1, {p[4], p[5], p[6], p[7]});
    return s;
  }
  if (const auto* ph = std::get_if<camera::PinholeRadTan>(&cam.model())) {
    const auto& p = ph->params();
    s += "fisheye_model: 0\n";
    s += OpenCvMatrix("camera_matrix", 3, 3, KVector(p[0], p[1], p[2], p[3]));
    s += OpenCvMatrix("distortion_coefficients", 5, 1, {p[4], p[5], p[6], p[7], p[8]});
    return s;
  }
  if (const auto* u = std::get_if<camera::Unified>(&cam.model())) {
    const auto& p = u->params();
    s += OpenCvMatrix("camera_matrix", 3, 3, KVector(p[0], p[1], p[2], p[3]));
    s += OpenCvMatrix("distortion_coefficients", 1, 4, {p[5], p[6], p[7], p[8]});
    s += OpenCvMatrix("xi", 1, 1, {p[4]});
    return s;
  }
  throw UnsupportedError(Unsupported(cam, "opencv", ": write kalibr instead (--to kalibr)"));
}

std::string WriteKalibr(const Camera& cam) {
  std::string name = cam.name();
  const bool camn = name.size() > 3 && name.rfind("cam", 0) == 0 &&
                    std::all_of(name.begin() + 3, name.end(), ::isdigit);
  if (!camn) name = "cam0";
  std::string model, dist = "none", intr;
  std::vector<double> coeffs;
  if (const auto* kb = std::get_if<camera::KannalaBrandt>(&cam.model())) {
    const auto& p = kb->params();
    model = "pinhole";
    intr = FormatList({p[0], p[1], p[2], p[3]});
    dist = "equidistant";
    coeffs = {p[4], p[5], p[6], p[7]};
  } else if (const auto* ph = std::get_if<camera::PinholeRadTan>(&cam.model())) {
    const auto& p = ph->params();
    if (p[8] != 0.0)
      throw UnsupportedError("Kalibr's radtan model has no k3 (this camera's k3 = " +
                             FormatDouble(p[8]) + "): write opencv or ros instead");
    model = "pinhole";
    intr = FormatList({p[0], p[1], p[2], p[3]});
    dist = "radtan";
    coeffs = {p[4], p[5], p[6], p[7]};
  } else if (const auto* u = std::get_if<camera::Unified>(&cam.model())) {
    const auto& p = u->params();
    model = "omni";
    intr = FormatList({p[4], p[0], p[1], p[2], p[3]});
    dist = "radtan";
    coeffs = {p[5], p[6], p[7], p[8]};
  } else if (const auto* ds = std::get_if<camera::DoubleSphere>(&cam.model())) {
    const auto& p = ds->params();
    model = "ds";
    intr = FormatList({p[4], p[5], p[0], p[1], p[2], p[3]});
  } else if (const auto* eu = std::get_if<camera::ExtendedUnified>(&cam.model())) {
    const auto& p = eu->params();
    model = "eucm";
    intr = FormatList({p[4], p[5], p[0], p[1], p[2], p[3]});
  } else {
    throw UnsupportedError(Unsupported(cam, "kalibr", ""));
  }
  std::string s = name + ":\n";
  s += "  camera_model: " + model + "\n";
  s += "  intrinsics: " + intr + "\n";
  s += "  distortion_model: " + dist + "\n";
  s += "  distortion_coeffs: " + FormatList(coeffs) + "\n";
  s +=
      "  resolution: [" + std::to_string(cam.width()) + ", " + std::to_string(cam.height()) + "]\n";
  s += "  rostopic: /" + name + "/image_raw\n";
  s += ResponseLine(cam, "  ");
  return s;
}

std::string WriteRos(const Camera& cam) {
  std::string model;
  std::vector<double> d;
  double fx, fy, cx, cy;
  if (const auto* kb = std::get_if<camera::KannalaBrandt>(&cam.model())) {
    const auto& p = kb->params();
    fx = p[0], fy = p[1], cx = p[2], cy = p[3];
    model = "equidistant";
    d = {p[4], p[5], p[6], p[7]};
  } else if (const auto* ph = std::get_if<camera::PinholeRadTan>(&cam.model())) {
    const auto& p = ph->params();
    fx = p[0], fy = p[1], cx = p[2], cy = p[3];
    model = "plumb_bob";
    d = {p[4], p[5], p[6], p[7], p[8]};
  } else {
    throw UnsupportedError(Unsupported(cam, "ros", ": write kalibr instead (--to kalibr)"));
  }
  std::string s = "image_width: " + std::to_string(cam.width()) + "\n";
  s += "image_height: " + std::to_string(cam.height()) + "\n";
  s += "camera_name: " + (cam.name().empty() ? std::string("camera") : cam.name()) + "\n";
  s += ResponseLine(cam, "");
  s += RosMatrix("camera_matrix", 3, 3, KVector(fx, fy, cx, cy));
  s += "distortion_model: " + model + "\n";
  s += RosMatrix("distortion_coefficients", 1, int(d.size()), d);
  s += RosMatrix("rectification_matrix", 3, 3, {1, 0, 0, 0, 1, 0, 0, 0, 1});
  s += RosMatrix("projection_matrix", 3, 4, {fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0});
  return s;
}

}  // namespace optikin::io::internal
