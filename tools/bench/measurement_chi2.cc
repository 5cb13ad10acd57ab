// Whitened error of every measurement in a measurements.jsonl against a synthetic log's truth,
// as chi2/dof per type and link: 1 means the covariance the image layer reports is honest
// (docs/estimation.md, "Noise models checked against the truth").
//   build/tools/bench/optikin_measurement_chi2 LOG LOG-EST/measurements.jsonl
// and each point's pixel error against the truth's projection, per type and link and, for tag
// corners, by the tag's size in the image (CHI2_DUMP=FILE writes every point's).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <tuple>
#include "optikin/core/error.h"
#include "optikin/estimate/costs.h"
#include "optikin/io/log.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/rover_io.h"
#include "optikin/measure/measurer.h"
using namespace optikin;
using namespace optikin::estimate;
int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s LOG MEASUREMENTS.jsonl\n", argv[0]);
    return 2;
  }
  try {
    auto rig = io::ReadRoverSetup(std::string(argv[1]) + "/rover.yaml");
    auto log = io::ReadLog(argv[1]);
    if (!log.truth) throw optikin::UsageError(std::string(argv[1]) + " has no truth/data.csv");
    io::MeasurementsReader rd(argv[2]);
    FILE* dump = std::getenv("CHI2_DUMP") ? std::fopen(std::getenv("CHI2_DUMP"), "w") : nullptr;
    measure::FrameMeasurements f;
    std::map<std::string, std::pair<double, int>> acc;
    // Pixel errors against the truth's projection, per type and link: sum of e, of |e|^2, count.
    std::map<std::string, std::tuple<Vec2d, double, int>> px;
    while (rd.Next(&f)) {
      measure::BindToModel(rig.rover, &f);
      auto x = io::InterpolateJoints(*log.truth, rig.rover.state_names, f.timestamp_ns);
      auto xp = io::InterpolateJoints(*log.truth, rig.rover.state_names, f.prev_timestamp_ns);
      auto kin = std::make_shared<KinematicsCache>(rig.rover),
           kp = std::make_shared<KinematicsCache>(rig.rover);
      auto add = [&](const measure::Measurement& m, const double* r) {
        std::string key = measure::TypeName(m.type);
        const double e2 = r[0] * r[0] + r[1] * r[1];
        if (e2 > 100) key += "_outlier";
        acc[key].first += e2;
        acc[key].second += 2;
        if (m.type != measure::MeasurementType::kFlow) {
          acc[key + ":" + m.link_name].first += e2;
          acc[key + ":" + m.link_name].second += 2;
        }
      };
      // Points by link, a tag's correlated corners whitened together as the estimators do (a
      // corner's two values are then its innovation given the tag's corners before it).
      std::map<int, std::vector<PointObservation>> points;
      std::map<int, std::vector<const measure::Measurement*>> sources;
      std::map<std::string, Vec2d> truth_px;
      for (const auto& t : measure::ProjectModelPoints(rig.rover, rig.camera, x.data()))
        truth_px[t.link_name + "/" + t.id] = t.pixel;
      for (auto& m : f.measurements) {
        double r[2];
        if (m.type != measure::MeasurementType::kFlow) {
          const auto it = truth_px.find(m.link_name + "/" + m.id);
          if (it != truth_px.end()) {
            const Vec2d e = m.pixel - it->second;
            if (dump)  // CHI2_DUMP=FILE: one line per point, for plots
              std::fprintf(dump, "%lld %s %s %.3f %.3f %.3f %.3f\n", (long long)f.timestamp_ns,
                           m.link_name.c_str(), m.id.c_str(), e.x(), e.y(), it->second.x(),
                           it->second.y());
            std::vector<std::string> keys = {std::string(measure::TypeName(m.type)) + ":" +
                                             m.link_name};
            // Tag corners also by the tag's size in the image (its edge to the next corner).
            const std::size_t colon = m.id.find(':');
            if (m.type == measure::MeasurementType::kTagCorner && colon != std::string::npos) {
              const int k = std::stoi(m.id.substr(colon + 1));
              const auto next = truth_px.find(m.link_name + "/" + m.id.substr(0, colon + 1) +
                                              std::to_string((k + 1) % 4));
              if (next != truth_px.end()) {
                const double len = (next->second - it->second).norm();
                keys.push_back(len < 15   ? "tag_corner, edge < 15 px"
                               : len < 25 ? "tag_corner, edge 15-25 px"
                               : len < 40 ? "tag_corner, edge 25-40 px"
                                          : "tag_corner, edge > 40 px");
              }
            }
            for (const std::string& key : keys) {
              auto& [sum, sq, n] = px.try_emplace(key, Vec2d::Zero(), 0.0, 0).first->second;
              sum += e;
              sq += e.squaredNorm();
              ++n;
            }
          }
        }
        if (m.type == measure::MeasurementType::kFlow) {
          if (!f.prev_timestamp_ns) continue;
          FlowObservation o;
          if (!MakeSphereObservation(m.obs, 0, &o)) continue;
          o.bearing_prev = m.bearing_prev;
          o.radius = rig.rover.links[m.link].wheel->radius;
          WheelFlowCost c(kin, kp, rig.rover.cam_from_mount, rig.rover.JointIndex(m.link_name),
                          {o});
          const double* pp[2] = {x.data(), xp.data()};
          if (!c.Evaluate(pp, r, nullptr)) continue;
          add(m, r);
        } else {
          PointObservation o;
          if (!MakeSphereObservation(m.obs, 0, &o)) continue;
          o.p_in_link = m.p_in_link;
          points[m.link].push_back(o);
          sources[m.link].push_back(&m);
        }
      }
      for (auto& [link, obs] : points) {
        auto groups = GroupTagCorners(&sources[link], &obs);
        const std::size_t n = obs.size();
        LinkBearingsCost c(kin, rig.rover.cam_from_mount, link, std::move(obs), std::move(groups));
        std::vector<double> r(2 * n);
        const double* pp[1] = {x.data()};
        if (!c.Evaluate(pp, r.data(), nullptr)) continue;
        for (std::size_t i = 0; i < n; ++i) add(*sources[link][i], &r[2 * i]);
      }
    }
    for (auto& [k, v] : acc)
      printf("%-40s chi2/dof %.2f  (n %d)\n", k.c_str(), v.first / v.second, v.second / 2);
    std::printf("(entries with a squared whitened error over 100 are counted apart as _outlier)\n");
    if (dump) std::fclose(dump);
    std::printf("\npixel error against the truth's projection:\n");
    for (auto& [k, v] : px) {
      const auto& [sum, sq, n] = v;
      std::printf("%-40s RMS %.3f px  mean (%+.3f, %+.3f)  (n %d)\n", k.c_str(), std::sqrt(sq / n),
                  sum.x() / n, sum.y() / n, n);
    }
  } catch (const optikin::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return int(e.code());
  }
  return 0;
}
