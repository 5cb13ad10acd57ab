// What `optikin estimate` writes (docs/estimation.md):
//   DIR/states.csv        #timestamp [ns], then <joint>,<joint>_sigma for every state joint, then
//                         status,iterations,final_cost,tag_corners,colour_markers,
//                         correction_markers,flow_tracks,frame_dropped,unobserved,message
//                         (rad, m; wheel angles unwrapped; empty joint cells: no estimate)
//   DIR/covariance.jsonl  one object per frame: {"timestamp_ns", "joints", "state",
//                         "covariance" (rows), "observed", "status"}
// Both are streamed to `.partial` files and renamed into place by Close().
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "optikin/estimate/estimate.h"

namespace optikin::io {

class StatesWriter {
 public:
  // `covariance_path` may be empty (no covariance file).
  StatesWriter(const std::string& states_path, const std::string& covariance_path,
               const std::vector<std::string>& joints);
  ~StatesWriter();  // without Close(): the .partial files stay
  // One camera frame. `estimate` null or not estimated: empty joint cells; `status` then says
  // why ("no_measurements", "failed", ...) and `message` gives the reason.
  void Append(TimestampNs t, const estimate::StateEstimate* estimate,
              const std::string& status_if_none = "failed", const std::string& message = "");
  void Close();

 private:
  std::string states_path_, covariance_path_;
  std::vector<std::string> joints_;
  std::ofstream states_, covariance_;
  bool closed_ = false;
};

// states.csv read back: one row per frame; NaN where a cell is empty.
struct StatesTable {
  std::vector<std::string> joints;
  std::vector<TimestampNs> timestamps_ns;
  std::vector<std::vector<double>> values, sigmas;  // [row][joint]
  std::vector<std::string> status;
};
// Throws InputError naming the file, the line and the column.
StatesTable ReadStates(const std::string& path);
// The same from text already in memory; `source_name` is used in error messages.
StatesTable ParseStates(const std::string& text, const std::string& source_name);

}  // namespace optikin::io
