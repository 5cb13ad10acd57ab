// libapriltag's family objects by name (kinematics/tag_family.h lists the names), and the cells
// of a tag as printed: what the tag measurer detects and the renderer draws.
#pragma once

#include <apriltag/apriltag.h>

#include <string>

namespace optikin::measure {

// A family of libapriltag, created by name; null when libapriltag has none of that name.
apriltag_family_t* CreateApriltagFamily(const std::string& name);
void DestroyApriltagFamily(apriltag_family_t* family);

}  // namespace optikin::measure
