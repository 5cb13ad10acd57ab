#include "correction_markers.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "components.h"
#include "optikin/measure/measurer.h"

namespace optikin::measure {

using kinematics::Rigid3d;

namespace {

// A correction marker's centre from its edges: its noise per axis [cells].
constexpr double kMarkerEdgeSigmaCells = 0.05;
// Wheel angle [rad] beyond which a correction marker predicted off the seen arc is not
// searched for, once the wheel's flow tracks it.
constexpr double kCorrectionSearchMargin = 0.3;

// Where a step in `p` from the darker outside to the brighter inside crosses halfway between
// the two levels beside it: `edge` is the first index the threshold took as inside, `dir` the
// way inward (+1 or -1). The levels are read 3-4 cells out and 3-4 cells in (past the blur),
// the crossing is searched within 2 cells of `edge` (the threshold is a fifth of the way up).
bool HalfCrossing(const std::vector<double>& p, int edge, int dir, double* at) {
  const auto in = [&](int k) { return k >= 0 && k < int(p.size()) && p[std::size_t(k)] >= 0; };
  for (int k = 2; k <= 4; ++k)
    if (!in(edge - dir * k) || !in(edge + dir * k)) return false;
  const double outside = 0.5 * (p[std::size_t(edge - 3 * dir)] + p[std::size_t(edge - 4 * dir)]);
  const double inside = 0.5 * (p[std::size_t(edge + 3 * dir)] + p[std::size_t(edge + 4 * dir)]);
  if (!(inside > 1.5 * outside)) return false;  // no clear step
  const double half = 0.5 * (inside + outside);
  // From the outside in: the first pair of cells that brackets the half level.
  for (int k = edge - 2 * dir; k != edge + 2 * dir; k += dir) {
    const double a = p[std::size_t(k)], b = p[std::size_t(k + dir)];
    if (a < half && b >= half) {
      *at = k + dir * (half - a) / (b - a);
      return true;
    }
  }
  return false;
}

}  // namespace

bool CorrectionMarkerFinder::MarkerCentre(const Unrolled& u, const cv::Rect& comp, double* row,
                                          double* col) {
  constexpr int kPad = 5;
  const auto profile = [&](bool along_rows, std::vector<double>* out) {
    const int n = along_rows ? comp.height : comp.width;
    const int m0 = along_rows ? comp.x : comp.y, m = along_rows ? comp.width : comp.height;
    const int a0 = m0 + int(std::ceil(0.2 * m)), a1 = m0 + m - 1 - int(std::ceil(0.2 * m));
    if (a1 < a0) return false;
    const int start = (along_rows ? comp.y : comp.x) - kPad;
    out->assign(std::size_t(n + 2 * kPad), -1.0);
    for (int k = 0; k < n + 2 * kPad; ++k) {
      const int i = start + k;
      double sum = 0;
      bool ok = i >= 0 && i < (along_rows ? u.lin.rows : u.lin.cols);
      for (int a = a0; ok && a <= a1; ++a) {
        const int r = along_rows ? i : a, c = along_rows ? a : i;
        ok = u.seen.at<std::uint8_t>(r, c) != 0;
        sum += u.lin.at<float>(r, c);
      }
      if (ok) (*out)[std::size_t(k)] = sum / (a1 - a0 + 1);
    }
    return true;
  };
  std::vector<double> p;
  double top = 0, bottom = 0, left = 0, right = 0;
  if (!profile(true, &p) || !HalfCrossing(p, kPad, +1, &top) ||
      !HalfCrossing(p, kPad + comp.height - 1, -1, &bottom))
    return false;
  if (!profile(false, &p) || !HalfCrossing(p, kPad, +1, &left) ||
      !HalfCrossing(p, kPad + comp.width - 1, -1, &right))
    return false;
  *row = comp.y - kPad + 0.5 * (top + bottom);
  *col = comp.x - kPad + 0.5 * (left + right);
  return true;
}

// True when the marker can be on the seen arc of wheel wi: always while the wheel's flow had
// few tracks (start-up, or an estimate that lost the wheel: its angle is not trusted);
// otherwise when its predicted place is within the marker's half length and
// kCorrectionSearchMargin of the arc. A wheel whose estimate drifted by less than the arc's
// width (~2 rad) still meets its marker: both are on the arc in some frames.
bool CorrectionMarkerFinder::MarkerCanBeSeen(const Unrolled& u, std::size_t wi, const double* state,
                                             const std::vector<bool>& angle_tracked) const {
  const TreadWheel& w = treads_.wheels()[wi];
  if (!(wi < angle_tracked.size() && angle_tracked[wi])) return true;
  const kinematics::CorrectionMarker& cm = w.markers.front();
  const double dphi = treads_.Step(wi).first;
  const double phi =
      cm.angle + treads_.PhiSign(w) * state[w.state];  // where the marker is predicted
  const double mid = treads_.Phi(u, 0.5 * (u.seen_r0 + u.seen_r1), wi);
  const double half = 0.5 * (u.seen_r1 - u.seen_r0 + 1) * dphi;
  return std::abs(std::remainder(phi - mid, 2 * kPi)) <=
         half + 0.5 * cm.length / w.cyl.radius + kCorrectionSearchMargin;
}

void CorrectionMarkerFinder::Find(const std::vector<Unrolled>& unrolled,
                                  const std::vector<Rigid3d>& poses, const double* state,
                                  const std::vector<bool>& angle_tracked,
                                  FrameMeasurements* fm) const {
  for (std::size_t wi = 0; wi < treads_.wheels().size(); ++wi) {
    const TreadWheel& w = treads_.wheels()[wi];
    const Unrolled& u = unrolled[wi];
    if (w.markers.empty() || !u.valid || !MarkerCanBeSeen(u, wi, state, angle_tracked)) continue;
    const auto [dphi, dx] = treads_.Step(wi);
    // The bare tread's level per row: the 10th percentile of the row (the marker and its
    // blurred rim cover up to ~80% of its width), then the median over +-0.1 rad (grousers,
    // bright rows, fill under half of such a window; the lighting changes fast near the
    // terminator, so the window stays short).
    const std::vector<float> base = Treads::RowLevels(u, 0.1, int(0.1 / dphi), false);
    cv::Mat bright(u.lin.size(), CV_8U, cv::Scalar(0));
    for (int i = 0; i < u.lin.rows; ++i) {
      const float level = float(opt_.brightness) * base[std::size_t(i)];
      if (!(level > 0)) continue;
      const float* l = u.lin.ptr<float>(i);
      const std::uint8_t* seen = u.seen.ptr<std::uint8_t>(i);
      std::uint8_t* out = bright.ptr<std::uint8_t>(i);
      for (int j = 0; j < u.lin.cols; ++j)
        if (seen[j] && l[j] > level) out[j] = 255;
    }
    // Close small gaps (a lighting terminator or a grouser edge across the marker), then the
    // connected parts: both only around the bright cells (a closing stays inside their bounding
    // box; the 5 x 5 element reads 2 cells beyond it).
    const cv::Rect box = cv::boundingRect(bright);
    if (box.area() <= 0) continue;
    const cv::Rect roi = cv::Rect(box.x - 3, box.y - 3, box.width + 6, box.height + 6) &
                         cv::Rect(0, 0, bright.cols, bright.rows);
    cv::Mat near = bright(roi);
    cv::morphologyEx(near, near, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
    near &= u.seen(roi);
    std::vector<int> labels;
    std::vector<Component> comps;
    LabelComponents(near.data, near.cols, near.rows, near.step, &labels, &comps);
    const kinematics::CorrectionMarker& cm = w.markers.front();
    // The marker's size on the grid is known: a component of another size is not all of it
    // (cut by the arc's edge or by something in front) or not it.
    const double expected = (cm.length / w.cyl.radius / dphi) * (cm.width / dx);
    const Rigid3d T = treads_.CamFromWheelZero(poses, w);
    const Component* best = nullptr;
    for (const Component& c : comps) {
      const double area = c.area;
      if (area < 0.8 * expected || area > 1.25 * expected + 4) continue;
      if (!best || c.area > best->area) best = &c;
    }
    if (!best) continue;
    // The centre from the marker's four edges, each where the profile across it crosses
    // halfway between the tread and the marker beside it; the thresholded component's centroid
    // when an edge is not found (a neighbour too close, the grid's end).
    const cv::Rect comp(roi.x + best->left, roi.y + best->top, best->width, best->height);
    double row = roi.y + best->cy, col = roi.x + best->cx;
    const bool from_edges = MarkerCentre(u, comp, &row, &col);
    const double phi = treads_.Phi(u, row, wi), x = treads_.X(u, col, wi);
    if (Treads::Facing(T, w, phi, x) < kCorrectionMarkerMinCos) continue;
    Measurement m;
    m.type = MeasurementType::kCorrectionMarker;
    m.link = w.link;
    m.link_name = rover_.links[std::size_t(w.link)].name;
    m.id = m.link_name + ":correction";
    m.p_in_link = Treads::TreadPoint(w, cm.angle, 0);
    if (!cam_.Project(Vec3d(T * Treads::TreadPoint(w, phi, x)), &m.pixel)) continue;
    // Centroid noise in cells (about pixels), and the same as an angle.
    const double area = best->area;
    const double sigma_cells =
        from_edges ? kMarkerEdgeSigmaCells : std::max(0.2, 1.2 / std::sqrt(area));
    if (!FromPixel(cam_, m.pixel, sigma_cells, &m.obs)) continue;
    // The marker (material angle a) is seen at phi = a + sign * theta.
    double theta = std::remainder(treads_.PhiSign(w) * (phi - cm.angle), 2 * kPi);
    if (theta < 0) theta += 2 * kPi;
    m.wheel_angle = theta;
    m.wheel_angle_sigma = sigma_cells * dphi;
    fm->measurements.push_back(m);
  }
}

}  // namespace optikin::measure
