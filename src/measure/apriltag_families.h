// libapriltag's family objects by name (kinematics/tag_family.h lists the names), and the cells
// of a tag as printed: what the tag measurer detects and the renderer draws.
#pragma once

#include <apriltag/apriltag.h>

#include <string>

namespace optikin::measure {

// A family of libapriltag, created by name; null when libapriltag has none of that name.
apriltag_family_t* CreateApriltagFamily(const std::string& name);
void DestroyApriltagFamily(apriltag_family_t* family);

// How many of a tracked tag's bits may be misread (a shadow across its outer cells, a glint):
// its id and place are known, so only a code that far from this tag's and farther from every
// other's is accepted. Two for the families whose codes lie 10 or more bits apart (another
// code is then 8 or more bits from what was read), one for the small ones (tag16h5,
// tagCircle21h7, tag25h9). The full-frame detector, which knows neither, keeps one.
inline int TrackedBitErrors(const apriltag_family_t& family) { return family.h >= 10 ? 2 : 1; }

// The bits libapriltag's quick decode for tracked tags corrects: TrackedBitErrors, unless its
// table (every code within that many bits: ncodes x (1 + nbits + nbits (nbits - 1) / 2) for 2)
// would pass ~4 million entries (tagStandard52h13, tagCircle49h12, tagCustom48h12: 50-80
// million, 30 s and ~1 GB to build), then 1; FitTag still reads their codes within 2.
int TrackedDecodeBits(const apriltag_family_t& family);

}  // namespace optikin::measure
