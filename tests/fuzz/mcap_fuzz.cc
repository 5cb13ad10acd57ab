// libFuzzer target: the MCAP reader (src/bag/mcap.cc) and the CDR decoders, on the bytes of a
// file as they are (the fixtures of data/bags/ and their damaged copies seed it).
#include "bag_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    std::unique_ptr<optikin::bag::Bag> b =
        optikin::bag::OpenMcapBytes(std::vector<std::uint8_t>(data, data + size), "fuzz.mcap");
    optikin::fuzz::Exercise(*b);
  } catch (const optikin::Error&) {
  }
  return 0;
}
