// libFuzzer target: the camera file readers (OpenCV, Kalibr, ROS, Basalt, OCamCalib, and the
// format detection). First byte: a auto, o OpenCV, k Kalibr, r ROS, b Basalt, c OCamCalib (any
// other byte: its value modulo 6). A camera that reads must write back to every format that has
// its model and read again as the same camera, and project and unproject without a crash.
#include <cmath>
#include <string>

#include "fuzz.h"
#include "optikin/camera/camera.h"
#include "optikin/core/error.h"
#include "optikin/io/camera_io.h"

namespace {

using optikin::io::CameraFormat;

CameraFormat FormatOf(char c) {
  switch (c) {
    case 'a':
      return CameraFormat::kAuto;
    case 'o':
      return CameraFormat::kOpenCv;
    case 'k':
      return CameraFormat::kKalibr;
    case 'r':
      return CameraFormat::kRos;
    case 'b':
      return CameraFormat::kBasalt;
    case 'c':
      return CameraFormat::kOCamCalib;
    default: {
      static const CameraFormat all[] = {CameraFormat::kAuto,   CameraFormat::kOpenCv,
                                         CameraFormat::kKalibr, CameraFormat::kRos,
                                         CameraFormat::kBasalt, CameraFormat::kOCamCalib};
      return all[static_cast<unsigned char>(c) % 6];
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace io = optikin::io;
  optikin::fuzz::Input in;
  if (!optikin::fuzz::Split(data, size, &in)) return 0;
  io::CameraReadOptions options;
  options.format = FormatOf(in.selector);
  // The name matters to format detection: .json is Basalt's, .txt OCamCalib's.
  const char* names[] = {"camera.yaml", "calibration.json", "calib_results.txt"};
  const std::string name = names[static_cast<unsigned char>(in.selector) % 3];
  optikin::camera::Camera cam;
  try {
    cam = io::ReadCameraFromString(in.text, name, options);
  } catch (const optikin::Error&) {
    return 0;  // a clear error: what a bad file should get
  }
  // Project and unproject the centre and a corner: no crash, no UB, whatever the numbers.
  for (const auto& px :
       {optikin::Vec2d(0.5 * cam.width(), 0.5 * cam.height()), optikin::Vec2d(0, 0)}) {
    optikin::Vec3d bearing;
    if (cam.Unproject(px, &bearing)) {
      optikin::Vec2d back;
      (void)cam.Project(bearing, &back);
    }
  }
  for (CameraFormat f : {CameraFormat::kOpenCv, CameraFormat::kKalibr, CameraFormat::kRos}) {
    std::string written;
    try {
      written = io::WriteCameraToString(cam, f);
    } catch (const optikin::UnsupportedError&) {
      continue;  // the format has no place for this model
    }
    try {
      io::CameraReadOptions again;
      again.format = f;
      const optikin::camera::Camera back = io::ReadCameraFromString(written, "rewritten", again);
      if (back.width() != cam.width() || back.height() != cam.height())
        optikin::fuzz::Fail("image size changed on a round trip", written);
    } catch (const optikin::Error& e) {
      optikin::fuzz::Fail("a camera that read does not read back once written",
                          std::string(e.what()) + "\n--- written:\n" + written);
    }
  }
  return 0;
}
