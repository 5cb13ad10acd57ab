#include "optikin/io/camera_io.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "optikin/core/error.h"
#include "text.h"
#include "yaml_util.h"

namespace optikin::io {

using camera::Camera;

const char* CameraFormatName(CameraFormat format) {
  switch (format) {
    case CameraFormat::kAuto:
      return "auto";
    case CameraFormat::kOpenCv:
      return "opencv";
    case CameraFormat::kKalibr:
      return "kalibr";
    case CameraFormat::kRos:
      return "ros";
    case CameraFormat::kBasalt:
      return "basalt";
    case CameraFormat::kOCamCalib:
      return "ocamcalib";
  }
  return "unknown";
}

CameraFormat ParseCameraFormat(const std::string& name) {
  for (CameraFormat f : {CameraFormat::kAuto, CameraFormat::kOpenCv, CameraFormat::kKalibr,
                         CameraFormat::kRos, CameraFormat::kBasalt, CameraFormat::kOCamCalib}) {
    if (name == CameraFormatName(f)) return f;
  }
  throw UsageError("unknown camera format '" + name +
                   "': expected one of auto, opencv, kalibr, ros, basalt, ocamcalib");
}

namespace {

using internal::AsDouble;
using internal::AsDoubleList;
using internal::AsDoubleListOfSize;
using internal::AsPositiveInt;
using internal::At;
using internal::FindKey;
using internal::LoadYaml;
using internal::Require;
using internal::YamlCtx;

struct Matrix {
  int rows = 0, cols = 0;
  std::vector<double> data;  // row-major
  double operator()(int r, int c) const { return data[std::size_t(r * cols + c)]; }
};

// An OpenCV `!!opencv-matrix` or ROS {rows, cols, data} map.
Matrix AsMatrix(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  if (!n.IsMap())
    throw InputError(ctx.file, At(key, n), "expected a matrix with `rows`, `cols` and `data`");
  Matrix m;
  m.rows = AsPositiveInt(ctx, Require(ctx, n, key, {"rows"}), key + ".rows");
  m.cols = AsPositiveInt(ctx, Require(ctx, n, key, {"cols"}), key + ".cols");
  if (YAML::Node dt = n["dt"]; dt && !(dt.IsScalar() && (dt.Scalar() == "d" || dt.Scalar() == "f")))
    throw InputError(ctx.file, At(key + ".dt", dt), "expected `d` or `f` (floating point)");
  m.data = AsDoubleList(ctx, Require(ctx, n, key, {"data"}), key + ".data");
  if (m.data.size() != std::size_t(m.rows) * std::size_t(m.cols))
    throw InputError(ctx.file, At(key + ".data", n["data"]),
                     "expected rows x cols = " + std::to_string(m.rows * m.cols) + " values, got " +
                         std::to_string(m.data.size()));
  return m;
}

struct Intrinsics3x3 {
  double fx, fy, cx, cy;
};

Intrinsics3x3 FromCameraMatrix(const YamlCtx& ctx, const Matrix& K, const std::string& key,
                               const YAML::Node& node) {
  if (K.rows != 3 || K.cols != 3)
    throw InputError(
        ctx.file, At(key, node),
        "expected a 3x3 matrix, got " + std::to_string(K.rows) + "x" + std::to_string(K.cols));
  if (std::abs(K(1, 0)) > 1e-12 || std::abs(K(2, 0)) > 1e-12 || std::abs(K(2, 1)) > 1e-12 ||
      std::abs(K(2, 2) - 1.0) > 1e-12)
    throw InputError(ctx.file, At(key, node), "expected a camera matrix [fx s cx; 0 fy cy; 0 0 1]");
  if (std::abs(K(0, 1)) > 1e-9 * std::abs(K(0, 0)))
    throw InputError(ctx.file, At(key, node), "a non-zero skew K[0][1] is not supported");
  return {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
}

std::vector<double> AsVector(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  if (n.IsSequence()) return AsDoubleList(ctx, n, key);
  const Matrix m = AsMatrix(ctx, n, key);
  if (m.rows != 1 && m.cols != 1)
    throw InputError(ctx.file, At(key, n),
                     "expected a row or column vector, got " + std::to_string(m.rows) + "x" +
                         std::to_string(m.cols));
  return m.data;
}

Camera MakeCamera(const std::string& file, const std::string& where, camera::Model model, int width,
                  int height, const std::string& name) {
  try {
    return Camera(std::move(model), width, height, name);
  } catch (const std::invalid_argument& e) {
    throw InputError(file, where, e.what());
  }
}

// Pinhole + radtan from a coefficient list in OpenCV order (k1, k2, p1, p2[, k3[, k4, k5, k6
// [, s1..s4[, tx, ty]]]]). Coefficients beyond k3 must be zero: optikin has no rational model.
camera::PinholeRadTan PinholeFromCoefficients(const YamlCtx& ctx, const Intrinsics3x3& k,
                                              const std::vector<double>& d, const std::string& key,
                                              const YAML::Node& node) {
  const std::size_t n = d.size();
  if (!(n == 0 || n == 4 || n == 5 || n == 8 || n == 12 || n == 14))
    throw InputError(
        ctx.file, At(key, node),
        "expected 0, 4, 5, 8, 12 or 14 distortion coefficients, got " + std::to_string(n));
  for (std::size_t i = 5; i < n; ++i) {
    if (d[i] != 0.0)
      throw InputError(ctx.file, At(key, node),
                       "coefficient " + std::to_string(i + 1) +
                           " is non-zero: the rational, thin-prism and tilted models are not "
                           "supported (only k1, k2, p1, p2, k3)");
  }
  camera::PinholeRadTan::Params p;
  p << k.fx, k.fy, k.cx, k.cy, n > 0 ? d[0] : 0, n > 0 ? d[1] : 0, n > 0 ? d[2] : 0,
      n > 0 ? d[3] : 0, n > 4 ? d[4] : 0;
  return camera::PinholeRadTan(p);
}

camera::KannalaBrandt KbFrom(const Intrinsics3x3& k, const std::vector<double>& d) {
  camera::KannalaBrandt::Params p;
  p << k.fx, k.fy, k.cx, k.cy, d[0], d[1], d[2], d[3];
  return camera::KannalaBrandt(p);
}

// ---------------------------------------------------------------------------------------------
// OpenCV FileStorage YAML

Camera ReadOpenCv(const YAML::Node& root, const YamlCtx& ctx) {
  std::string wkey, hkey, kkey, dkey;
  const int width =
      AsPositiveInt(ctx, Require(ctx, root, "", {"image_width", "image_Width"}, &wkey), wkey);
  const int height =
      AsPositiveInt(ctx, Require(ctx, root, "", {"image_height", "image_Height"}, &hkey), hkey);
  const YAML::Node kn = Require(ctx, root, "", {"camera_matrix", "Camera_Matrix"}, &kkey);
  const Intrinsics3x3 k = FromCameraMatrix(ctx, AsMatrix(ctx, kn, kkey), kkey, kn);
  const YAML::Node dn =
      Require(ctx, root, "", {"distortion_coefficients", "Distortion_Coefficients"}, &dkey);
  const std::vector<double> d = AsVector(ctx, dn, dkey);

  std::string xkey;
  if (const auto xn = FindKey(root, {"xi", "Xi"}, &xkey)) {  // cv::omnidir (Mei)
    const std::vector<double> xv =
        xn->IsScalar() ? std::vector<double>{AsDouble(ctx, *xn, xkey)} : AsVector(ctx, *xn, xkey);
    if (xv.size() != 1) throw InputError(ctx.file, At(xkey, *xn), "expected one number");
    const double xi = xv[0];
    if (d.size() != 4)
      throw InputError(ctx.file, At(dkey, dn),
                       "expected 4 coefficients (k1, k2, p1, p2) for the omnidir model, got " +
                           std::to_string(d.size()));
    camera::Unified::Params p;
    p << k.fx, k.fy, k.cx, k.cy, xi, d[0], d[1], d[2], d[3];
    return MakeCamera(ctx.file, kkey, camera::Unified(p), width, height, "");
  }
  bool fisheye = d.size() == 4;  // cv::fisheye writes 4; cv::calibrateCamera 5, 8, 12 or 14
  std::string fkey;
  if (const auto fn = FindKey(root, {"fisheye_model", "Fisheye_Model"}, &fkey)) {
    const double f = AsDouble(ctx, *fn, fkey);
    if (f != 0.0 && f != 1.0) throw InputError(ctx.file, At(fkey, *fn), "expected 0 or 1");
    fisheye = f == 1.0;
  }
  if (fisheye) {
    if (d.size() != 4)
      throw InputError(
          ctx.file, At(dkey, dn),
          "expected 4 coefficients (k1..k4) for a fisheye model, got " + std::to_string(d.size()));
    return MakeCamera(ctx.file, kkey, KbFrom(k, d), width, height, "");
  }
  return MakeCamera(ctx.file, kkey, PinholeFromCoefficients(ctx, k, d, dkey, dn), width, height,
                    "");
}

// ---------------------------------------------------------------------------------------------
// Kalibr camchain.yaml

Camera ReadKalibrCamera(const YAML::Node& cam, const std::string& name, const YamlCtx& ctx) {
  const std::string p = name.empty() ? "" : name + ".";
  const YAML::Node mn = Require(ctx, cam, name, {"camera_model"});
  const std::string model = mn.IsScalar() ? mn.Scalar() : "";
  const YAML::Node in = Require(ctx, cam, name, {"intrinsics"});
  const YAML::Node rn = Require(ctx, cam, name, {"resolution"});
  const std::vector<double> res = AsDoubleListOfSize(ctx, rn, p + "resolution", 2, "width, height");
  for (double r : res)
    if (!(r >= 1 && r <= 1e6 && r == std::floor(r)))
      throw InputError(ctx.file, At(p + "resolution", rn),
                       "expected positive whole numbers of pixels (at most 1000000)");
  const int width = int(res[0]), height = int(res[1]);
  std::string dist_model = "none";
  if (YAML::Node dm = cam["distortion_model"]; dm && !dm.IsNull()) {
    if (!dm.IsScalar())
      throw InputError(ctx.file, At(p + "distortion_model", dm), "expected a name");
    dist_model = dm.Scalar();
  }
  std::vector<double> dc;
  const YAML::Node dcn = cam["distortion_coeffs"];
  if (dcn && !dcn.IsNull()) dc = AsDoubleList(ctx, dcn, p + "distortion_coeffs");
  auto need_coeffs = [&](std::size_t n, const char* what) {
    if (dc.size() != n)
      throw InputError(ctx.file, At(p + "distortion_coeffs", dcn ? dcn : cam),
                       "expected " + std::to_string(n) + " values (" + what + ") for `" +
                           dist_model + "`, got " + std::to_string(dc.size()));
  };
  auto check_dist = [&](std::initializer_list<const char*> allowed) {
    for (const char* a : allowed)
      if (dist_model == a) return;
    std::string list;
    for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
    throw InputError(ctx.file, At(p + "distortion_model", cam["distortion_model"]),
                     "distortion model `" + dist_model + "` is not supported with camera model `" +
                         model + "` (expected one of: " + list + ")");
  };
  const std::string where = p + "intrinsics";
  if (model == "pinhole") {
    const auto v = AsDoubleListOfSize(ctx, in, where, 4, "fu, fv, pu, pv");
    const Intrinsics3x3 k{v[0], v[1], v[2], v[3]};
    check_dist({"equidistant", "radtan", "none"});
    if (dist_model == "equidistant") {
      need_coeffs(4, "k1, k2, k3, k4");
      return MakeCamera(ctx.file, where, KbFrom(k, dc), width, height, name);
    }
    camera::PinholeRadTan::Params pp;
    if (dist_model == "radtan") {
      need_coeffs(4, "k1, k2, p1, p2");
      pp << k.fx, k.fy, k.cx, k.cy, dc[0], dc[1], dc[2], dc[3], 0;
    } else {
      pp << k.fx, k.fy, k.cx, k.cy, 0, 0, 0, 0, 0;
    }
    return MakeCamera(ctx.file, where, camera::PinholeRadTan(pp), width, height, name);
  }
  if (model == "omni") {
    const auto v = AsDoubleListOfSize(ctx, in, where, 5, "xi, fu, fv, pu, pv");
    check_dist({"radtan", "none"});
    camera::Unified::Params up;
    up << v[1], v[2], v[3], v[4], v[0], 0, 0, 0, 0;
    if (dist_model == "radtan") {
      need_coeffs(4, "k1, k2, p1, p2");
      up.tail<4>() << dc[0], dc[1], dc[2], dc[3];
    }
    return MakeCamera(ctx.file, where, camera::Unified(up), width, height, name);
  }
  if (model == "ds") {
    const auto v = AsDoubleListOfSize(ctx, in, where, 6, "xi, alpha, fu, fv, pu, pv");
    check_dist({"none"});
    camera::DoubleSphere::Params dp;
    dp << v[2], v[3], v[4], v[5], v[0], v[1];
    return MakeCamera(ctx.file, where, camera::DoubleSphere(dp), width, height, name);
  }
  if (model == "eucm") {
    const auto v = AsDoubleListOfSize(ctx, in, where, 6, "alpha, beta, fu, fv, pu, pv");
    check_dist({"none"});
    camera::ExtendedUnified::Params ep;
    ep << v[2], v[3], v[4], v[5], v[0], v[1];
    return MakeCamera(ctx.file, where, camera::ExtendedUnified(ep), width, height, name);
  }
  throw InputError(ctx.file, At(p + "camera_model", mn),
                   "unknown camera model '" + model + "': expected pinhole, omni, ds or eucm");
}

Camera ReadKalibr(const YAML::Node& root, const YamlCtx& ctx, const std::string& wanted) {
  if (root["camera_model"]) return ReadKalibrCamera(root, "", ctx);  // a single camera map
  std::vector<std::string> names;
  for (const auto& kv : root) {
    if (kv.second.IsMap() && kv.second["camera_model"]) names.push_back(kv.first.as<std::string>());
  }
  std::string name = wanted;
  if (name.empty()) name = names.size() == 1 ? names[0] : "cam0";
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    std::string list;
    for (const auto& n : names) list += std::string(list.empty() ? "" : ", ") + n;
    throw InputError(ctx.file, name,
                     "no such camera in the file (cameras: " + (list.empty() ? "none" : list) +
                         "); choose one with --camera NAME");
  }
  return ReadKalibrCamera(root[name], name, ctx);
}

// ---------------------------------------------------------------------------------------------
// ROS camera_info YAML

Camera ReadRos(const YAML::Node& root, const YamlCtx& ctx) {
  const int width = AsPositiveInt(ctx, Require(ctx, root, "", {"image_width"}), "image_width");
  const int height = AsPositiveInt(ctx, Require(ctx, root, "", {"image_height"}), "image_height");
  std::string name;
  if (YAML::Node cn = root["camera_name"]; cn && cn.IsScalar()) name = cn.Scalar();
  const YAML::Node kn = Require(ctx, root, "", {"camera_matrix"});
  const Intrinsics3x3 k =
      FromCameraMatrix(ctx, AsMatrix(ctx, kn, "camera_matrix"), "camera_matrix", kn);
  std::string model = "plumb_bob";  // camera_calibration_parsers' default
  if (YAML::Node mn = root["distortion_model"]; mn && !mn.IsNull()) {
    if (!mn.IsScalar()) throw InputError(ctx.file, At("distortion_model", mn), "expected a name");
    model = mn.Scalar();
  }
  std::vector<double> d;
  const YAML::Node dn = root["distortion_coefficients"];
  if (dn && !dn.IsNull()) d = AsVector(ctx, dn, "distortion_coefficients");
  if (model == "equidistant" || model == "fisheye") {
    if (d.size() != 4)
      throw InputError(
          ctx.file, At("distortion_coefficients", dn ? dn : root),
          "expected 4 coefficients (k1..k4) for `" + model + "`, got " + std::to_string(d.size()));
    return MakeCamera(ctx.file, "camera_matrix", KbFrom(k, d), width, height, name);
  }
  if (model == "plumb_bob" || model == "rational_polynomial") {
    return MakeCamera(ctx.file, "camera_matrix",
                      PinholeFromCoefficients(ctx, k, d, "distortion_coefficients", dn ? dn : root),
                      width, height, name);
  }
  throw InputError(ctx.file, At("distortion_model", root["distortion_model"]),
                   "unknown distortion model '" + model +
                       "': expected plumb_bob, rational_polynomial or equidistant");
}

// ---------------------------------------------------------------------------------------------
// Basalt calibration.json

double JsonNumber(const std::string& file, const nlohmann::json& obj, const std::string& key,
                  const std::string& where) {
  if (!obj.is_object() || !obj.contains(key))
    throw InputError(file, where + "." + key, "missing key `" + key + "`");
  const nlohmann::json& v = obj.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw InputError(file, where + "." + key, "expected a finite number");
  return v.get<double>();
}

Camera ReadBasalt(const std::string& text, const std::string& file, const std::string& wanted) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(file, "byte " + std::to_string(e.byte),
                     std::string("not valid JSON: ") + e.what());
  } catch (const nlohmann::json::exception& e) {  // e.g. a number too large for a double
    throw InputError(file, "", std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("value0") || !j["value0"].is_object())
    throw InputError(file, "value0", "missing key `value0` (Basalt calibration.json)");
  const nlohmann::json& v0 = j["value0"];
  if (!v0.contains("intrinsics") || !v0["intrinsics"].is_array() || v0["intrinsics"].empty())
    throw InputError(file, "value0.intrinsics", "expected a non-empty list of cameras");
  std::size_t index = 0;
  if (!wanted.empty()) {
    std::string digits = wanted.rfind("cam", 0) == 0 ? wanted.substr(3) : wanted;
    if (digits.empty() || !std::all_of(digits.begin(), digits.end(), ::isdigit) ||
        digits.size() > 6)
      throw UsageError("camera '" + wanted +
                       "': Basalt cameras are chosen by index (0, 1, ... or cam0, cam1, ...)");
    index = std::stoul(digits);
  }
  const nlohmann::json& cams = v0["intrinsics"];
  if (index >= cams.size())
    throw InputError(file, "value0.intrinsics",
                     "no camera " + std::to_string(index) + " (the file has " +
                         std::to_string(cams.size()) + ")");
  const std::string where = "value0.intrinsics[" + std::to_string(index) + "]";
  const nlohmann::json& cam = cams[index];
  if (!cam.is_object() || !cam.contains("camera_type") || !cam["camera_type"].is_string())
    throw InputError(file, where + ".camera_type", "missing camera type");
  if (!cam.contains("intrinsics") || !cam["intrinsics"].is_object())
    throw InputError(file, where + ".intrinsics", "expected an object of named parameters");
  const std::string type = cam["camera_type"].get<std::string>();
  const nlohmann::json& in = cam["intrinsics"];
  const std::string iw = where + ".intrinsics";
  auto num = [&](const char* key) { return JsonNumber(file, in, key, iw); };

  if (!v0.contains("resolution") || !v0["resolution"].is_array() ||
      v0["resolution"].size() <= index)
    throw InputError(file, "value0.resolution",
                     "expected a [width, height] for camera " + std::to_string(index));
  const nlohmann::json& res = v0["resolution"][index];
  const std::string rw = "value0.resolution[" + std::to_string(index) + "]";
  if (!res.is_array() || res.size() != 2 || !res[0].is_number_integer() ||
      !res[1].is_number_integer() || res[0].get<long long>() < 1 || res[1].get<long long>() < 1 ||
      res[0].get<long long>() > 1000000 || res[1].get<long long>() > 1000000)
    throw InputError(file, rw, "expected [width, height] as positive whole numbers");
  const int width = res[0].get<int>(), height = res[1].get<int>();
  const std::string name = "cam" + std::to_string(index);

  const double fx = num("fx"), fy = num("fy"), cx = num("cx"), cy = num("cy");
  if (type == "kb4") {
    camera::KannalaBrandt::Params p;
    p << fx, fy, cx, cy, num("k1"), num("k2"), num("k3"), num("k4");
    return MakeCamera(file, iw, camera::KannalaBrandt(p), width, height, name);
  }
  if (type == "ds") {
    camera::DoubleSphere::Params p;
    p << fx, fy, cx, cy, num("xi"), num("alpha");
    return MakeCamera(file, iw, camera::DoubleSphere(p), width, height, name);
  }
  if (type == "eucm") {
    camera::ExtendedUnified::Params p;
    p << fx, fy, cx, cy, num("alpha"), num("beta");
    return MakeCamera(file, iw, camera::ExtendedUnified(p), width, height, name);
  }
  if (type == "ucm") {
    // Basalt: u = fx x / (alpha d + (1 - alpha) z) + cx  ==  Mei with xi = alpha / (1 - alpha)
    // and focal fx / (1 - alpha).
    const double alpha = num("alpha");
    if (!(alpha >= 0 && alpha < 1))
      throw InputError(file, iw + ".alpha", "expected alpha in [0, 1) for the ucm model");
    camera::Unified::Params p;
    p << fx / (1 - alpha), fy / (1 - alpha), cx, cy, alpha / (1 - alpha), 0, 0, 0, 0;
    return MakeCamera(file, iw, camera::Unified(p), width, height, name);
  }
  if (type == "pinhole") {
    camera::PinholeRadTan::Params p;
    p << fx, fy, cx, cy, 0, 0, 0, 0, 0;
    return MakeCamera(file, iw, camera::PinholeRadTan(p), width, height, name);
  }
  throw InputError(
      file, where + ".camera_type",
      "camera type '" + type + "' is not supported (expected kb4, ds, eucm, ucm or pinhole)");
}

// ---------------------------------------------------------------------------------------------
// OCamCalib calib_results.txt: comment lines start with '#'; the numbers come in a fixed order.

struct Token {
  std::string text;
  int line;
};

Camera ReadOCamCalib(const std::string& text, const std::string& file) {
  std::vector<Token> tokens;
  std::istringstream lines(text);
  std::string line;
  int line_no = 0;
  while (std::getline(lines, line)) {
    ++line_no;
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream words(line);
    std::string w;
    while (words >> w) tokens.push_back({w, line_no});
  }
  std::size_t pos = 0;
  auto next = [&](const std::string& what) {
    if (pos >= tokens.size())
      throw InputError(file, "line " + std::to_string(line_no),
                       "file ends early: expected " + what);
    const Token& t = tokens[pos++];
    double v = 0;
    if (!internal::ParseFiniteDouble(t.text, &v))
      throw InputError(file, "line " + std::to_string(t.line),
                       "expected a finite number (" + what + "), got '" + t.text + "'");
    return std::make_pair(v, t.line);
  };
  auto poly = [&](const std::string& what) {
    const auto [n, l] = next("the length of " + what);
    if (!(n >= 1 && n <= 64 && n == std::floor(n)))
      throw InputError(file, "line " + std::to_string(l),
                       "expected the number of coefficients of " + what + " (1 to 64)");
    std::vector<double> c;
    for (int i = 0; i < int(n); ++i) c.push_back(next(what + " coefficient").first);
    return c;
  };
  camera::Scaramuzza::Params p;
  p.pol = poly("pol");
  p.invpol = poly("invpol");
  const double xc = next("centre row xc").first;
  const double yc = next("centre column yc").first;
  p.c = next("affine c").first;
  p.d = next("affine d").first;
  p.e = next("affine e").first;
  const auto [h, hl] = next("image height");
  const auto [w, wl] = next("image width");
  if (!(h >= 1 && h <= 1e6 && h == std::floor(h)) || !(w >= 1 && w <= 1e6 && w == std::floor(w)))
    throw InputError(file, "line " + std::to_string(hl),
                     "expected the image height and width as positive whole numbers");
  if (pos != tokens.size())
    throw InputError(file, "line " + std::to_string(tokens[pos].line),
                     "unexpected value '" + tokens[pos].text + "' after the image size");
  p.cx = yc;  // OCamCalib: (row, column); optikin: (u = column, v = row)
  p.cy = xc;
  p.rho_max = camera::Scaramuzza::CornerRadius(p, int(w), int(h));
  return MakeCamera(file, "pol", camera::Scaramuzza(p), int(w), int(h), "");
}

// ---------------------------------------------------------------------------------------------

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         std::equal(suffix.rbegin(), suffix.rend(), s.rbegin(),
                    [](char a, char b) { return std::tolower(a) == std::tolower(b); });
}

