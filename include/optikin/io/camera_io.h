// Reading and writing the camera calibration files users already have.
//
// Read: OpenCV FileStorage YAML (cv::fisheye, pinhole, omnidir), Kalibr camchain.yaml, ROS
// camera_info YAML, Basalt calibration.json, OCamCalib calib_results.txt.
// Write: OpenCV YAML, Kalibr camchain, ROS camera_info (for the models each format has).
// docs/camera-formats.md lists the exact keys and how each maps to optikin's models.
//
// Every malformed or inconsistent file throws optikin::InputError naming the file, the key (with
// its line where the parser knows it) and what was expected. A file that cannot be opened throws
// IoError; a model a format has no place for throws UnsupportedError.
#pragma once

#include <string>

#include "optikin/camera/camera.h"

namespace optikin::io {

enum class CameraFormat { kAuto, kOpenCv, kKalibr, kRos, kBasalt, kOCamCalib };

// "opencv", "kalibr", "ros", "basalt", "ocamcalib" ("auto" for kAuto).
const char* CameraFormatName(CameraFormat format);
// Inverse of CameraFormatName; throws UsageError listing the accepted names.
CameraFormat ParseCameraFormat(const std::string& name);

struct CameraReadOptions {
  CameraFormat format = CameraFormat::kAuto;
  // Which camera of a multi-camera file: Kalibr `cam0`, `cam1`, ...; Basalt an index `0`, `1` or
  // `cam0`, `cam1`. Empty: cam0 (Kalibr, Basalt); an error when a Kalibr file has no cam0.
  std::string camera_name;
};

// Guesses the format from the file name and content. Throws InputError when it cannot tell.
CameraFormat DetectCameraFormat(const std::string& text, const std::string& source_name);

// Reads a camera; `format_read`, when given, receives the format the file was read as.
camera::Camera ReadCamera(const std::string& path, const CameraReadOptions& options = {},
                          CameraFormat* format_read = nullptr);
// The same from text already in memory; `source_name` is used in error messages.
camera::Camera ReadCameraFromString(const std::string& text, const std::string& source_name,
                                    const CameraReadOptions& options = {},
                                    CameraFormat* format_read = nullptr);

// Serialises a camera in a format. Throws UnsupportedError where the format lacks the model.
std::string WriteCameraToString(const camera::Camera& camera, CameraFormat format);
// Writes atomically (a temporary file renamed into place). Throws IoError on failure.
void WriteCamera(const camera::Camera& camera, const std::string& path, CameraFormat format);

}  // namespace optikin::io
