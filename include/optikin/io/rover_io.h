// Reading and writing rover model files (docs/rover-model.md).
#pragma once

#include <string>

#include "optikin/camera/camera.h"
#include "optikin/kinematics/rover_model.h"

namespace optikin::io {

// Reads a rover file. Its `camera` path is resolved relative to the rover file's folder and
// stored in RoverModel::camera_file. Throws InputError naming the file and key, IoError.
kinematics::RoverModel ReadRover(const std::string& path);
kinematics::RoverModel ReadRoverFromString(const std::string& text, const std::string& source_name,
                                           const std::string& base_dir = ".");

// Serialises a rover model in the same format (loadable by ReadRover). `camera_path` is written
// as the file's `camera` entry (relative to where the file will be).
std::string WriteRoverToString(const kinematics::RoverModel& rover, const std::string& camera_path);
// Writes atomically; throws IoError.
void WriteRover(const kinematics::RoverModel& rover, const std::string& path,
                const std::string& camera_path);

// A rover and the camera it names, loaded together.
struct RoverSetup {
  kinematics::RoverModel rover;
  camera::Camera camera;
};
RoverSetup ReadRoverSetup(const std::string& rover_path);

}  // namespace optikin::io
