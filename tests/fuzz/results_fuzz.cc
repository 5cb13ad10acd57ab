// libFuzzer target: the files optikin writes and reads back (docs/replay.md,
// docs/measurements.md). First byte: s a states.csv, m a measurements.jsonl (every line; any
// other byte: its value modulo 2).
#include <sstream>
#include <string>

#include "fuzz.h"
#include "optikin/core/error.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/states_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace io = optikin::io;
  optikin::fuzz::Input in;
  if (!optikin::fuzz::Split(data, size, &in)) return 0;
  const char which = in.selector == 's' || in.selector == 'm'
                         ? in.selector
                         : "sm"[static_cast<unsigned char>(in.selector) % 2];
  if (which == 's') {
    try {
      const io::StatesTable t = io::ParseStates(in.text, "states.csv");
      if (t.values.size() != t.timestamps_ns.size() || t.sigmas.size() != t.values.size())
        optikin::fuzz::Fail("states table columns differ in length", in.text);
    } catch (const optikin::Error&) {
    }
    return 0;
  }
  std::istringstream lines(in.text);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    ++n;
    if (line.empty()) continue;
    try {
      const auto frame = io::ParseMeasurementsLine(line, "measurements.jsonl", n);
      // What reads must write back and read again.
      const std::string again = io::MeasurementsToJsonLine(frame);
      try {
        const auto back = io::ParseMeasurementsLine(again, "rewritten", 1);
        if (back.measurements.size() != frame.measurements.size())
          optikin::fuzz::Fail("measurements changed on a round trip", again);
      } catch (const optikin::Error& e) {
        optikin::fuzz::Fail("a measurements line that read does not read back once written",
                            std::string(e.what()) + "\n--- written:\n" + again);
      }
    } catch (const optikin::Error&) {
    }
  }
  return 0;
}
