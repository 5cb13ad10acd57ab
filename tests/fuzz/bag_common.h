// Shared by the bag fuzz targets: everything a log reader does with a bag, each step allowed to
// throw optikin::Error and nothing else (fuzz.h's contract): list the topics, scan every message,
// decode each by its type (images made RGB too), read each again by its reference and check the
// bytes are the ones scanned.
#pragma once

#include <memory>
#include <vector>

#include "fuzz.h"
#include "optikin/bag/bag.h"
#include "optikin/bag/messages.h"
#include "optikin/core/error.h"

namespace optikin::fuzz {

inline void Decode(const bag::Topic& t, const std::uint8_t* data, std::size_t size) {
  try {
    const bag::MessageKind kind = bag::KindOfType(t.type);
    if (kind == bag::MessageKind::kImage || kind == bag::MessageKind::kCompressedImage)
      (void)bag::ToRgb(bag::DecodeImage(data, size, t.serialization, kind, "fuzz"), "fuzz");
    else if (kind == bag::MessageKind::kCameraInfo)
      (void)bag::CameraInfoYaml(bag::DecodeCameraInfo(data, size, t.serialization, "fuzz"), "c");
    else if (kind == bag::MessageKind::kJointState)
      (void)bag::DecodeJointState(data, size, t.serialization, "fuzz");
    else
      (void)bag::DecodeStamp(data, size, t.serialization, "fuzz");
  } catch (const Error&) {
  }
}

inline void Exercise(bag::Bag& b) {
  const std::vector<bag::Topic> topics = b.Topics();
  std::vector<std::pair<bag::MessageRef, std::vector<std::uint8_t>>> seen;
  b.Scan({}, [&](const bag::Message& m) {
    if (m.topic >= topics.size()) Fail("a message on a topic not listed", std::to_string(m.topic));
    Decode(topics[m.topic], m.data, m.size);
    if (seen.size() < 64)
      seen.push_back({m.ref, std::vector<std::uint8_t>(m.data, m.data + m.size)});
  });
  for (const auto& [ref, bytes] : seen) {
    try {
      if (b.Read(ref).Copy() != bytes)
        Fail("a message read again differs from the one scanned", "");
    } catch (const Error&) {
    }
  }
}

}  // namespace optikin::fuzz
