// Whitened error of every measurement in a measurements.jsonl against a synthetic log's truth,
// as chi2/dof per type and link: 1 means the covariance the image layer reports is honest
// (docs/estimation.md, "Noise models checked against the truth").
//   build/tools/bench/optikin_measurement_chi2 LOG LOG-EST/measurements.jsonl
#include <cstdio>
#include <map>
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
    measure::FrameMeasurements f;
    std::map<std::string, std::pair<double, int>> acc;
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
      for (auto& m : f.measurements) {
        double r[2];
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
  } catch (const optikin::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return int(e.code());
  }
  return 0;
}