CameraFormat DetectYaml(const YAML::Node& root, const std::string& file) {
  if (root["camera_model"]) return CameraFormat::kKalibr;
  for (const auto& kv : root)
    if (kv.second.IsMap() && kv.second["camera_model"]) return CameraFormat::kKalibr;
  std::string key;
  if (const auto k = FindKey(root, {"camera_matrix", "Camera_Matrix"}, &key)) {
    if (k->Tag().find("opencv-matrix") != std::string::npos || (*k)["dt"] || key == "Camera_Matrix")
      return CameraFormat::kOpenCv;
    return CameraFormat::kRos;
  }
  throw InputError(file, "",
                   "cannot tell the calibration format: expected an OpenCV file (camera_matrix), a "
                   "Kalibr camchain (cam0.camera_model) or a ROS camera_info (camera_matrix, "
                   "distortion_model); name it with --format");
}

bool LooksLikeJson(const std::string& text) {
  const std::size_t i = text.find_first_not_of(" \t\r\n");
  return i != std::string::npos && text[i] == '{';
}

bool LooksLikeOCam(const std::string& text) {
  return text.find("#polynomial coefficients") != std::string::npos;
}

}  // namespace

namespace {
// The formats told apart without parsing YAML: Basalt (JSON) and OCamCalib (text).
std::optional<CameraFormat> DetectNonYaml(const std::string& text, const std::string& name) {
  if (EndsWith(name, ".json") || LooksLikeJson(text)) return CameraFormat::kBasalt;
  if (LooksLikeOCam(text) || EndsWith(name, ".txt")) return CameraFormat::kOCamCalib;
  return std::nullopt;
}
}  // namespace

