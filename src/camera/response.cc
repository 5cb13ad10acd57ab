#include "optikin/camera/response.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace optikin::camera {

std::string ResponseName(const Response& r) {
  switch (r.curve) {
    case Response::Curve::kLinear:
      return "linear";
    case Response::Curve::kSrgb:
      return "srgb";
    case Response::Curve::kGamma:
      break;
  }
  char b[32];
  std::snprintf(b, sizeof b, "gamma %g", r.gamma);
  return b;
}

Response ParseResponse(const std::string& text) {
  std::string t;
  for (const char c : text) t += char(std::tolower(static_cast<unsigned char>(c)));
  const auto first = t.find_first_not_of(" \t"), last = t.find_last_not_of(" \t");
  t = first == std::string::npos ? "" : t.substr(first, last - first + 1);
  Response r;
  r.specified = true;
  if (t == "linear") {
    r.curve = Response::Curve::kLinear;
    return r;
  }
  if (t == "srgb") {
    r.curve = Response::Curve::kSrgb;
    return r;
  }
  if (t.rfind("gamma", 0) == 0 && t.size() > 5 && (t[5] == ' ' || t[5] == ':')) {
    const std::string g = t.substr(6);
    char* end = nullptr;
    const double v = std::strtod(g.c_str(), &end);
    const char* rest = end;
    const bool whole = !g.empty() && rest && std::all_of(rest, g.c_str() + g.size(), [](char c) {
      return c == ' ' || c == '\t';
    });
    if (whole && v >= 1 && v <= 4) {
      r.curve = Response::Curve::kGamma;
      r.gamma = v;
      return r;
    }
  }
  throw std::invalid_argument("expected `linear`, `srgb` or `gamma G` with G from 1 to 4, got `" +
                              text + "`");
}

}  // namespace optikin::camera
