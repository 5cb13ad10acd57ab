// The YAML calibration files: OpenCV FileStorage, Kalibr camchains, ROS camera_info.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <stdexcept>

#include "camera_formats.h"
#include "optikin/core/error.h"

namespace optikin::io::internal {

using camera::Camera;

Camera MakeCamera(const std::string& file, const std::string& where, camera::Model model, int width,
                  int height, const std::string& name) {
  try {
    return Camera(std::move(model), width, height, name);
  } catch (const std::invalid_argument& e) {
    throw InputError(file, where, e.what());
  }
}

void ReadResponse(const YamlCtx& ctx, const YAML::Node& node, const std::string& key, Camera* cam) {
  if (!node.IsMap()) return;
  const YAML::Node r = node["response"];
  if (!r) return;
  try {
    cam->set_response(camera::ParseResponse(AsString(ctx, r, key)));
  } catch (const std::invalid_argument& e) {
    throw InputError(ctx.file, At(key, r), e.what());
  }
}

namespace {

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

}  // namespace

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

namespace {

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

}  // namespace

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

}  // namespace optikin::io::internal
