// A bag read as an optikin log (io::Log): its camera topic's frames (decoded one at a time when
// measured), its CameraInfo as the log's camera, its JointState as the reference, with the joint
// names mapped to the rover's (docs/log-format.md, "Bags").
#pragma once

#include <map>
#include <string>
#include <vector>

#include "optikin/io/log.h"

namespace optikin::bag {

struct BagLogOptions {
  // Empty: the bag's one image topic (sensor_msgs/Image or CompressedImage); an error naming
  // them when it has several.
  std::string image_topic;
  // Empty: the bag's one CameraInfo topic, if it has one (else the camera comes from --camera or
  // the rover file).
  std::string camera_info_topic;
  // Empty: the bag's one JointState topic, if it has one (else no reference).
  std::string joint_states_topic;
  // A file mapping the JointState's names to the rover's states (ReadReferenceMap); empty: the
  // names as they are.
  std::string reference_map;
  // Frames and readings stamped with the recorder's receive time instead of header.stamp.
  bool receive_time = false;
};

// One JointState name's place in the rover: value = scale * position + offset.
struct ReferenceMapping {
  std::string state;
  double scale = 1, offset = 0;
};
// A reference map file: `joints: {<JointState name>: <state> | {state: S, scale: K, offset: C}}`
// (scale -1 for a joint counted the other way). Throws InputError naming the file and key.
std::map<std::string, ReferenceMapping> ReadReferenceMap(const std::string& path);
std::map<std::string, ReferenceMapping> ParseReferenceMap(const std::string& text,
                                                          const std::string& source_name);

// The bag as a log. Frames are ordered by their stamps; a frame stamped at or before the one
// before it is dropped and said in `warnings`, like the bag reader's own warnings. Throws
// InputError (naming the bag) for a bag without an image topic or whose image topic holds no
// frame, UsageError for a topic asked for that it does not have or several image topics.
io::Log ReadBagLog(const std::string& path, const BagLogOptions& options);

// `optikin log info`: the bag's format, duration, and its topics with type, count and rate.
std::string BagInfo(const std::string& path);

// `optikin log import`: the log written out in optikin's folder layout (cam0/ PNGs, data.csv,
// reference/data.csv, camera.yaml when the bag has a CameraInfo). Returns the frames written;
// a frame that does not decode is left out and named in `warnings`.
std::size_t ImportBag(const io::Log& log, const std::string& out_dir,
                      std::vector<std::string>* warnings);

}  // namespace optikin::bag
