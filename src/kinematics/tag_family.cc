#include "optikin/kinematics/tag_family.h"

#include <array>

namespace optikin::kinematics {

namespace {
// libapriltag 3.3's families (apriltag/tag*.c: width_at_border, total_width, reversed_border,
// ncodes), checked against the library in tests/measure/tag_families_test.cc.
constexpr std::array<TagFamilyLayout, 9> kFamilies = {{
    {"tag36h11", 8, 10, false, 587},
    {"tag36h10", 8, 10, false, 2320},
    {"tag25h9", 7, 9, false, 35},
    {"tag16h5", 6, 8, false, 30},
    {"tagStandard41h12", 5, 9, true, 2115},
    {"tagStandard52h13", 6, 10, true, 48714},
    {"tagCircle21h7", 5, 9, true, 38},
    {"tagCircle49h12", 5, 11, true, 65535},
    {"tagCustom48h12", 6, 10, true, 42211},
}};
}  // namespace

const TagFamilyLayout* FindTagFamily(std::string_view family) {
  for (const TagFamilyLayout& f : kFamilies)
    if (family == f.name) return &f;
  return nullptr;
}

std::string TagFamilyNames() {
  std::string s;
  for (const TagFamilyLayout& f : kFamilies) s += std::string(s.empty() ? "" : ", ") + f.name;
  return s;
}

}  // namespace optikin::kinematics
