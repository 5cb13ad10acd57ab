// Camera files: which format a file is, and reading or writing it through that format's code
// (camera_formats.h).
#include "optikin/io/camera_io.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <nlohmann/json.hpp>
#include <optional>

#include "camera_formats.h"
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

using internal::FindKey;
using internal::LoadYaml;
using internal::YamlCtx;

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
  if (format == CameraFormat::kBasalt)
    return internal::ReadBasalt(text, source_name, options.camera_name);
  if (format == CameraFormat::kOCamCalib) return internal::ReadOCamCalib(text, source_name);

  const YAML::Node root = LoadYaml(text, source_name);
  if (format == CameraFormat::kAuto) format = DetectYaml(root, source_name);
  if (format_read) *format_read = format;
  const YamlCtx ctx{source_name};
  Camera cam;
  switch (format) {
    case CameraFormat::kOpenCv:
      cam = internal::ReadOpenCv(root, ctx);
      internal::ReadResponse(ctx, root, "response", &cam);
      return cam;
    case CameraFormat::kKalibr: {
      cam = internal::ReadKalibr(root, ctx, options.camera_name);
      const bool single = bool(root["camera_model"]);  // one camera's map, not a camchain
      internal::ReadResponse(ctx, single ? root : root[cam.name()],
                             single ? "response" : cam.name() + ".response", &cam);
      return cam;
    }
    case CameraFormat::kRos:
      cam = internal::ReadRos(root, ctx);
      internal::ReadResponse(ctx, root, "response", &cam);
      return cam;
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

std::string WriteCameraToString(const Camera& camera, CameraFormat format) {
  switch (format) {
    case CameraFormat::kOpenCv:
      return internal::WriteOpenCv(camera);
    case CameraFormat::kKalibr:
      return internal::WriteKalibr(camera);
    case CameraFormat::kRos:
      return internal::WriteRos(camera);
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
