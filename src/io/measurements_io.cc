#include "optikin/io/measurements_io.h"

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

namespace {

measure::FrameMeasurements ParseFrame(const std::string& path, int n, const std::string& line) {
  auto vec = [&](const json& j, const char* key, int size) {
    const json& a = j.at(key);
    if (!a.is_array() || int(a.size()) != size)
      throw InputError(path, "line " + std::to_string(n) + ": " + key,
                       "expected an array of " + std::to_string(size) + " numbers");
    std::vector<double> v;
    for (const json& x : a) v.push_back(x.get<double>());
    return v;
  };
  try {
    const json j = json::parse(line);
    measure::FrameMeasurements f;
    f.timestamp_ns = j.at("timestamp_ns").get<TimestampNs>();
    f.prev_timestamp_ns = j.value("prev_timestamp_ns", TimestampNs(0));
    for (const json& e : j.at("measurements")) {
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
            path, "line " + std::to_string(n) + ": type",
            "expected tag_corner, colour_marker, correction_marker or flow, got '" + type + "'");
      m.link_name = e.at("link").get<std::string>();
      m.id = e.at("id").get<std::string>();
      const auto p = vec(e, "pixel", 2), b = vec(e, "bearing", 3), c = vec(e, "cov_tangent", 4);
      m.pixel = Vec2d(p[0], p[1]);
      m.obs.bearing = Vec3d(b[0], b[1], b[2]);
      m.obs.tangent_basis = camera::TangentBasis(m.obs.bearing);
      m.obs.cov_tangent << c[0], c[1], c[2], c[3];
      if (e.contains("pixel_prev")) {
        const auto pp = vec(e, "pixel_prev", 2), bp = vec(e, "bearing_prev", 3);
        m.pixel_prev = Vec2d(pp[0], pp[1]);
        m.bearing_prev = Vec3d(bp[0], bp[1], bp[2]);
      }
      if (e.contains("wheel_angle")) {
        m.wheel_angle = e.at("wheel_angle").get<double>();
        m.wheel_angle_sigma = e.value("wheel_angle_sigma", 0.0);
      }
      f.measurements.push_back(std::move(m));
    }
    return f;
  } catch (const json::exception& e) {
    throw InputError(path, "line " + std::to_string(n),
                     std::string("expected a frame object: ") + e.what());
  }
}

}  // namespace

MeasurementsReader::MeasurementsReader(const std::string& path) : path_(path), in_(path) {
  if (!in_) throw IoError("cannot read " + path);
}

bool MeasurementsReader::Next(measure::FrameMeasurements* frame) {
  std::string line;
  while (std::getline(in_, line)) {
    ++line_;
    if (line.empty()) continue;
    *frame = ParseFrame(path_, line_, line);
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
