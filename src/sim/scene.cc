#include "scene.h"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

#include "optikin/kinematics/tag_family.h"
#include "optikin/measure/tag_cells.h"

namespace optikin::sim {

Scene Scene::Build(const kinematics::RoverModel& rover, std::uint64_t seed) {
  Scene s;
  std::vector<Prim>& prims = s.prims;
  std::vector<TagCells>& tag_bits = s.tag_bits;
  std::vector<SceneWheel>& wheels = s.wheels;
  s.tread = Texture::Noise(128, seed * 31 + 3, 4, 0.55);
  for (std::size_t l = 0; l < rover.links.size(); ++l) {
    const kinematics::Link& link = rover.links[l];
    for (const auto& b : link.boxes) {
      Prim p;
      p.kind = Kind::kBox;
      p.link = int(l);
      p.link_from_prim = b.link_from_box;
      p.half = 0.5 * b.size;
      p.albedo = Vec3d(b.rgb[0], b.rgb[1], b.rgb[2]);
      p.bound_radius = p.half.norm();
      prims.push_back(p);
    }
    for (const auto& t : link.tags) {
      Scene::TagCells tc;
      tc.cells = measure::TagCells(t.family, t.id, &tc.width);
      const kinematics::TagFamilyLayout* f = kinematics::FindTagFamily(t.family);
      if (!f || f->total_width != tc.width)
        throw std::invalid_argument("tag family '" + t.family + "': no layout of its width");
      Prim p;
      p.kind = Kind::kTag;
      p.link = int(l);
      p.link_from_prim = t.link_from_tag;
      const double cell = t.size / double(f->width_at_border);
      p.half = Vec3d(0.5 * tc.width * cell, cell, 0);
      p.tag = int(tag_bits.size());
      p.bound_radius = p.half[0] * std::sqrt(2.0);
      tag_bits.push_back(std::move(tc));
      prims.push_back(p);
    }
    for (const auto& m : link.colour_markers) {
      Prim p;
      p.kind = Kind::kDisc;
      p.link = int(l);
      // Disc frame: origin at the centre, z along the normal.
      p.link_from_prim.t = m.p_in_link;
      const Vec3d z = m.normal_in_link.normalized();
      const Vec3d x = z.unitOrthogonal(), y = z.cross(x);
      p.link_from_prim.R << x, y, z;
      p.half = Vec3d(m.radius, 0, 0);
      p.albedo = Vec3d(m.rgb[0], m.rgb[1], m.rgb[2]);
      p.bound_radius = m.radius;
      prims.push_back(p);
    }
    for (const auto& c : link.cylinders) {
      Prim p;
      p.kind = Kind::kCylinder;
      p.link = int(l);
      p.link_from_prim = c.link_from_cylinder;
      p.half = Vec3d(c.radius, 0.5 * c.length, 0);
      p.albedo = Vec3d(c.rgb[0], c.rgb[1], c.rgb[2]);
      p.bound_radius = std::hypot(p.half[0], p.half[1]);
      prims.push_back(p);
    }
    for (const auto& c : link.spheres) {
      Prim p;
      p.kind = Kind::kSphere;
      p.link = int(l);
      p.link_from_prim.t = c.p_in_link;
      p.half = Vec3d(c.radius, 0, 0);
      p.albedo = Vec3d(c.rgb[0], c.rgb[1], c.rgb[2]);
      p.bound_radius = c.radius;
      prims.push_back(p);
    }
    if (link.wheel) {
      Prim p;
      p.kind = Kind::kWheel;
      p.link = int(l);
      p.half = Vec3d(0.5 * link.wheel->width, link.wheel->radius, 0);
      p.albedo = Vec3d(0.42, 0.42, 0.44);
      p.wheel = int(wheels.size());
      p.bound_radius = std::hypot(p.half[0], p.half[1]);
      wheels.push_back({*link.wheel, link.correction_markers});
      prims.push_back(p);
    }
  }
  for (Prim& p : prims) {
    p.cull.clear();
    if (p.kind != Kind::kBox) {
      p.cull.push_back({Vec3d::Zero(), p.bound_radius});
      continue;
    }
    // Roughly cubic cells, as wide as the box's second largest extent.
    Vec3d ext = 2 * p.half;
    Vec3d sorted = ext;
    std::sort(sorted.data(), sorted.data() + 3);
    const double cell = std::max(sorted[1], 1e-3);
    int n[3];
    for (int a = 0; a < 3; ++a) n[a] = std::clamp(int(std::ceil(ext[a] / cell - 1e-9)), 1, 64);
    const Vec3d step(ext[0] / n[0], ext[1] / n[1], ext[2] / n[2]);
    const double r = 0.5 * step.norm();
    for (int i = 0; i < n[0]; ++i)
      for (int j = 0; j < n[1]; ++j)
        for (int k = 0; k < n[2]; ++k)
          p.cull.push_back(
              {-p.half + Vec3d((i + 0.5) * step[0], (j + 0.5) * step[1], (k + 0.5) * step[2]), r});
  }
  return s;
}

void Scene::ShadeWheel(const Prim& p, const Placed& pl, std::size_t index, const Vec3d& q, int part,
                       Hit* hit) const {
  const SceneWheel& wi = wheels[std::size_t(p.wheel)];
  const double r = p.half[1];
  std::uint32_t feature = 0;
  if (part == 0) {
    const double phi = std::atan2(q[1], q[2]);  // material angle from +z towards +y
    hit->n = pl.mount_from_prim.R * Vec3d(0, q[1], q[2]).normalized();
    const double arc = phi * r;
    const double tex =
        tread.Sample(arc / wi.cyl.tread_scale * 4.0, q[0] / wi.cyl.tread_scale * 4.0);
    double shade = 0.22 + 0.30 * tex;
    if (wi.cyl.grousers > 0) {
      const double f = phi * wi.cyl.grousers / (2 * kPi);
      if (f - double(FloorInt(f)) < 0.22) {
        shade += 0.18;
        feature = 2;
      }
    }
    for (const auto& m : wi.markers) {
      double dphi = phi - m.angle;  // wrap to [-pi, pi]
      dphi -= 2 * kPi * double(FloorInt((dphi + kPi) / (2 * kPi)));
      if (std::abs(dphi * r) <= 0.5 * m.length && std::abs(q[0]) <= 0.5 * m.width) {
        shade = 0.95;
        feature = 1;
      }
    }
    hit->albedo = Vec3d::Constant(shade);
  } else {
    hit->n = pl.mount_from_prim.R * Vec3d(q[0] > 0 ? 1 : -1, 0, 0);
    const double rho = std::sqrt(q[1] * q[1] + q[2] * q[2]), rr = rho / r;
    // cos(5 phi) from cos(phi) = z / rho by the Chebyshev polynomial T5 (no atan2, no cos).
    const double x = rho > 0 ? q[2] / rho : 1.0, x2 = x * x;
    const double spoke = x * (5 + x2 * (-20 + 16 * x2));
    hit->albedo = Vec3d::Constant(rr < 0.35 ? 0.55 : 0.32 + 0.06 * spoke);
    feature = rr < 0.35 ? 4 : 0;
  }
  hit->key = (std::uint32_t(index + 1) << 8) | feature;
}

}  // namespace optikin::sim
