// The image layer's speed and accuracy on rendered 1280 x 1024 frames of the default rover
// (`short` trajectory, default realism), one thread:
//
//   build/tools/bench/optikin_measure_bench --benchmark_min_time=1
//
// Tag tracking (locally rectified views) runs beside full-frame libapriltag detection
// (quad_decimate 2) on the same frames; the accuracy counters are corner errors against the
// exact projections [px].
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "measure/morphology.h"
#include "optikin/io/rover_io.h"
#include "optikin/measure/measurer.h"
#include "optikin/sim/renderer.h"
#include "optikin/sim/trajectory.h"

namespace optikin::measure {
namespace {

struct Frames {
  io::RoverSetup setup;
  std::vector<Image> images;
  std::vector<std::vector<double>> states;
};

const Frames& Rendered() {
  static const Frames f = [] {
    Frames out{io::ReadRoverSetup(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml"), {}, {}};
    const sim::Renderer r(out.setup.rover, out.setup.camera, sim::RenderOptions());
    const sim::Trajectory traj(out.setup.rover, sim::PresetOptions("short", 1));
    for (int k = 0; k < 12; ++k) {
      const double t = 2.0 + k / 15.0;
      out.states.push_back(traj.StateAt(t));
      out.images.push_back(
          r.Render(out.states.back().data(), traj.GroundAt(t), {}, std::uint64_t(k)));
    }
    return out;
  }();
  return f;
}

// Runs the measurer over the frames in order; counts measurements of `type` and, for tag
// corners, their squared pixel errors against the truth.
void Run(benchmark::State& state, const MeasureOptions& o, bool predicted, MeasurementType type) {
  const Frames& f = Rendered();
  Measurer meas(f.setup.rover, f.setup.camera, o);
  std::size_t k = 0, count = 0, frames = 0, by_detector = 0;
  double err2 = 0, nees = 0;
  std::size_t nerr = 0;
  // Per tag with all four corners: the squared mean of its corner errors (the tag's position
  // error) and the mean squared corner error; for independent corners the first would be a
  // quarter of the second.
  double tag_mean2 = 0, tag_corner2 = 0;
  std::size_t ntags = 0;
  // The errors of an edge's two end corners along the edge's normal: their correlation.
  double ends_ab = 0, ends_aa = 0, ends_bb = 0;
  // Per tag with all four corners, against the covariance reported for them jointly (with the
  // cross-covariances of corners that share an edge): the squared whitened error of the eight
  // values, and of the tag's mean position.
  double tag_nees = 0, tag_mean_nees = 0;
  // Corner errors along the outward diagonal from the tag's centre (> 0: the tag seen larger).
  double radial = 0;
  Vec2d mean_err = Vec2d::Zero();  // the corners' mean error in the fisheye image [px]
  double from_centre = 0;          // along the direction from the image centre [px]
  // Correction markers: their error along the way the marker moves as its wheel turns [px],
  // signed (> 0: the wheel read further turned than it is), and the angle it amounts to.
  double along = 0, along_rad = 0;
  std::size_t nalong = 0;
  MeasureTimes sum;
  for (auto _ : state) {
    const std::size_t i = k++ % f.images.size();
    if (i == 0) meas.Reset();
    const FrameMeasurements fm =
        meas.Measure(f.images[i], TimestampNs(i), predicted ? f.states[i].data() : nullptr);
    state.PauseTiming();
    ++frames;
    by_detector += std::size_t(fm.tags_by_detector);
    sum.tags_ms += fm.times.tags_ms;
    sum.colour_ms += fm.times.colour_ms;
    sum.treads_ms += fm.times.treads_ms;
    sum.correction_ms += fm.times.correction_ms;
    sum.flow_ms += fm.times.flow_ms;
    std::map<std::string, Measurement> truth;
    for (const auto& m : ProjectModelPoints(f.setup.rover, f.setup.camera, f.states[i].data()))
      truth[m.id] = m;
    if (type == MeasurementType::kCorrectionMarker) {
      for (const auto& m : fm.measurements) {
        if (m.type != type || !truth.count(m.id)) continue;
        const int s =
            f.setup.rover.joint_state_index[std::size_t(f.setup.rover.JointIndex(m.link_name))];
        std::vector<double> turned = f.states[i];
        turned[std::size_t(s)] += 1e-4;
        for (const auto& t : ProjectModelPoints(f.setup.rover, f.setup.camera, turned.data())) {
          if (t.id != m.id) continue;
          const Vec2d dir = (t.pixel - truth.at(m.id).pixel) / 1e-4;  // px per rad
          Vec2d uv;
          f.setup.camera.Project(m.obs.bearing, &uv);
          along += dir.normalized().dot(uv - truth.at(m.id).pixel);
          along_rad += dir.dot(uv - truth.at(m.id).pixel) / dir.squaredNorm();
          ++nalong;
        }
      }
    }
    std::map<std::string, std::vector<Vec2d>> tag_errors;  // corner errors by tag id
    std::map<std::string, std::vector<Vec2d>> tag_truth;   // their true pixels
    std::map<std::string, std::vector<std::pair<const Measurement*, Vec2d>>> tag_tangent;
    for (const auto& m : fm.measurements) {
      if (m.type != type) continue;
      ++count;
      if (type != MeasurementType::kTagCorner || !truth.count(m.id)) continue;
      Vec2d uv;
      f.setup.camera.Project(m.obs.bearing, &uv);
      err2 += (uv - truth.at(m.id).pixel).squaredNorm();
      tag_errors[m.id.substr(0, m.id.find(':'))].push_back(uv - truth.at(m.id).pixel);
      tag_truth[m.id.substr(0, m.id.find(':'))].push_back(truth.at(m.id).pixel);
      const Vec2d d = camera::TangentError(m.obs.tangent_basis, truth.at(m.id).obs.bearing);
      nees += d.dot(m.obs.cov_tangent.inverse() * d) / 2;
      tag_tangent[m.id.substr(0, m.id.find(':'))].push_back({&m, d});
      ++nerr;
    }
    for (const auto& [tag, e] : tag_errors) {
      if (e.size() != 4) continue;
      const Vec2d mean = 0.25 * (e[0] + e[1] + e[2] + e[3]);
      tag_mean2 += mean.squaredNorm();
      for (const Vec2d& x : e) tag_corner2 += 0.25 * x.squaredNorm();
      ++ntags;
      const auto& tt = tag_tangent.at(tag);
      Eigen::Matrix<double, 8, 8> C = Eigen::Matrix<double, 8, 8>::Zero();
      Eigen::Matrix<double, 8, 1> dd;
      Eigen::Matrix<double, 2, 8> T;  // the mean's tangent offset at corner 0's bearing
      for (int a = 0; a < 4; ++a) {
        const Measurement& ma = *tt[std::size_t(a)].first;
        C.block<2, 2>(2 * a, 2 * a) = ma.obs.cov_tangent;
        C.block<2, 2>(2 * a, 2 * ((a + 1) % 4)) = ma.cov_tangent_next;
        C.block<2, 2>(2 * ((a + 1) % 4), 2 * a) = ma.cov_tangent_next.transpose();
        C.block<2, 2>(2 * a, 2 * ((a + 2) % 4)) = ma.cov_tangent_opposite;
        dd.segment<2>(2 * a) = tt[std::size_t(a)].second;
        T.block<2, 2>(0, 2 * a) =
            0.25 * tt[0].first->obs.tangent_basis.transpose() * ma.obs.tangent_basis;
      }
      tag_nees += dd.dot(C.ldlt().solve(dd)) / 8;
      const Vec2d mean_t = T * dd;
      tag_mean_nees += mean_t.dot((T * C * T.transpose()).inverse() * mean_t) / 2;
      const std::vector<Vec2d>& p = tag_truth.at(tag);
      const Vec2d centre = 0.25 * (p[0] + p[1] + p[2] + p[3]);
      for (std::size_t j = 0; j < 4; ++j) radial += (p[j] - centre).normalized().dot(e[j]) / 4;
      mean_err += mean;
      from_centre += (centre - Vec2d(639.5, 511.5)).normalized().dot(mean);
      for (std::size_t j = 0; j < 4; ++j) {
        const Vec2d d = (p[(j + 1) % 4] - p[j]).normalized();
        const Vec2d nrm(-d.y(), d.x());
        const double a = nrm.dot(e[j]), b = nrm.dot(e[(j + 1) % 4]);
        ends_ab += a * b;
        ends_aa += a * a;
        ends_bb += b * b;
      }
    }
    state.ResumeTiming();
  }
  state.counters["ms_per_frame"] = benchmark::Counter(
      double(state.iterations()), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  const double n = double(std::max<std::size_t>(1, frames));
  state.counters["per_frame"] = double(count) / n;
  // Tracked tags that needed libapriltag (their edges not fitted from the prediction).
  if (type == MeasurementType::kTagCorner && predicted)
    state.counters["by_detector"] = double(by_detector) / n;
  // Each stage's own time (the Measurer's clocks), when it ran [ms].
  for (const auto& [name, ms] : {std::pair{"tags_ms", sum.tags_ms},
                                 {"colour_ms", sum.colour_ms},
                                 {"treads_ms", sum.treads_ms},
                                 {"correction_ms", sum.correction_ms},
                                 {"flow_ms", sum.flow_ms}})
    if (ms > 0) state.counters[name] = ms / n;
  if (nalong > 0) {
    state.counters["along_px"] = along / double(nalong);
    state.counters["along_mrad"] = 1e3 * along_rad / double(nalong);
  }
  if (nerr > 0) {
    state.counters["rms_px"] = std::sqrt(err2 / double(nerr));
    state.counters["nees_per_dof"] = nees / double(nerr);
  }
  // A tag's position error against what independent corners with the same error would give
  // (1: independent; below 1: the corners' errors cancel in the tag's position).
  if (ntags > 0 && tag_corner2 > 0)
    state.counters["tag_mean_vs_iid"] = std::sqrt(tag_mean2 / (0.25 * tag_corner2));
  if (ntags > 0) {
    state.counters["tag_nees_per_dof"] = tag_nees / double(ntags);
    state.counters["tag_mean_nees_per_dof"] = tag_mean_nees / double(ntags);
    state.counters["radial_px"] = radial / double(ntags);
    state.counters["mean_x_px"] = mean_err.x() / double(ntags);
    state.counters["mean_y_px"] = mean_err.y() / double(ntags);
    state.counters["from_centre_px"] = from_centre / double(ntags);
  }
  // -1..1; 0 for independent corners (docs/measurements.md, "Corners that share an edge").
  if (ends_aa > 0 && ends_bb > 0)
    state.counters["edge_ends_corr"] = ends_ab / std::sqrt(ends_aa * ends_bb);
}

MeasureOptions Only(bool tags, bool colour, bool correction, bool flow) {
  MeasureOptions o;
  o.tags = tags;
  o.colour = colour;
  o.correction = correction;
  o.flow = flow;
  return o;
}

void BM_TagsTracked(benchmark::State& s) {
  Run(s, Only(true, false, false, false), true, MeasurementType::kTagCorner);
}
// The same tracked tags with libapriltag in every view (TagOptions::fit_edges = false).
void BM_TagsTrackedByDetector(benchmark::State& s) {
  MeasureOptions o = Only(true, false, false, false);
  o.tag.fit_edges = false;
  Run(s, o, true, MeasurementType::kTagCorner);
}
void BM_TagsFullFrameDecimate2(benchmark::State& s) {
  Run(s, Only(true, false, false, false), false, MeasurementType::kTagCorner);
}
void BM_ColourMarkers(benchmark::State& s) {
  Run(s, Only(false, true, false, false), true, MeasurementType::kColourMarker);
}
void BM_CorrectionMarkers(benchmark::State& s) {
  Run(s, Only(false, false, true, false), true, MeasurementType::kCorrectionMarker);
}
void BM_WheelFlowFourWheels(benchmark::State& s) {
  Run(s, Only(false, false, false, true), true, MeasurementType::kFlow);
}
void BM_AllMeasurements(benchmark::State& s) {
  Run(s, MeasureOptions(), true, MeasurementType::kTagCorner);
}

BENCHMARK(BM_TagsTracked)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TagsTrackedByDetector)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TagsFullFrameDecimate2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ColourMarkers)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CorrectionMarkers)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WheelFlowFourWheels)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AllMeasurements)->Unit(benchmark::kMillisecond);
// The tracked tags on a second thread beside the rest (MeasureOptions::threads = 2).
void BM_AllMeasurementsTwoThreads(benchmark::State& s) {
  MeasureOptions o;
  o.threads = 2;
  Run(s, o, true, MeasurementType::kTagCorner);
}
BENCHMARK(BM_AllMeasurementsTwoThreads)->Unit(benchmark::kMillisecond)->UseRealTime();

