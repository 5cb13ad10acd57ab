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
      out.push_back({(cam_from_link * t.link_from_tag).Inverse(), Vec3d(h, h, 0), int(l),
                     Occluder::Shape::kPlate});
    }
    for (const auto& b : rover.links[l].boxes)
      out.push_back({(cam_from_link * b.link_from_box).Inverse(), 0.5 * b.size, int(l),
                     Occluder::Shape::kBox});
    for (const auto& c : rover.links[l].cylinders)
      out.push_back({(cam_from_link * c.link_from_cylinder).Inverse(),
                     Vec3d(c.radius, 0.5 * c.length, 0), int(l), Occluder::Shape::kCylinder});
    for (const auto& c : rover.links[l].spheres) {
      Rigid3d at;
      at.t = c.p_in_link;
      out.push_back({(cam_from_link * at).Inverse(), Vec3d(c.radius, 0, 0), int(l),
                     Occluder::Shape::kSphere});
    }
  }
  return out;
}

namespace {

// The interval of s where a*s^2 + 2*b*s + c < 0, intersected with [*lo, *hi] (empty: lo >= hi).
void InsideQuadratic(double a, double b, double c, double* lo, double* hi) {
  if (!(a > 1e-18)) {  // along the axis: inside everywhere or nowhere
    if (!(c < 0)) *hi = -1;
    return;
  }
  const double disc = b * b - a * c;
  if (!(disc > 0)) {
    *hi = -1;
    return;
  }
  const double sq = std::sqrt(disc);
  *lo = std::max(*lo, (-b - sq) / a);
  *hi = std::min(*hi, (-b + sq) / a);
}

}  // namespace

bool Occluded(const std::vector<Occluder>& occluders, const Vec3d& p, int link) {
  using Shape = Occluder::Shape;
  for (const Occluder& oc : occluders) {
    if (oc.shape != Shape::kPlate && oc.link == link) continue;
    const Vec3d o = oc.from_cam.t, d = oc.from_cam.R * p;  // point o + s d, s in (0, 1)
    const double s_max = 1 - 1e-3;
    if (oc.shape == Shape::kSphere) {
      double lo = 1e-6, hi = s_max;
      InsideQuadratic(d.squaredNorm(), o.dot(d), o.squaredNorm() - oc.half[0] * oc.half[0], &lo,
                      &hi);
      if (lo < hi) return true;
    } else if (oc.shape == Shape::kCylinder) {
      double lo = 1e-6, hi = s_max;
      InsideQuadratic(d[0] * d[0] + d[1] * d[1], o[0] * d[0] + o[1] * d[1],
                      o[0] * o[0] + o[1] * o[1] - oc.half[0] * oc.half[0], &lo, &hi);
      if (std::abs(d[2]) < 1e-12) {
        if (std::abs(o[2]) > oc.half[1]) hi = -1;
      } else {
        double a = (-oc.half[1] - o[2]) / d[2], b = (oc.half[1] - o[2]) / d[2];
        if (a > b) std::swap(a, b);
        lo = std::max(lo, a);
        hi = std::min(hi, b);
      }
      if (lo < hi) return true;
    } else if (oc.shape == Shape::kPlate) {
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