CameraFormat DetectCameraFormat(const std::string& text, const std::string& source_name) {
  if (const auto f = DetectNonYaml(text, source_name)) return *f;
  return DetectYaml(LoadYaml(text, source_name), source_name);
}

namespace {
Camera ReadCameraUnguarded(const std::string& text, const std::string& source_name,
                           const CameraReadOptions& options, CameraFormat* format_read) {
  CameraFormat format = options.format;
  if (format == CameraFormat::kAuto) format = DetectNonYaml(text, source_name).value_or(format);
  if (format_read) *format_read = format;
  if (format == CameraFormat::kBasalt) return ReadBasalt(text, source_name, options.camera_name);
  if (format == CameraFormat::kOCamCalib) return ReadOCamCalib(text, source_name);

  const YAML::Node root = LoadYaml(text, source_name);
  if (format == CameraFormat::kAuto) format = DetectYaml(root, source_name);
  if (format_read) *format_read = format;
  const YamlCtx ctx{source_name};
  switch (format) {
    case CameraFormat::kOpenCv:
      return ReadOpenCv(root, ctx);
    case CameraFormat::kKalibr:
      return ReadKalibr(root, ctx, options.camera_name);
    case CameraFormat::kRos:
      return ReadRos(root, ctx);
    default:
      break;
  }
  throw Error(ErrorCode::kInternal, "ReadCameraFromString: unhandled format");
}
}  // namespace