// The measurer's square erosion (src/measure/morphology.h) beside cv::erode, which it replaced:
// the flow's 11 x 11 on a tread mask (55 x 168 cells), and the colour markers' 3 x 3, 5 x 5 and
// 9 x 9 on their 27 x 27 windows. Args: width, height, half.
cv::Mat Blob(int w, int h) {
  cv::Mat m(h, w, CV_8U, cv::Scalar(0));
  cv::ellipse(m, cv::Point(w / 2, h / 2), cv::Size(w / 2, h / 2), 0, 0, 360, cv::Scalar(255), -1);
  return m;
}
void BM_MorphSquare(benchmark::State& s) {
  const cv::Mat m = Blob(int(s.range(0)), int(s.range(1)));
  cv::Mat out(m.size(), CV_8U);
  for (auto _ : s) {
    MorphSquare(MorphOp::kErode, m.data, m.step, m.cols, m.rows, int(s.range(2)), out.data,
                out.step);
    benchmark::DoNotOptimize(out.data);
  }
}
void BM_CvErode(benchmark::State& s) {
  const cv::Mat m = Blob(int(s.range(0)), int(s.range(1)));
  const int k = 2 * int(s.range(2)) + 1;
  const cv::Mat element = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k));
  cv::Mat out;
  for (auto _ : s) {
    cv::erode(m, out, element);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_MorphSquare)->Args({55, 168, 5})->Args({27, 27, 1})->Args({27, 27, 4});
BENCHMARK(BM_CvErode)->Args({55, 168, 5})->Args({27, 27, 1})->Args({27, 27, 4});

}  // namespace
}  // namespace optikin::measure

BENCHMARK_MAIN();
