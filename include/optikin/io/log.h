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
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "optikin/core/image.h"
#include "optikin/core/types.h"

namespace optikin::io {

struct CameraFrame {
  TimestampNs timestamp_ns = 0;
  std::string filename;  // relative to cam0/data/
  bool missing = false;  // ReadLog found no such file (the frame is skipped when replayed)
};

// A table of joint values over time: reference sensors or truth. NaN marks an empty cell.
struct JointTable {
  std::vector<std::string> joints;
  std::vector<TimestampNs> timestamps_ns;
  std::vector<std::vector<double>> rows;  // rows[i][j]: joint j at timestamps_ns[i]

  static constexpr double kEmpty = std::numeric_limits<double>::quiet_NaN();
};

// Where a log's images come from when they are not files in cam0/data/: a bag's messages
// (optikin/bag/bag_log.h), each frame found by its `filename` (a key the source gave it, so a
// log whose frames are thinned or cut still reads the right ones). Read may be called from
// several threads at once.
class FrameImages {
 public:
  virtual ~FrameImages() = default;
  virtual Image Read(const CameraFrame& frame) const = 0;
  // How the frame is named in messages ("BAG: /camera/image_raw message 12").
  virtual std::string Name(const CameraFrame& frame) const = 0;
};

struct Log {
  std::string dir;  // the folder, or the bag a log was read from
  std::vector<CameraFrame> frames;
  std::optional<JointTable> reference;
  // reference/sensors.yaml, when present: each reference sensor's noise, one standard deviation
  // per joint [rad, m] (docs/log-format.md). Empty when the log does not state it.
  std::map<std::string, double> reference_sigma;
  std::optional<JointTable> truth;
  std::string camera_file;  // LOG/camera.yaml when present, else empty
  // A camera the log carries in itself (a bag's CameraInfo, as ROS camera_info YAML) and what
  // names it in errors; used where camera_file would be, when that is empty.
  std::string camera_text, camera_text_source;
  // Set for a bag: frames are read from it (filename is then only a label).
  std::shared_ptr<const FrameImages> images;
  std::string rover_file;  // LOG/rover.yaml when present, else empty
  // What ReadLog let pass but a user should hear of, one line each: image files missing (those
  // frames are skipped), a table whose last line was cut short (that line is ignored).
  std::vector<std::string> warnings;

  std::string ImagePath(std::size_t i) const { return dir + "/cam0/data/" + frames[i].filename; }
  // Frame i's image: from `images` when set, else ReadImage(ImagePath(i)). Throws as those do.
  Image ReadFrame(std::size_t i) const;
  // Frame i's image file, or its message in the bag, for messages.
  std::string FrameName(std::size_t i) const;
  bool is_bag() const { return images != nullptr; }
};

// Reads and checks a log folder: the camera index (header, strictly increasing time stamps, at
// least one frame) and,
// when present, the reference and truth tables. Frames whose image file is missing are kept,
// marked `missing`, and named in `warnings`; so is a table's last line cut short (no line end),
// which is ignored. Throws InputError naming the file and line for anything else malformed,
// IoError for an unreadable folder.
Log ReadLog(const std::string& dir);

// The joints `names` at time t, each linearly interpolated between its nearest readings in the
// table (empty cells skipped; held constant beyond the first and last). A joint without any
// reading, or not in the table, gets NaN.
std::vector<double> InterpolateJoints(const JointTable& table,
                                      const std::vector<std::string>& names, TimestampNs t);

// The tables of a log, from a file or from text already in memory (`source_name` names it in
// errors and warnings). A last line without a line end was cut short: the camera index drops it
// when it does not read, a joint table always (it may end in half a number); either says so in
// `warnings` when given.
std::vector<CameraFrame> ReadCameraIndex(const std::string& path,
                                         std::vector<std::string>* warnings = nullptr);
std::vector<CameraFrame> ParseCameraIndex(const std::string& text, const std::string& source_name,
                                          std::vector<std::string>* warnings = nullptr);
void WriteCameraIndex(const std::string& path, const std::vector<CameraFrame>& frames);
JointTable ReadJointTable(const std::string& path, std::vector<std::string>* warnings = nullptr);
JointTable ParseJointTable(const std::string& text, const std::string& source_name,
                           std::vector<std::string>* warnings = nullptr);
void WriteJointTable(const std::string& path, const JointTable& table);
// reference/sensors.yaml: `sensors: {<joint>: {sigma: <rad or m>, rate_hz: <Hz>}, ...}`.
// Throws InputError naming the file, the key and its line for a sigma that is missing, not a
// number or not positive and finite.
std::map<std::string, double> ReadReferenceSigma(const std::string& path);
std::map<std::string, double> ParseReferenceSigma(const std::string& text,
                                                  const std::string& source_name);
struct ReferenceSensor {
  double sigma = 0;    // [rad, m]
  double rate_hz = 0;  // 0: not stated
};
void WriteReferenceSensors(const std::string& path,
                           const std::map<std::string, ReferenceSensor>& sensors);

// Images: PNG (lossless) or JPEG (quality 95) by the file name's ending. Reading: whole 8-bit
// RGB and grey PNGs through the fast decoder (io/png.h), everything else through OpenCV, the
// same pixels either way. Throws IoError, whose message tells a missing file, a directory, a
// file over 1 GiB and one that cannot be decoded apart.
void WriteImage(const std::string& path, const Image& image);
Image ReadImage(const std::string& path);

}  // namespace optikin::io
