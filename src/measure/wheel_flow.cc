#include "wheel_flow.h"

#include <algorithm>
#include <cmath>
#include <opencv2/video/tracking.hpp>

#include "good_features.h"
#include "morphology.h"

namespace optikin::measure {

using kinematics::Rigid3d;

namespace {

constexpr int kFewTracks = 8;
// Rows [cells] between the predicted motion and standing still beyond which a track nearer to
// standing still is refused (Track).
constexpr double kStaticSeparation = 2.0;

// The row shift (material motion along the unrolled tread) that best matches the previous
// tread to this one: normalised cross-correlation of the cells both frames see, for integer
// shifts within +-range of `around`, refined by a parabola through the peak; on every
// `stride`-th row and column.
double SearchRowShift(const Unrolled& prev, const Unrolled& cur, double around, int range,
                      int stride) {
  const int min_cells = 800 / (stride * stride);  // 200 at every other row and column
  double best = -2, best_shift = around;
  std::vector<double> score(std::size_t(2 * range + 1), -2);
  const int c0 = int(std::lround(around));
  for (int k = -range; k <= range; ++k) {
    const int shift = c0 + k;
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    int n = 0;
    for (int i = 0; i < prev.img.rows; i += stride) {
      const int j = i + shift;
      if (j < 0 || j >= cur.img.rows) continue;
      const std::uint8_t *pa = prev.img.ptr<std::uint8_t>(i), *pb = cur.img.ptr<std::uint8_t>(j);
      const std::uint8_t *ma = prev.seen.ptr<std::uint8_t>(i), *mb = cur.seen.ptr<std::uint8_t>(j);
      for (int x = 0; x < prev.img.cols; x += stride) {
        if (!ma[x] || !mb[x]) continue;
        const double a = pa[x], b = pb[x];
        sa += a;
        sb += b;
        saa += a * a;
        sbb += b * b;
        sab += a * b;
        ++n;
      }
    }
    if (n < min_cells) continue;
    const double va = saa - sa * sa / n, vb = sbb - sb * sb / n;
    if (!(va > 0 && vb > 0)) continue;
    const double ncc = (sab - sa * sb / n) / std::sqrt(va * vb);
    score[std::size_t(k + range)] = ncc;
    if (ncc > best) {
      best = ncc;
      best_shift = shift;
    }
  }
  const int kb = int(std::lround(best_shift)) - c0 + range;
  if (best > -2 && kb > 0 && kb < 2 * range) {
    const double l = score[std::size_t(kb - 1)], c = score[std::size_t(kb)],
                 r = score[std::size_t(kb + 1)];
    const double den = l - 2 * c + r;
    if (l > -2 && r > -2 && den < 0) best_shift += 0.5 * (l - r) / den;
  }
  return best_shift;
}

}  // namespace

void WheelFlow::Prepare(Unrolled* u) const {
  if (!u->valid) return;
  cv::buildOpticalFlowPyramid(u->img, u->pyramid, cv::Size(opt_.window_px, opt_.window_px),
                              opt_.levels);
  const int hw = opt_.window_px / 2;
  const cv::Mat& seen = u->seen;
  cv::Mat& inner = u->inner;
  inner.create(seen.size(), CV_8U);
  MorphSquare(MorphOp::kErode, seen.data, seen.step, seen.cols, seen.rows, hw, inner.data,
              inner.step);
}

std::vector<bool> WheelFlow::AngleTracked() const {
  std::vector<bool> out;
  if (last_tracks_.size() != treads_.wheels().size()) return out;
  for (const int n : last_tracks_) out.push_back(n >= kFewTracks);
  return out;
}

void WheelFlow::Track(const std::vector<Unrolled>& unrolled, const std::vector<Rigid3d>& poses,
                      const double* state, const std::vector<double>& prev_state,
                      FrameMeasurements* fm) {
  if (prev_.size() != unrolled.size() || prev_state.size() != std::size_t(rover_.num_states())) {
    last_tracks_.clear();
    return;
  }
  std::vector<Rigid3d> prev_poses;
  kinematics::ForwardKinematics(rover_, prev_state.data(), &prev_poses);
  if (last_tracks_.size() != treads_.wheels().size())
    last_tracks_.assign(treads_.wheels().size(), 0);
  for (std::size_t wi = 0; wi < treads_.wheels().size(); ++wi) {
    const TreadWheel& w = treads_.wheels()[wi];
    const Unrolled &cur = unrolled[wi], &prev = prev_[wi];
    const int tracks_before = last_tracks_[wi];
    last_tracks_[wi] = 0;  // this frame's, counted below (none when the wheel is not tracked)
    if (!cur.valid || !prev.valid || cur.pyramid.empty() || prev.pyramid.empty()) continue;
    const Rigid3d cam_from_zero = treads_.CamFromWheelZero(poses, w);
    const Rigid3d prev_cam_from_zero = treads_.CamFromWheelZero(prev_poses, w);
    // The seed: a material point moves along the rows by the predicted rotation.
    const double dtheta = state[w.state] - prev_state[std::size_t(w.state)];
    double row_shift =
        (prev.phi0 - cur.phi0 + treads_.PhiSign(w) * dtheta) / treads_.Step(wi).first;
    if (tracks_before < kFewTracks) {
      // Up to 0.8 rad of wheel rotation either way of the prediction; coarse to fine: every
      // shift on every 4th row and column, then +-3 cells around the best on every other one
      // (a third of the work of the fine search over the whole range).
      const int range = std::min(int(0.8 / treads_.Step(wi).first), cur.img.rows / 2);
      row_shift = SearchRowShift(prev, cur, SearchRowShift(prev, cur, row_shift, range, 4), 3, 2);
    }
    // Where a point that does not turn with the wheel moves along the rows (the grids of the
    // two frames are centred on different angles).
    const double static_shift = (prev.phi0 - cur.phi0) / treads_.Step(wi).first;
    // Features only where the window is seen now and, moved by the predicted rotation, will
    // still be seen in this frame.
    cv::Mat mask(prev.inner.size(), CV_8U, cv::Scalar(0));
    const int hw = opt_.window_px / 2;
    const int shift = int(std::lround(row_shift));
    for (int i = std::max(0, -shift); i < std::min(mask.rows, cur.inner.rows - shift); ++i) {
      const std::uint8_t *a0 = prev.inner.ptr<std::uint8_t>(i),
                         *b0 = cur.inner.ptr<std::uint8_t>(i + shift);
      std::uint8_t* out = mask.ptr<std::uint8_t>(i);
      for (int j = 0; j < mask.cols; ++j) out[j] = a0[j] & b0[j];
    }
    // Corners only inside the mask's bounding box (cornerMinEigenVal runs over all it is given).
    const cv::Rect area = cv::boundingRect(mask);
    if (area.width < 3 || area.height < 3) continue;
    const std::vector<cv::Point2f> a =
        GoodFeatures(prev.img, mask, area, opt_.max_features, 0.01, 3);
    if (a.empty()) continue;
    std::vector<cv::Point2f> b(a.size());
    for (std::size_t i = 0; i < a.size(); ++i)
      b[i] = cv::Point2f(a[i].x, a[i].y + float(row_shift));
    const cv::Size win(opt_.window_px, opt_.window_px);
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 8, 0.02);
    std::vector<std::uint8_t> st, st_back;
    std::vector<float> err, err_back;
    cv::calcOpticalFlowPyrLK(prev.pyramid, cur.pyramid, a, b, st, err, win, opt_.levels, term,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    // Forward-only checks first, so the backward track runs only for features that can still
    // be kept (a track is kept when it passes all of them; each feature is tracked on its
    // own, so the order changes no result).
    std::vector<std::size_t> kept;
    std::vector<cv::Point2f> kept_b, back;
    kept.reserve(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!st[i]) continue;
      // Far from the predicted motion: something that does not turn with the tread (a part
      // in front of it) or a neighbouring grouser.
      if (std::hypot(b[i].x - a[i].x, b[i].y - a[i].y - float(row_shift)) > opt_.gate_px) continue;
      // Nearer to standing still than to the predicted motion: a shadow or a part of the rover
      // that moves with the axle but does not turn with the wheel. The gate alone lets such a
      // point through whenever the wheel turns by less than the gate in a frame (an inner
      // wheel at full steering), and a few of them stall the estimate of that wheel.
      const double dy = double(b[i].y - a[i].y);
      if (std::abs(row_shift - static_shift) > kStaticSeparation &&
          std::abs(dy - static_shift) < std::abs(dy - row_shift))
        continue;
      const int bx = int(std::lround(b[i].x)), by = int(std::lround(b[i].y));
      if (bx < hw || by < hw || bx >= cur.img.cols - hw || by >= cur.img.rows - hw) continue;
      if (!cur.seen.at<std::uint8_t>(by, bx)) continue;
      kept.push_back(i);
      kept_b.push_back(b[i]);
      back.push_back(a[i]);
    }
    if (kept.empty()) continue;
    // The backward track starts where the feature was (a consistent track comes straight back
    // there) and needs no coarser level: half the cost of the forward one. On dataset1 and
    // dataset3 the estimates moved within their noise (docs/measurements.md).
    cv::calcOpticalFlowPyrLK(cur.pyramid, prev.pyramid, kept_b, back, st_back, err_back, win, 0,
                             term, cv::OPTFLOW_USE_INITIAL_FLOW);
    int track = 0;
    for (std::size_t k = 0; k < kept.size(); ++k) {
      const std::size_t i = kept[k];
      if (!st_back[k]) continue;
      if (std::hypot(back[k].x - a[i].x, back[k].y - a[i].y) > opt_.fb_px) continue;
      const int bx = int(std::lround(b[i].x)), by = int(std::lround(b[i].y));
      // Back to the image: each end through its own frame's geometry.
      auto pixel = [&](const Rigid3d& T, const Unrolled& u, double col, double row, Vec2d* uv) {
        return cam_.Project(
            Vec3d(T * Treads::TreadPoint(w, treads_.Phi(u, row, wi), treads_.X(u, col, wi))), uv);
      };
      Measurement m;
      if (!pixel(prev_cam_from_zero, prev, a[i].x, a[i].y, &m.pixel_prev) ||
          !pixel(cam_from_zero, cur, b[i].x, b[i].y, &m.pixel))
        continue;
      // Covariance: image noise over the window's structure tensor, in grid cells, then
      // through the grid-to-image Jacobian.
      Mat2d G = Mat2d::Zero();  // central differences over the window
      for (int y = by - hw + 1; y < by + hw; ++y) {
        const std::uint8_t* row = cur.img.ptr<std::uint8_t>(y);
        const std::uint8_t *up = cur.img.ptr<std::uint8_t>(y - 1),
                           *down = cur.img.ptr<std::uint8_t>(y + 1);
        for (int x = bx - hw + 1; x < bx + hw; ++x) {
          const double ix = 0.5 * (double(row[x + 1]) - double(row[x - 1]));
          const double iy = 0.5 * (double(down[x]) - double(up[x]));
          G(0, 0) += ix * ix;
          G(0, 1) += ix * iy;
          G(1, 1) += iy * iy;
        }
      }
      G(1, 0) = G(0, 1);
      if (!(G.determinant() > 1e-6)) continue;
      // Image noise from the residual LK leaves (with a floor), over the structure tensor, plus
      // a floor for the tread's departure from a plain cylinder (grousers). Scaled on rendered
      // logs so the whitened error against the truth has chi2/dof ~1 (it was 3.3 with 1.25 x
      // err, floor 1.5 DN and 0.05 cells).
      const double noise = std::max(2.5, 2.0 * double(err[i]));  // [DN]
      const Mat2d cov_cell = noise * noise * G.inverse() + 0.15 * 0.15 * Mat2d::Identity();
      Vec2d du, dv;
      if (!pixel(cam_from_zero, cur, b[i].x + 0.5, b[i].y, &du) ||
          !pixel(cam_from_zero, cur, b[i].x, b[i].y + 0.5, &dv))
        continue;
      Mat2d J;
      J.col(0) = (du - m.pixel) / 0.5;
      J.col(1) = (dv - m.pixel) / 0.5;
      m.type = MeasurementType::kFlow;
      m.link = w.link;
      m.link_name = rover_.links[std::size_t(w.link)].name;
      m.id = m.link_name + ":" + std::to_string(track++);
      if (!camera::PixelToBearing(cam_, m.pixel, J * cov_cell * J.transpose(), &m.obs)) continue;
      if (!cam_.Unproject(m.pixel_prev, &m.bearing_prev)) continue;
      fm->measurements.push_back(m);
      ++last_tracks_[wi];
    }
  }
}

}  // namespace optikin::measure
