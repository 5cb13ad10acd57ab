// DIR/measurements.jsonl (docs/measurements.md): one JSON object per frame,
//   {"timestamp_ns": t, "measurements": [{"type": ..., "link": ..., "id": ..., "pixel": [u, v],
//    "bearing": [x, y, z], "cov_tangent": [4 numbers, row-major]}, ...]}
// flow entries also carry "pixel_prev" and "bearing_prev", correction markers "wheel_angle" and
// "wheel_angle_sigma".
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "optikin/measure/measurement.h"

namespace optikin::io {

// One JSON line for a frame (no trailing newline).
std::string MeasurementsToJsonLine(const measure::FrameMeasurements& frame);

// Streams frames to `path`: written to `path.partial` and renamed into place by Close(), so an
// interrupted run leaves a file that says it is partial, never a truncated complete-looking one.
class MeasurementsWriter {
 public:
  explicit MeasurementsWriter(const std::string& path);
  ~MeasurementsWriter();  // without Close(): the .partial file stays
  void Append(const measure::FrameMeasurements& frame);
  void Close();

 private:
  std::string path_;
  std::ofstream out_;
  bool closed_ = false;
};

// One line of a measurements.jsonl file (`source_name`, line `line_number` for errors). Throws
// InputError naming the file, the line and the key for anything but a frame object of finite
// numbers, unit bearings and symmetric positive-definite covariances.
measure::FrameMeasurements ParseMeasurementsLine(const std::string& line,
                                                 const std::string& source_name, int line_number);

// Reads a measurements.jsonl file. Throws InputError naming the file and line; a last line cut
// short (no line end) that does not read is ignored.
std::vector<measure::FrameMeasurements> ReadMeasurements(const std::string& path);

// Reads one frame at a time (memory stays flat however long the file).
class MeasurementsReader {
 public:
  explicit MeasurementsReader(const std::string& path);  // throws IoError
  // The next frame; false at the end. Throws InputError naming the file and line; a last line
  // cut short that does not read ends the file, with a warning.
  bool Next(measure::FrameMeasurements* frame);
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  std::string path_;
  std::vector<std::string> warnings_;
  std::ifstream in_;
  int line_ = 0;
};

}  // namespace optikin::io