Camera ReadCameraFromString(const std::string& text, const std::string& source_name,
                            const CameraReadOptions& options, CameraFormat* format_read) {
  try {
    return internal::GuardYaml(
        source_name, [&] { return ReadCameraUnguarded(text, source_name, options, format_read); });
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source_name, "", std::string("unexpected JSON structure: ") + e.what());
  }
}

Camera ReadCamera(const std::string& path, const CameraReadOptions& options,
                  CameraFormat* format_read) {
  return ReadCameraFromString(internal::ReadFile(path), path, options, format_read);
}

// ---------------------------------------------------------------------------------------------
// Writers

namespace {

using internal::FormatDouble;
using internal::FormatList;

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

std::vector<double> KVector(double fx, double fy, double cx, double cy) {
  return {fx, 0, cx, 0, fy, cy, 0, 0, 1};
}

std::string WriteOpenCv(const Camera& cam) {
  std::string s = "%YAML:1.0\n---\n";
  s += "image_width: " + std::to_string(cam.width()) + "\n";
  s += "image_height: " + std::to_string(cam.height()) + "\n";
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
  return s;
}

std::string RosMatrix(const std::string& key, int rows, int cols, const std::vector<double>& d) {
  return key + ":\n  rows: " + std::to_string(rows) + "\n  cols: " + std::to_string(cols) +
         "\n  data: " + FormatList(d) + "\n";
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
  s += RosMatrix("camera_matrix", 3, 3, KVector(fx, fy, cx, cy));
  s += "distortion_model: " + model + "\n";
  s += RosMatrix("distortion_coefficients", 1, int(d.size()), d);
  s += RosMatrix("rectification_matrix", 3, 3, {1, 0, 0, 0, 1, 0, 0, 0, 1});
  s += RosMatrix("projection_matrix", 3, 4, {fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0});
  return s;
}

}  // namespace

std::string WriteCameraToString(const Camera& camera, CameraFormat format) {
  switch (format) {
    case CameraFormat::kOpenCv:
      return WriteOpenCv(camera);
    case CameraFormat::kKalibr:
      return WriteKalibr(camera);
    case CameraFormat::kRos:
      return WriteRos(camera);
    default:
      break;
  }
  throw UnsupportedError(std::string("writing the ") + CameraFormatName(format) +
                         " format is not supported (write opencv, kalibr or ros)");
}

void WriteCamera(const Camera& camera, const std::string& path, CameraFormat format) {
  internal::WriteFileAtomic(path, WriteCameraToString(camera, format));
}

}  // namespace optikin::io
