// `optikin camera info`, `optikin camera convert` (and `optikin camera response`,
// response_command.cc).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "optikin/core/error.h"
#include "optikin/core/types.h"
#include "optikin/io/camera_io.h"

namespace optikin::tools {
namespace {

struct InfoArgs {
  std::string file;
  std::string format = "auto";
  std::string camera;
  bool json = false;
};

struct ConvertArgs {
  std::string in, out;
  std::string format = "auto";
  std::string to;
  std::string camera;
};

std::string Deg(double rad, int precision = 1) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f deg", precision, RadToDeg(rad));
  return buf;
}

void RunInfo(const InfoArgs& a) {
  io::CameraReadOptions opt;
  opt.format = io::ParseCameraFormat(a.format);
  opt.camera_name = a.camera;
  io::CameraFormat format_read = io::CameraFormat::kAuto;
  const camera::Camera cam = io::ReadCamera(a.file, opt, &format_read);
  const std::string format_name = io::CameraFormatName(format_read);
  const camera::FieldOfView fov = camera::ComputeFieldOfView(cam);
  const auto params = camera::NamedParameters(cam.model());
  if (a.json) {
    nlohmann::json j;
    j["file"] = a.file;
    j["format"] = format_name;
    j["model"] = cam.model_name();
    j["name"] = cam.name();
    j["width"] = cam.width();
    j["height"] = cam.height();
    j["response"] = camera::ResponseName(cam.response());
    j["response_from_file"] = cam.response().specified;
    nlohmann::json p = nlohmann::json::object();
    for (const auto& [k, v] : params) p[k] = v;
    j["parameters"] = p;
    j["field_of_view_deg"] = {{"max", 2 * RadToDeg(fov.max_angle_rad)},
                              {"horizontal", RadToDeg(fov.horizontal_rad)},
                              {"vertical", RadToDeg(fov.vertical_rad)}};
    j["max_angle_off_axis_deg"] = RadToDeg(fov.max_angle_rad);
    j["valid_fraction"] = fov.valid_fraction;
    j["valid_region_px"] = {{"u_min", fov.valid_u_min},
                            {"u_max", fov.valid_u_max},
                            {"v_min", fov.valid_v_min},
                            {"v_max", fov.valid_v_max}};
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << "file:           " << a.file << " (" << format_name << ")\n";
  if (!cam.name().empty()) std::cout << "camera:         " << cam.name() << "\n";
  std::cout << "model:          " << cam.model_name() << "\n";
  std::cout << "image:          " << cam.width() << " x " << cam.height() << " px\n";
  std::cout << "response:       " << camera::ResponseName(cam.response())
            << (cam.response().specified ? "\n"
                                         : " (not in the file: a log's commands estimate it from "
                                           "its frames, `optikin camera response LOG`)\n");
  std::cout << "parameters:\n";
  for (const auto& [k, v] : params) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "  %-8s %.10g\n", k.c_str(), v);
    std::cout << buf;
  }
  std::cout << "field of view:  " << Deg(2 * fov.max_angle_rad)
            << " (twice the largest angle off axis, " << Deg(fov.max_angle_rad) << ")\n";
  std::cout << "  horizontal:   " << Deg(fov.horizontal_rad) << " along the centre row\n";
  std::cout << "  vertical:     " << Deg(fov.vertical_rad) << " along the centre column\n";
  char buf[128];
  std::snprintf(buf, sizeof(buf), "%.1f%% of the pixels; u %d..%d, v %d..%d px\n",
                100 * fov.valid_fraction, fov.valid_u_min, fov.valid_u_max, fov.valid_v_min,
                fov.valid_v_max);
  std::cout << "valid region:   " << buf;
}

void RunConvert(const ConvertArgs& a) {
  io::CameraReadOptions opt;
  opt.format = io::ParseCameraFormat(a.format);
  opt.camera_name = a.camera;
  const io::CameraFormat to = io::ParseCameraFormat(a.to);
  if (to == io::CameraFormat::kAuto) throw UsageError("--to needs a format: opencv, kalibr or ros");
  const camera::Camera cam = io::ReadCamera(a.in, opt);
  io::WriteCamera(cam, a.out, to);
  std::cerr << "wrote " << a.out << " (" << io::CameraFormatName(to) << ", " << cam.model_name()
            << ")\n";
}

}  // namespace

void RegisterCameraCommands(CLI::App& app) {
  CLI::App* cam =
      app.add_subcommand("camera", "Read, inspect and convert camera calibration files");
  cam->require_subcommand(1);

  auto info = std::make_shared<InfoArgs>();
  CLI::App* i =
      cam->add_subcommand("info", "Model, parameters, field of view and valid image region");
  i->add_option("file", info->file, "Calibration file (OpenCV, Kalibr, ROS, Basalt, OCamCalib)")
      ->required();
  i->add_option("--format", info->format, "auto|opencv|kalibr|ros|basalt|ocamcalib")
      ->capture_default_str();
  i->add_option("--camera", info->camera, "Camera of a multi-camera file (Kalibr cam0, ...)");
  i->add_flag("--json", info->json, "Print one JSON object instead of text");
  i->callback([info] { RunInfo(*info); });

  auto conv = std::make_shared<ConvertArgs>();
  CLI::App* c = cam->add_subcommand("convert", "Convert a calibration file to another format");
  c->add_option("in", conv->in, "Input calibration file")->required();
  c->add_option("out", conv->out, "Output file")->required();
  c->add_option("--to", conv->to, "Output format: opencv|kalibr|ros")->required();
  c->add_option("--format", conv->format, "Input format: auto|opencv|kalibr|ros|basalt|ocamcalib")
      ->capture_default_str();
  c->add_option("--camera", conv->camera, "Camera of a multi-camera input file");
  c->callback([conv] { RunConvert(*conv); });

  AddCameraResponseCommand(cam);
}

}  // namespace optikin::tools
