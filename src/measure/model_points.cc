// The rover file's model points as measurements: where they project for a state, and the
// model point each measurement of a file names.
#include <string>

#include "common.h"
#include "optikin/measure/measurer.h"

namespace optikin::measure {

using kinematics::Rigid3d;

std::vector<Measurement> ProjectModelPoints(const kinematics::RoverModel& rover,
                                            const camera::Camera& cam, const double* state) {
  std::vector<Rigid3d> poses;
  kinematics::ForwardKinematics(rover, state, &poses);
  std::vector<Measurement> out;
  auto add = [&](MeasurementType type, std::size_t l, const std::string& id, const Vec3d& p,
                 const Vec3d& normal) {
    const Rigid3d cam_from_link = rover.cam_from_mount * poses[l];
    const Vec3d c = cam_from_link * p;
    if (!((cam_from_link.R * normal).dot(-c) > 0)) return;
    Measurement m;
    m.type = type;
    m.link = int(l);
    m.link_name = rover.links[l].name;
    m.id = id;
    m.p_in_link = p;
    if (!cam.Project(c, &m.pixel) || !cam.InImage(m.pixel)) return;
    m.obs.bearing = c.normalized();
    m.obs.tangent_basis = camera::TangentBasis(m.obs.bearing);
    m.obs.cov_tangent = Mat2d::Zero();
    out.push_back(m);
  };
  for (std::size_t l = 0; l < rover.links.size(); ++l) {
    for (const auto& t : rover.links[l].tags) {
      const auto corners = TagCorners(t.size);
      for (int k = 0; k < 4; ++k)
        add(MeasurementType::kTagCorner, l, std::to_string(t.id) + ":" + std::to_string(k),
            t.link_from_tag * corners[std::size_t(k)], t.link_from_tag.R.col(2));
    }
    for (const auto& m : rover.links[l].colour_markers)
      add(MeasurementType::kColourMarker, l, m.name, m.p_in_link, m.normal_in_link);
    if (rover.links[l].wheel) {
      const double r = rover.links[l].wheel->radius;
      for (const auto& cm : rover.links[l].correction_markers) {
        const Vec3d p(0, r * std::sin(cm.angle), r * std::cos(cm.angle));
        add(MeasurementType::kCorrectionMarker, l, rover.links[l].name + ":correction", p,
            p.normalized());
      }
    }
  }
  return out;
}

int BindToModel(const kinematics::RoverModel& rover, FrameMeasurements* frame) {
  int dropped = 0;
  std::vector<Measurement> kept;
  kept.reserve(frame->measurements.size());
  for (Measurement& m : frame->measurements) {
    const int l = rover.LinkIndex(m.link_name);
    bool found = false;
    if (l >= 0) {
      const kinematics::Link& link = rover.links[std::size_t(l)];
      switch (m.type) {
        case MeasurementType::kTagCorner: {
          const std::size_t colon = m.id.find(':');
          if (colon == std::string::npos) break;
          int id = -1, k = -1;
          try {
            id = std::stoi(m.id.substr(0, colon));
            k = std::stoi(m.id.substr(colon + 1));
          } catch (const std::exception&) {
            break;
          }
          for (const auto& t : link.tags)
            if (t.id == id && k >= 0 && k < 4) {
              m.p_in_link = t.link_from_tag * TagCorners(t.size)[std::size_t(k)];
              found = true;
            }
          break;
        }
        case MeasurementType::kColourMarker:
          for (const auto& c : link.colour_markers)
            if (c.name == m.id) {
              m.p_in_link = c.p_in_link;
              found = true;
            }
          break;
        case MeasurementType::kCorrectionMarker:
          if (link.wheel && !link.correction_markers.empty()) {
            const double r = link.wheel->radius, a = link.correction_markers.front().angle;
            m.p_in_link = Vec3d(0, r * std::sin(a), r * std::cos(a));
            found = true;
          }
          break;
        case MeasurementType::kFlow:
          found = bool(link.wheel);
          break;
      }
    }
    if (!found) {
      ++dropped;
      continue;
    }
    m.link = l;
    kept.push_back(std::move(m));
  }
  frame->measurements = std::move(kept);
  return dropped;
}

}  // namespace optikin::measure
