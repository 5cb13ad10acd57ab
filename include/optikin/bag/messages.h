// The four ROS message types optikin reads from a bag (sensor_msgs Image, CompressedImage,
// CameraInfo and JointState), decoded from ROS 2's CDR (our own decoder, XCDR1 little- and
// big-endian) or ROS 1's serialisation (CameraInfo and JointState through Debian's
// roscpp_serialization and sensor_msgs; images read in place, their megabytes not copied), and
// an image message made into an RGB image (docs/log-format.md, "Bags": the encodings).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "optikin/bag/bag.h"
#include "optikin/core/image.h"
#include "optikin/core/types.h"

namespace optikin::bag {

enum class MessageKind { kImage, kCompressedImage, kCameraInfo, kJointState, kOther };

// By the type's name in either spelling ("sensor_msgs/Image", "sensor_msgs/msg/Image").
MessageKind KindOfType(const std::string& type);

struct ImageMessage {
  TimestampNs stamp_ns = 0;  // header.stamp
  bool compressed = false;
  // sensor_msgs/Image
  std::uint32_t height = 0, width = 0, step = 0;
  std::string encoding;
  bool big_endian = false;
  // sensor_msgs/CompressedImage: "jpeg", "png", or image_transport's "rgb8; jpeg compressed bgr8"
  std::string format;
  // The pixels, or the compressed file: a view into the bytes DecodeImage was given (no copy of
  // a frame's megabytes), or into `owned` (Own). Valid while those live; moving the message
  // keeps it valid, so copying is not allowed.
  const std::uint8_t* bytes = nullptr;
  std::size_t size = 0;
  std::vector<std::uint8_t> owned;
  void Own(std::vector<std::uint8_t> b) {
    owned = std::move(b);
    bytes = owned.data();
    size = owned.size();
  }
  ImageMessage() = default;
  ImageMessage(ImageMessage&&) = default;
  ImageMessage& operator=(ImageMessage&&) = default;
  ImageMessage(const ImageMessage&) = delete;
  ImageMessage& operator=(const ImageMessage&) = delete;
};

struct CameraInfoMessage {
  TimestampNs stamp_ns = 0;
  std::uint32_t height = 0, width = 0;
  std::string distortion_model;
  std::vector<double> d;
  std::array<double, 9> k{};
};

struct JointStateMessage {
  TimestampNs stamp_ns = 0;
  std::vector<std::string> name;
  std::vector<double> position;
};

// Each throws InputError naming `where` (the bag and the message) for bytes that do not hold the
// type.
ImageMessage DecodeImage(const std::uint8_t* data, std::size_t size, Serialization s,
                         MessageKind kind, const std::string& where);
CameraInfoMessage DecodeCameraInfo(const std::uint8_t* data, std::size_t size, Serialization s,
                                   const std::string& where);
JointStateMessage DecodeJointState(const std::uint8_t* data, std::size_t size, Serialization s,
                                   const std::string& where);
// Only the header's stamp (the first field of all four types).
TimestampNs DecodeStamp(const std::uint8_t* data, std::size_t size, Serialization s,
                        const std::string& where);

// The image as 8-bit RGB: rgb8, bgr8, rgba8, bgra8, mono8, mono16 (its top 8 bits: the full
// 16-bit range maps to 0-255), 8UC1, 8UC3 (as bgr8), bayer_rggb8, bayer_bggr8, bayer_gbrg8,
// bayer_grbg8 (demosaiced with OpenCV); compressed JPEG and PNG. Throws InputError naming
// `where` and the encoding for anything else or a size that does not match.
Image ToRgb(const ImageMessage& m, const std::string& where);

// The CameraInfo as ROS camera_info YAML (docs/camera-formats.md), for io::ReadCameraFromString.
std::string CameraInfoYaml(const CameraInfoMessage& m, const std::string& camera_name);

}  // namespace optikin::bag
