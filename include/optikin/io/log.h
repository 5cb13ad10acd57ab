// The log format (docs/log-format.md): the ASL/EuRoC layout Kalibr and most VIO datasets use,
// extended with joint references and, for synthetic logs, the truth.
//
//   LOG/cam0/data.csv         #timestamp [ns],filename
//   LOG/cam0/data/<file>      the images
//   LOG/reference/data.csv    #timestamp [ns],<joint>,...   (rad, m; empty cell = no reading)
//   LOG/camera.yaml, LOG/rover.yaml   the files the log was recorded with
//   LOG/truth/rover.yaml, LOG/truth/data.csv   synthetic logs only
#pragma once

#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "optikin/core/image.h"
#include "optikin/core/types.h"

namespace optikin::io {

struct CameraFrame {
  TimestampNs timestamp_ns = 0;
  std::string filename;  // relative to cam0/data/
};

// A table of joint values over time: reference sensors or truth. NaN marks an empty cell.
struct JointTable {
  std::vector<std::string> joints;
  std::vector<TimestampNs> timestamps_ns;
  std::vector<std::vector<double>> rows;  // rows[i][j]: joint j at timestamps_ns[i]

  static constexpr double kEmpty = std::numeric_limits<double>::quiet_NaN();
};

struct Log {
  std::string dir;
  std::vector<CameraFrame> frames;
  std::optional<JointTable> reference;
  // reference/sensors.yaml, when present: each reference sensor's noise, one standard deviation
  // per joint [rad, m] (docs/log-format.md). Empty when the log does not state it.
  std::map<std::string, double> reference_sigma;
  std::optional<JointTable> truth;
  std::string camera_file;  // LOG/camera.yaml when present, else empty
  std::string rover_file;   // LOG/rover.yaml when present, else empty

  std::string ImagePath(std::size_t i) const { return dir + "/cam0/data/" + frames[i].filename; }
};

// Reads and checks a log folder: the camera index (header, strictly increasing time stamps, every
// image file present) and, when present, the reference and truth tables. Throws InputError naming
// the file and line, IoError for an unreadable folder.
Log ReadLog(const std::string& dir);

// The joints `names` at time t, each linearly interpolated between its nearest readings in the
// table (empty cells skipped; held constant beyond the first and last). A joint without any
// reading, or not in the table, gets NaN.
std::vector<double> InterpolateJoints(const JointTable& table,
                                      const std::vector<std::string>& names, TimestampNs t);

std::vector<CameraFrame> ReadCameraIndex(const std::string& path);
void WriteCameraIndex(const std::string& path, const std::vector<CameraFrame>& frames);
JointTable ReadJointTable(const std::string& path);
void WriteJointTable(const std::string& path, const JointTable& table);
// reference/sensors.yaml: `sensors: {<joint>: {sigma: <rad or m>, rate_hz: <Hz>}, ...}`.
// Throws InputError naming the file, the key and its line for a sigma that is missing, not a
// number or not positive and finite.
std::map<std::string, double> ReadReferenceSigma(const std::string& path);
struct ReferenceSensor {
  double sigma = 0;    // [rad, m]
  double rate_hz = 0;  // 0: not stated
};
void WriteReferenceSensors(const std::string& path,
                           const std::map<std::string, ReferenceSensor>& sensors);

// Images: PNG (lossless) or JPEG (quality 95) by the file name's ending. Throws IoError.
void WriteImage(const std::string& path, const Image& image);
Image ReadImage(const std::string& path);

}  // namespace optikin::io
