// Basalt's calibration.json and OCamCalib's calib_results.txt.
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "camera_formats.h"
#include "optikin/core/error.h"
#include "text.h"

namespace optikin::io::internal {

using camera::Camera;

// ---------------------------------------------------------------------------------------------
// Basalt calibration.json

namespace {

double JsonNumber(const std::string& file, const nlohmann::json& obj, const std::string& key,
                  const std::string& where) {
  if (!obj.is_object() || !obj.contains(key))
    throw InputError(file, where + "." + key, "missing key `" + key + "`");
  const nlohmann::json& v = obj.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw InputError(file, where + "." + key, "expected a finite number");
  return v.get<double>();
}

}  // namespace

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

namespace {

struct Token {
  std::string text;
  int line;
};

}  // namespace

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

}  // namespace optikin::io::internal
