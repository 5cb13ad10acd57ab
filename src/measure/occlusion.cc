#include "occlusion.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "common.h"
#include "optikin/kinematics/tag_family.h"

namespace optikin::measure {

using kinematics::Rigid3d;

std::vector<Occluder> Occluders(const kinematics::RoverModel& rover,
                                const std::vector<Rigid3d>& poses) {
  std::vector<Occluder> out;
  for (std::size_t l = 0; l < rover.links.size(); ++l) {
    const Rigid3d cam_from_link = CamFromLink(rover, poses, int(l));
    for (const auto& t : rover.links[l].tags) {
      const kinematics::TagFamilyLayout* f = kinematics::FindTagFamily(t.family);
      const double h = 0.5 * (f ? kinematics::TagPrintedSize(*f, t.size) : 1.25 * t.size);
      out.push_back({(cam_from_link * t.link_from_tag).Inverse(), Vec3d(h, h, 0), int(l), true});
    }
    for (const auto& b : rover.links[l].boxes)
      out.push_back({(cam_from_link * b.link_from_box).Inverse(), 0.5 * b.size, int(l), false});
  }
  return out;
}

bool Occluded(const std::vector<Occluder>& occluders, const Vec3d& p, int link) {
  for (const Occluder& oc : occluders) {
    if (!oc.plate && oc.link == link) continue;
    const Vec3d o = oc.from_cam.t, d = oc.from_cam.R * p;  // point o + s d, s in (0, 1)
    const double s_max = 1 - 1e-3;
    if (oc.plate) {
      if (!(std::abs(d[2]) > 1e-12)) continue;
      const double s = -o[2] / d[2];
      if (!(s > 1e-6 && s < s_max)) continue;
      if (std::abs(o[0] + s * d[0]) < oc.half[0] && std::abs(o[1] + s * d[1]) < oc.half[1])
        return true;
    } else {
      double lo = 1e-6, hi = s_max;
      for (int k = 0; k < 3 && lo < hi; ++k) {
        if (std::abs(d[k]) < 1e-12) {
          if (std::abs(o[k]) > oc.half[k]) hi = -1;
          continue;
        }
        double a = (-oc.half[k] - o[k]) / d[k], b = (oc.half[k] - o[k]) / d[k];
        if (a > b) std::swap(a, b);
        lo = std::max(lo, a);
        hi = std::min(hi, b);
      }
      if (lo < hi) return true;
    }
  }
  return false;
}

}  // namespace optikin::measure
