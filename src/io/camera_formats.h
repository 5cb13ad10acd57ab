// The camera file formats' readers and writers, private to the io layer (camera_io.cc picks
// one by the file's content or --format; docs/camera-formats.md lists every key).
#pragma once

#include <string>

#include "optikin/camera/camera.h"
#include "yaml_util.h"

namespace optikin::io::internal {

// A Camera, its constructor's complaints as an InputError naming `file` and `where`.
camera::Camera MakeCamera(const std::string& file, const std::string& where, camera::Model model,
                          int width, int height, const std::string& name);

// The camera's optional `response` (linear, srgb, gamma G) from map `node`, named `key` in
// errors; nothing when absent (docs/camera-formats.md, "The response").
void ReadResponse(const YamlCtx& ctx, const YAML::Node& node, const std::string& key,
                  camera::Camera* cam);

// YAML formats (camera_read_yaml.cc). `wanted`: the camchain's camera name ("" for the first).
camera::Camera ReadOpenCv(const YAML::Node& root, const YamlCtx& ctx);
camera::Camera ReadKalibr(const YAML::Node& root, const YamlCtx& ctx, const std::string& wanted);
camera::Camera ReadRos(const YAML::Node& root, const YamlCtx& ctx);

// Basalt's JSON and OCamCalib's text (camera_read_text.cc).
camera::Camera ReadBasalt(const std::string& text, const std::string& file,
                          const std::string& wanted);
camera::Camera ReadOCamCalib(const std::string& text, const std::string& file);

// Writers (camera_write.cc); each throws UnsupportedError for a model its format cannot hold.
std::string WriteOpenCv(const camera::Camera& cam);
std::string WriteKalibr(const camera::Camera& cam);
std::string WriteRos(const camera::Camera& cam);

}  // namespace optikin::io::internal
