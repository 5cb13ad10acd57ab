#include "optikin/io/measurements_io.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "optikin/core/error.h"

namespace optikin::io {

using nlohmann::json;

std::string MeasurementsToJsonLine(const measure::FrameMeasurements& frame) {
  json ms = json::array();
  for (const measure::Measurement& m : frame.measurements) {
    const Mat2d& c = m.obs.cov_tangent;
    json j = {{"type", measure::TypeName(m.type)},
              {"link", m.link_name},
              {"id", m.id},
              {"pixel", {m.pixel[0], m.pixel[1]}},
              {"bearing", {m.obs.bearing[0], m.obs.bearing[1], m.obs.bearing[2]}},
              {"cov_tangent", {c(0, 0), c(0, 1), c(1, 0), c(1, 1)}}};
    for (const auto& [key, x] :
         {std::pair<const char*, const Mat2d&>{"cov_tangent_next", m.cov_tangent_next},
          {"cov_tangent_opposite", m.cov_tangent_opposite}})
      if (!x.isZero(0)) j[key] = {x(0, 0), x(0, 1), x(1, 0), x(1, 1)};
    if (m.type == measure::MeasurementType::kFlow) {
      j["pixel_prev"] = {m.pixel_prev[0], m.pixel_prev[1]};
      j["bearing_prev"] = {m.bearing_prev[0], m.bearing_prev[1], m.bearing_prev[2]};
    }
    if (m.type == measure::MeasurementType::kCorrectionMarker) {
      j["wheel_angle"] = m.wheel_angle;
      j["wheel_angle_sigma"] = m.wheel_angle_sigma;
    }
    ms.push_back(std::move(j));
  }
  json out = {{"timestamp_ns", frame.timestamp_ns}};
  if (frame.prev_timestamp_ns != 0) out["prev_timestamp_ns"] = frame.prev_timestamp_ns;
  out["measurements"] = std::move(ms);
  return out.dump();
}

MeasurementsWriter::MeasurementsWriter(const std::string& path)
    : path_(path), out_(path + ".partial", std::ios::trunc) {
  if (!out_) throw IoError("cannot write " + path + ".partial");
}

MeasurementsWriter::~MeasurementsWriter() = default;

void MeasurementsWriter::Append(const measure::FrameMeasurements& frame) {
  out_ << MeasurementsToJsonLine(frame) << '\n';
  if (!out_) throw IoError("cannot write " + path_ + ".partial (disk full?)");
}

void MeasurementsWriter::Close() {
  if (closed_) return;
  out_.close();
  if (!out_ || std::rename((path_ + ".partial").c_str(), path_.c_str()) != 0)
    throw IoError("cannot write " + path_);
  closed_ = true;
}

measure::FrameMeasurements ParseMeasurementsLine(const std::string& line, const std::string& path,
                                                 int n) {
  const std::string at = "line " + std::to_string(n);
  auto number = [&](const json& x, const std::string& key) {
    if (!x.is_number())
      throw InputError(path, at + ": " + key, "expected a number, got " + x.dump());
    const double v = x.get<double>();
    if (!std::isfinite(v)) throw InputError(path, at + ": " + key, "expected a finite number");
    return v;
  };
  auto vec = [&](const json& j, const char* key, int size) {
    const json& a = j.at(key);
    if (!a.is_array() || int(a.size()) != size)
      throw InputError(path, at + ": " + key,
                       "expected an array of " + std::to_string(size) + " numbers");
    std::vector<double> v;
    for (const json& x : a) v.push_back(number(x, key));
    return v;
  };
  auto bearing = [&](const json& j, const char* key) {
    const auto b = vec(j, key, 3);
    const Vec3d v(b[0], b[1], b[2]);
    // A unit vector as written; anything far from one is not a bearing (a pixel, a typo).
    if (!(std::abs(v.norm() - 1.0) < 1e-3))
      throw InputError(path, at + ": " + key,
                       "expected a unit vector, got one of length " + std::to_string(v.norm()));
    return Vec3d(v.normalized());
  };
  try {
    const json j = json::parse(line);
    if (!j.is_object()) throw InputError(path, at, "expected a frame object, got " + j.dump());
    measure::FrameMeasurements f;
    auto stamp = [&](const char* key) {
      const json& x = j.at(key);
      if (!x.is_number_integer() ||
          (x.is_number_unsigned() && x.get<std::uint64_t>() > std::uint64_t(INT64_MAX)))
        throw InputError(path, at + ": " + key,
                         "expected a time stamp in integer nanoseconds, got " + x.dump());
      return x.get<TimestampNs>();
    };
    f.timestamp_ns = stamp("timestamp_ns");
    f.prev_timestamp_ns = j.contains("prev_timestamp_ns") ? stamp("prev_timestamp_ns") : 0;
    const json& list = j.at("measurements");
    if (!list.is_array()) throw InputError(path, at + ": measurements", "expected an array");
    for (const json& e : list) {
      if (!e.is_object())
        throw InputError(path, at + ": measurements", "expected measurement objects");
      measure::Measurement m;
      const std::string type = e.at("type").get<std::string>();
      bool known = false;
      for (auto t : {measure::MeasurementType::kTagCorner, measure::MeasurementType::kColourMarker,
                     measure::MeasurementType::kCorrectionMarker, measure::MeasurementType::kFlow})
        if (type == measure::TypeName(t)) {
          m.type = t;
          known = true;
        }
      if (!known)
        throw InputError(
            path, at + ": type",
            "expected tag_corner, colour_marker, correction_marker or flow, got '" + type + "'");
      m.link_name = e.at("link").get<std::string>();
      m.id = e.at("id").get<std::string>();
      const auto p = vec(e, "pixel", 2), c = vec(e, "cov_tangent", 4);
      m.pixel = Vec2d(p[0], p[1]);
      m.obs.bearing = bearing(e, "bearing");
      m.obs.tangent_basis = camera::TangentBasis(m.obs.bearing);
      m.obs.cov_tangent << c[0], c[1], c[2], c[3];
      // Symmetric and positive definite, or it cannot whiten a residual.
      const double det = c[0] * c[3] - c[1] * c[2];
      if (!(c[0] > 0 && c[3] > 0 && det > 0) ||
          std::abs(c[1] - c[2]) > 1e-9 * (std::abs(c[1]) + std::abs(c[2]) + c[0] + c[3]))
        throw InputError(path, at + ": cov_tangent",
                         "expected a symmetric positive-definite 2x2 covariance");
      for (const auto& [key, out] :
           {std::pair<const char*, Mat2d*>{"cov_tangent_next", &m.cov_tangent_next},
            {"cov_tangent_opposite", &m.cov_tangent_opposite}}) {
        if (!e.contains(key)) continue;
        if (m.type != measure::MeasurementType::kTagCorner)
          throw InputError(path, at + ": " + key,
                           std::string("only tag corners are correlated with other corners, "
                                       "this is a ") +
                               type);
        const auto x = vec(e, key, 4);
        *out << x[0], x[1], x[2], x[3];
      }
      if (e.contains("pixel_prev")) {
        const auto pp = vec(e, "pixel_prev", 2);
        m.pixel_prev = Vec2d(pp[0], pp[1]);
        m.bearing_prev = bearing(e, "bearing_prev");
      }
      if (e.contains("wheel_angle")) {
        m.wheel_angle = number(e.at("wheel_angle"), "wheel_angle");
        m.wheel_angle_sigma = e.contains("wheel_angle_sigma")
                                  ? number(e.at("wheel_angle_sigma"), "wheel_angle_sigma")
                                  : 0.0;
        if (m.wheel_angle_sigma < 0)
          throw InputError(path, at + ": wheel_angle_sigma", "expected a standard deviation >= 0");
      }
      f.measurements.push_back(std::move(m));
    }
    return f;
  } catch (const json::exception& e) {
    throw InputError(path, at, std::string("expected a frame object: ") + e.what());
  }
}

MeasurementsReader::MeasurementsReader(const std::string& path) : path_(path), in_(path) {
  if (!in_) throw IoError("cannot read " + path);
}

bool MeasurementsReader::Next(measure::FrameMeasurements* frame) {
  std::string line;
  while (std::getline(in_, line)) {
    ++line_;
    if (line.empty()) continue;
    try {
      *frame = ParseMeasurementsLine(line, path_, line_);
    } catch (const InputError&) {
      // A last line without its line end was cut short (a run killed mid-write, a .partial
      // file): the frames before it stand.
      if (!in_.eof()) throw;
      warnings_.push_back(path_ + ": line " + std::to_string(line_) +
                          " has no line end: the file was cut short there; that line is ignored");
      return false;
    }
    return true;
  }
  return false;
}

std::vector<measure::FrameMeasurements> ReadMeasurements(const std::string& path) {
  MeasurementsReader reader(path);
  std::vector<measure::FrameMeasurements> out;
  measure::FrameMeasurements f;
  while (reader.Next(&f)) out.push_back(std::move(f));
  return out;
}

}  // namespace optikin::io
