// libFuzzer target: the log's tables (docs/log-format.md). First byte: i the camera index
// (cam0/data.csv), j a joint table (reference/ or truth/data.csv), s reference/sensors.yaml
// (any other byte: its value modulo 3). A joint table that reads is also interpolated at its
// first and last time stamps, between them and outside them.
#include <string>
#include <vector>

#include "fuzz.h"
#include "optikin/core/error.h"
#include "optikin/io/log.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace io = optikin::io;
  optikin::fuzz::Input in;
  if (!optikin::fuzz::Split(data, size, &in)) return 0;
  const char which = in.selector == 'i' || in.selector == 'j' || in.selector == 's'
                         ? in.selector
                         : "ijs"[static_cast<unsigned char>(in.selector) % 3];
  std::vector<std::string> warnings;
  try {
    if (which == 'i') {
      const auto frames = io::ParseCameraIndex(in.text, "cam0/data.csv", &warnings);
      for (std::size_t k = 1; k < frames.size(); ++k)
        if (frames[k].timestamp_ns <= frames[k - 1].timestamp_ns)
          optikin::fuzz::Fail("camera index time stamps not increasing", in.text);
    } else if (which == 'j') {
      const io::JointTable t = io::ParseJointTable(in.text, "reference/data.csv", &warnings);
      if (t.rows.size() != t.timestamps_ns.size())
        optikin::fuzz::Fail("joint table rows and time stamps differ in number", in.text);
      if (!t.timestamps_ns.empty()) {
        const optikin::TimestampNs a = t.timestamps_ns.front(), b = t.timestamps_ns.back();
        for (optikin::TimestampNs at : {a, b, a + (b - a) / 2, a - 1, b + 1})
          (void)io::InterpolateJoints(t, t.joints, at);
      }
    } else {
      (void)io::ParseReferenceSigma(in.text, "reference/sensors.yaml");
    }
  } catch (const optikin::Error&) {
  }
  return 0;
}
