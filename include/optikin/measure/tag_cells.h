// A tag's cells as printed, from libapriltag's own bit patterns (apriltag_to_image): what the
// renderer draws, so a rendered tag is the one a user would print.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace optikin::measure {

// Row-major, top row first, 1 = white, `*width` x `*width` cells (the family's total width,
// kinematics/tag_family.h). Throws std::invalid_argument for an unknown family or an id the
// family does not have.
std::vector<std::uint8_t> TagCells(const std::string& family, int id, int* width);

}  // namespace optikin::measure
