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
// What two edges' distance apart `span` says of their midpoint against the marker's size
// `expected` [cells]: two edges with independent errors of sd s are typically s sqrt(2) further
// apart or closer than they should be, and their midpoint s / sqrt(2) off, so d / 2 for a misfit
// d. What moves them: a shadow on one side, a lit rim, a blur the threshold takes unevenly (the
// randomised worlds' markers were 0.001-0.008 rad off, scattered or biased per wheel, against a
// sd of 0.05 px taken before).
double MarkerMisfit(double span, double expected) { return 0.5 * std::abs(span - expected); }
// A patch's edges: the step across each, marker over tread, at least this.
constexpr double kPatchEdgeRatio = 1.5;
// A stripe fainter than `brightness` (CorrectionMarkerOptions::stripe_brightness and up), as
// FindStripe tells it from grousers, shadows between them and ramps of light: the rows between
// its steps stay kStripePlateau of the way up each; they lie off a straight line by under
// kStripeFlat of the step (paint is flat, a grouser peaks); some row-to-row change across each
// edge is kStripeSharp of the step (a ramp of light is not an edge). Measured on the randomised
// worlds with the truth's prediction (docs/measurements.md).
constexpr double kStripePlateau = 0.7, kStripeFlat = 0.25, kStripeSharp = 0.2;

// Where a step in `p` from the darker outside to the brighter inside crosses halfway between
// the two levels beside it: `edge` is the first index the threshold took as inside, `dir` the
// way inward (+1 or -1). The levels are read 3-4 cells out and 3-4 cells in (past the blur),
// the crossing is searched within 2 cells of `edge` (the threshold is a fifth of the way up);
// no crossing unless the inside is `min_ratio` times the outside.
bool HalfCrossing(const std::vector<double>& p, int edge, int dir, double min_ratio, double* at) {
  const auto in = [&](int k) { return k >= 0 && k < int(p.size()) && p[std::size_t(k)] >= 0; };
  for (int k = 2; k <= 4; ++k)
    if (!in(edge - dir * k) || !in(edge + dir * k)) return false;
  const double outside = 0.5 * (p[std::size_t(edge - 3 * dir)] + p[std::size_t(edge - 4 * dir)]);
  const double inside = 0.5 * (p[std::size_t(edge + 3 * dir)] + p[std::size_t(edge + 4 * dir)]);
  if (!(inside > min_ratio * outside)) return false;  // no clear step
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

bool CorrectionMarkerFinder::MarkerEdges(const Unrolled& u, const cv::Rect& comp, bool along_rows,
                                         double min_ratio, double* centre, double* span) {
  constexpr int kPad = 5;
  const int n = along_rows ? comp.height : comp.width;
  const int m0 = along_rows ? comp.x : comp.y, m = along_rows ? comp.width : comp.height;
  const int a0 = m0 + int(std::ceil(0.2 * m)), a1 = m0 + m - 1 - int(std::ceil(0.2 * m));
  if (a1 < a0) return false;
  const int start = (along_rows ? comp.y : comp.x) - kPad;
  std::vector<double> p(std::size_t(n + 2 * kPad), -1.0);
  for (int k = 0; k < n + 2 * kPad; ++k) {
    const int i = start + k;
    double sum = 0;
    bool ok = i >= 0 && i < (along_rows ? u.lin.rows : u.lin.cols);
    for (int a = a0; ok && a <= a1; ++a) {
      const int r = along_rows ? i : a, c = along_rows ? a : i;
      ok = u.seen.at<std::uint8_t>(r, c) != 0;
      sum += u.lin.at<float>(r, c);
    }
    if (ok) p[std::size_t(k)] = sum / (a1 - a0 + 1);
  }
  double lo = 0, hi = 0;
  if (!HalfCrossing(p, kPad, +1, min_ratio, &lo) ||
      !HalfCrossing(p, kPad + n - 1, -1, min_ratio, &hi))
    return false;
  *centre = start + 0.5 * (lo + hi);
  if (span) *span = hi - lo;
  return true;
}

bool CorrectionMarkerFinder::MarkerCentre(const Unrolled& u, const cv::Rect& comp, double* row,
                                          double* col) {
  double r = 0, c = 0;
  if (!MarkerEdges(u, comp, true, kPatchEdgeRatio, &r) ||
      !MarkerEdges(u, comp, false, kPatchEdgeRatio, &c))
    return false;
  *row = r;
  *col = c;
  return true;
}

bool CorrectionMarkerFinder::FindPatch(const Unrolled& u, double expected, double dphi,
                                       cv::Rect* comp, double* row, double* col,
                                       double* area) const {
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
  if (box.area() <= 0) return false;
  const cv::Rect roi = cv::Rect(box.x - 3, box.y - 3, box.width + 6, box.height + 6) &
                       cv::Rect(0, 0, bright.cols, bright.rows);
  cv::Mat near = bright(roi);
  cv::morphologyEx(near, near, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  near &= u.seen(roi);
  std::vector<int> labels;
  std::vector<Component> comps;
  LabelComponents(near.data, near.cols, near.rows, near.step, &labels, &comps);
  // The marker's size on the grid is known: a component of another size is not all of it
  // (cut by the arc's edge or by something in front) or not it.
  const Component* best = nullptr;
  for (const Component& c : comps) {
    const double a = c.area;
    if (a < 0.8 * expected || a > 1.25 * expected + 4) continue;
    if (!best || c.area > best->area) best = &c;
  }
  if (!best) return false;
  *comp = cv::Rect(roi.x + best->left, roi.y + best->top, best->width, best->height);
  *row = roi.y + best->cy;
  *col = roi.x + best->cx;
  *area = best->area;
  return true;
}

bool CorrectionMarkerFinder::FindStripe(const Unrolled& u, double length_rows,
                                        const CorrectionMarkerOptions& opt, cv::Rect* comp) {
  // The rows' mean level over the seen cells of their middle 60% (-1: a row not all seen).
  const int rows = u.lin.rows, c0 = int(std::ceil(0.2 * u.lin.cols)),
            c1 = u.lin.cols - 1 - int(std::ceil(0.2 * u.lin.cols));
  if (c1 < c0) return false;
  std::vector<double> p(std::size_t(rows), -1.0);
  for (int i = 0; i < rows; ++i) {
    double sum = 0;
    bool ok = true;
    for (int j = c0; j <= c1 && ok; ++j) {
      ok = u.seen.at<std::uint8_t>(i, j) != 0;
      sum += u.lin.at<float>(i, j);
    }
    if (ok) p[std::size_t(i)] = sum / (c1 - c0 + 1);
  }
  const auto level = [&](int from, int to) {  // the mean of rows [from, to], -1 if any unseen
    double sum = 0;
    for (int k = from; k <= to; ++k) {
      if (k < 0 || k >= rows || !(p[std::size_t(k)] >= 0)) return -1.0;
      sum += p[std::size_t(k)];
    }
    return sum / (to - from + 1);
  };
  // A rise at row a and a fall at row b = a + length (within -20% and +25%), each a step of
  // at least stripe_brightness over the tread beside it (3-4 rows out against 2-3 rows in).
  // At `brightness` and more every row between is brighter than the tread on both sides. A
  // fainter stripe (world 4 of the randomised worlds: a white stripe on a light tread, ~1.6x
  // it, never found at 2x) must look like paint, which grousers, the shadows between them and
  // ramps of light mimic at such contrasts: its rows a plateau (kStripePlateau of the way up
  // each step, interpolated from one to the other as the light may fall off across it) and
  // flat (kStripeFlat), its edges sharp (kStripeSharp), and it alone of its kind on the arc.
  const double k = opt.stripe_brightness;
  // Paint is flat: the rows between the steps off a straight line (the light's slope) by
  // under kStripeFlat of the step; a grouser of the marker's length peaks.
  const auto FlatTop = [&](int a, int b, double step) {
    const int i0 = a + 2, i1 = b - 2;
    if (i1 - i0 < 2) return true;
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const int n = i1 - i0 + 1;
    for (int i = i0; i <= i1; ++i) {
      const double y = p[std::size_t(i)];
      sx += i;
      sy += y;
      sxx += double(i) * i;
      sxy += i * y;
    }
    const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx), icpt = (sy - slope * sx) / n;
    for (int i = i0; i <= i1; ++i)
      if (std::abs(p[std::size_t(i)] - (icpt + slope * i)) > kStripeFlat * step) return false;
    return true;
  };
  // An edge is a step: some row-to-row change across it is kStripeSharp of the whole; a ramp
  // of light is not.
  const auto SharpStep = [&](int e, int dir, double step) {
    double most = 0;
    for (int i = e - 4 * dir; i != e + 3 * dir; i += dir) {
      if (!(p[std::size_t(i)] >= 0 && p[std::size_t(i + dir)] >= 0)) return false;  // unseen
      most = std::max(most, p[std::size_t(i + dir)] - p[std::size_t(i)]);           // inward
    }
    return most >= kStripeSharp * step;
  };
  struct Candidate {
    int a, b;
    double score;
  };
  std::vector<Candidate> found;
  const int lo = int(std::floor(0.8 * length_rows)), hi = int(std::ceil(1.25 * length_rows));
  for (int a = 4; a + lo + 4 < rows; ++a) {
    const double out_a = level(a - 4, a - 3), in_a = level(a + 2, a + 3);
    if (!(out_a > 0 && in_a > k * out_a)) continue;
    for (int b = a + lo; b <= a + hi && b + 4 < rows; ++b) {
      const double in_b = level(b - 3, b - 2), out_b = level(b + 3, b + 4);
      if (!(out_b > 0 && in_b > k * out_b)) continue;
      const double score = std::min(in_a / out_a, in_b / out_b);
      if (score >= opt.brightness) {  // bright: every row between above the tread beside it
        double inside = HUGE_VAL;
        for (int i = a + 2; i <= b - 2; ++i) inside = std::min(inside, p[std::size_t(i)]);
        if (!(inside > std::max(out_a, out_b))) continue;
      } else {  // faint: a flat plateau between two sharp steps
        // The floor: kStripePlateau of the way up each step, interpolated between them.
        const double floor_a = out_a + kStripePlateau * (in_a - out_a),
                     floor_b = out_b + kStripePlateau * (in_b - out_b);
        bool plateau = true;
        for (int i = a + 2; i <= b - 2 && plateau; ++i)
          plateau = p[std::size_t(i)] > floor_a + (floor_b - floor_a) * (i - a) / double(b - a);
        if (!plateau || !FlatTop(a, b, std::min(in_a - out_a, in_b - out_b)) ||
            !SharpStep(a, +1, in_a - out_a) || !SharpStep(b, -1, in_b - out_b))
          continue;
      }
      found.push_back({a, b, score});
    }
  }
  if (found.empty()) return false;
  const Candidate best =
      *std::max_element(found.begin(), found.end(),
                        [](const Candidate& x, const Candidate& y) { return x.score < y.score; });
  // Below `brightness` a stripe must be the only one of its kind on the arc: a grouser as
  // long as the marker (world 19: 24 mm markers, 23 grousers) rises, stays and falls like it,
  // and its neighbours do too; the marker stands out from the next best thing by half again
  // its contrast.
  if (best.score < opt.brightness) {
    double second = 1;
    for (const Candidate& c : found)
      if (c.b < best.a || c.a > best.b) second = std::max(second, c.score);
    if (!(best.score - 1 >= 1.5 * (second - 1))) return false;
  }
  *comp = cv::Rect(c0, best.a, c1 - c0 + 1, best.b - best.a + 1);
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
                                  const std::vector<bool>& angle_tracked, FrameMeasurements* fm) {
  found_.resize(treads_.wheels().size(), false);
  unmet_.resize(treads_.wheels().size(), 0);
  for (std::size_t wi = 0; wi < treads_.wheels().size(); ++wi) {
    const TreadWheel& w = treads_.wheels()[wi];
    const Unrolled& u = unrolled[wi];
    if (w.markers.empty() || !u.valid) continue;
    const bool everywhere = !found_[wi] || unmet_[wi] >= kUnmetFramesBeforeSearchingAll;
    const bool predicted_here = MarkerCanBeSeen(u, wi, state, angle_tracked);
    if (!everywhere && !predicted_here) continue;
    if (predicted_here) ++unmet_[wi];  // unmet until a marker of this wheel is measured below
    const auto [dphi, dx] = treads_.Step(wi);
    const kinematics::CorrectionMarker& cm = w.markers.front();
    const Rigid3d T = treads_.CamFromWheelZero(poses, w);
    cv::Rect comp;
    double row = 0, col = 0, area = 0;
    bool row_from_edges = false, from_edges = false;
    const double length_rows = cm.length / w.cyl.radius / dphi, width_cols = cm.width / dx;
    double span_rows = length_rows, span_cols = width_cols;  // as measured between the edges
    if (cm.width > 0.8 * w.cyl.width) {
      // A stripe across (nearly) the whole tread: its leading and trailing edges, its middle
      // across the tread the wheel's (it has no side edges to read).
      if (!FindStripe(u, length_rows, opt_, &comp)) continue;
      row_from_edges = MarkerEdges(u, comp, true, opt_.stripe_brightness, &row, &span_rows);
      if (!row_from_edges) continue;
      col = 0.5 * (u.lin.cols - 1);
      area = comp.area();
    } else {
      if (!FindPatch(u, length_rows * width_cols, dphi, &comp, &row, &col, &area)) continue;
      // The centre from the marker's four edges, each where the profile across it crosses
      // halfway between the tread and the marker beside it; the thresholded component's
      // centroid when an edge is not found (a neighbour too close, the grid's end).
      row_from_edges = MarkerEdges(u, comp, true, kPatchEdgeRatio, &row, &span_rows);
      from_edges = MarkerEdges(u, comp, false, kPatchEdgeRatio, &col, &span_cols) && row_from_edges;
    }
    const double phi = treads_.Phi(u, row, wi), x = treads_.X(u, col, wi);
    if (Treads::Facing(T, w, phi, x) < kCorrectionMarkerMinCos) continue;
    Measurement m;
    m.type = MeasurementType::kCorrectionMarker;
    m.link = w.link;
    m.link_name = rover_.links[std::size_t(w.link)].name;
    m.id = m.link_name + ":correction";
    m.p_in_link = Treads::TreadPoint(w, cm.angle, 0);
    Vec2d next_row, next_col;  // a cell on along the turn and across the tread
    if (!cam_.Project(Vec3d(T * Treads::TreadPoint(w, phi, x)), &m.pixel) ||
        !cam_.Project(Vec3d(T * Treads::TreadPoint(w, phi + dphi, x)), &next_row) ||
        !cam_.Project(Vec3d(T * Treads::TreadPoint(w, phi, x + dx)), &next_col))
      continue;
    // The centre's noise. The edges are found to kMarkerEdgeSigmaCells of a pixel (the grid's
    // cells are about pixels; resampled finer, they add nothing), or the thresholded
    // component's centroid to centroid_sigma; and where the two edges' distance apart
    // disagrees with the marker's size, the centre is in doubt by half the misfit along that
    // axis of the tread (MarkerEdgeSigma), taken into pixels through the grid's cells there.
    const double centroid_sigma = std::max(0.2, 1.2 / std::sqrt(area));
    const double floor_px = from_edges ? kMarkerEdgeSigmaCells : centroid_sigma;
    const double misfit_along = row_from_edges ? MarkerMisfit(span_rows, length_rows) : 0.0;
    const double misfit_across = from_edges ? MarkerMisfit(span_cols, width_cols) : 0.0;
    Mat2d cells_to_px;
    cells_to_px << next_row - m.pixel, next_col - m.pixel;
    const Mat2d cov_px =
        floor_px * floor_px * Mat2d::Identity() +
        cells_to_px *
            Vec2d(misfit_along * misfit_along, misfit_across * misfit_across).asDiagonal() *
            cells_to_px.transpose();
    const double along_sigma =
        row_from_edges ? std::hypot(kMarkerEdgeSigmaCells, misfit_along) : centroid_sigma;
    if (!camera::PixelToBearing(cam_, m.pixel, cov_px, &m.obs)) continue;
    // The marker (material angle a) is seen at phi = a + sign * theta.
    double theta = std::remainder(treads_.PhiSign(w) * (phi - cm.angle), 2 * kPi);
    if (theta < 0) theta += 2 * kPi;
    m.wheel_angle = theta;
    m.wheel_angle_sigma = along_sigma * dphi;
    fm->measurements.push_back(m);
    found_[wi] = true;
    unmet_[wi] = 0;
  }
}

}  // namespace optikin::measure
