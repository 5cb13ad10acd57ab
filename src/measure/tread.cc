#include "tread.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "grid_map.h"
#include "optikin/core/error.h"

namespace optikin::measure {

using kinematics::Rigid3d;

namespace {
// A low rank below which RowLevels keeps the smallest values in order instead of selecting.
constexpr std::size_t kSmallRank = 16;
}  // namespace

Treads::Treads(const kinematics::RoverModel& rover, const camera::Camera& cam,
               const TreadOptions& options, const Linearizer& lin)
    : rover_(rover), cam_(cam), opt_(options), lin_(lin) {
  for (std::size_t l = 0; l < rover_.links.size(); ++l) {
    if (!rover_.links[l].wheel) continue;
    TreadWheel w;
    w.link = int(l);
    for (std::size_t j = 0; j < rover_.joints.size(); ++j)
      if (rover_.joint_child_link[j] == int(l)) w.joint = int(j);
    if (w.joint >= 0) {
      w.state = rover_.joint_state_index[std::size_t(w.joint)];
      w.parent = rover_.joint_parent_link[std::size_t(w.joint)];
    }
    w.cyl = *rover_.links[l].wheel;
    w.markers = rover_.links[l].correction_markers;
    if (w.joint >= 0 && w.state >= 0 &&
        rover_.joints[std::size_t(w.joint)].type == kinematics::JointType::kRevolute) {
      // The tread is a cylinder about the wheel link's x axis: the wheel must spin about it.
      if (std::abs(rover_.joints[std::size_t(w.joint)].axis.normalized()[0]) < 0.999)
        throw UnsupportedError("rover '" + rover_.name + "', joint '" +
                               rover_.joints[std::size_t(w.joint)].name +
                               "': a wheel joint must turn about the wheel's x axis (the "
                               "tread cylinder's axis)");
      wheels_.push_back(w);
    }
  }
  // The grid steps from the nominal pose: about one image pixel per cell.
  const std::vector<double> zero(std::size_t(rover_.num_states()), 0.0);
  std::vector<Rigid3d> poses;
  kinematics::ForwardKinematics(rover_, zero.data(), &poses);
  for (const TreadWheel& w : wheels_) {
    const Rigid3d T = CamFromWheelZero(poses, w);
    const double cells_per_m =
        std::max(PixelsPerRadian(cam_, T.t.normalized()), 1.0) / T.t.norm() / opt_.px_per_cell;
    const double dphi = 1.0 / (cells_per_m * w.cyl.radius);
    step_.push_back({dphi, 1.0 / cells_per_m});
    // Rows: the arc facing the camera at the nominal pose, with a third more for other
    // poses, at most half a turn.
    int facing = 0;
    for (int k = 0; k < 360; ++k) facing += Facing(T, w, 2 * kPi * k / 360, 0) > 0.15;
    rows_.push_back(int(std::ceil(std::min(kPi, 1.35 * 2 * kPi * facing / 360) / dphi)));
  }
}

Rigid3d Treads::CamFromWheelZero(const std::vector<Rigid3d>& poses, const TreadWheel& w) const {
  return CamFromLink(rover_, poses, w.parent) *
         rover_.joints[std::size_t(w.joint)].parent_from_joint;
}

double Treads::Facing(const Rigid3d& cam_from_zero, const TreadWheel& w, double phi, double x) {
  const Vec3d p = cam_from_zero * TreadPoint(w, phi, x);
  const Vec3d n = cam_from_zero.R * Vec3d(0, std::sin(phi), std::cos(phi));
  return n.dot(-p) / p.norm();
}

double Treads::PhiSign(const TreadWheel& w) const {
  return rover_.joints[std::size_t(w.joint)].axis[0] < 0 ? 1.0 : -1.0;
}

std::vector<Unrolled> Treads::UnrollAll(const cv::Mat& rgb,
                                        const std::vector<Rigid3d>& poses) const {
  std::vector<Unrolled> out(wheels_.size());
  const std::vector<Occluder> occluders = Occluders(rover_, poses);
  for (std::size_t wi = 0; wi < wheels_.size(); ++wi) {
    const Rigid3d cam_from_zero = CamFromWheelZero(poses, wheels_[wi]);
    out[wi] = Unroll(rgb, cam_from_zero, wi);
    HideOccluded(occluders, cam_from_zero, wi, &out[wi]);
  }
  return out;
}

void Treads::HideOccluded(const std::vector<Occluder>& occluders, const Rigid3d& cam_from_zero,
                          std::size_t wi, Unrolled* u) const {
  if (!u->valid || u->seen_r1 < u->seen_r0) return;
  const TreadWheel& w = wheels_[wi];
  // Only parts whose cone of view (from the camera, about their centre, through their
  // corners) meets the wheel's (through the corners of its cylinder's box), and nearer than it.
  const Rigid3d zero_from_cam = cam_from_zero.Inverse();
  const auto cone = [](const Rigid3d& cam_from_box, const Vec3d& half, Vec3d* axis) {
    *axis = cam_from_box.t.normalized();
    double cos_min = 1;
    for (int k = 0; k < 8; ++k) {
      const Vec3d corner((k & 1 ? 1 : -1) * half[0], (k & 2 ? 1 : -1) * half[1],
                         (k & 4 ? 1 : -1) * half[2]);
      cos_min = std::min(cos_min, axis->dot((cam_from_box * corner).normalized()));
    }
    return std::acos(std::clamp(cos_min, -1.0, 1.0));
  };
  Vec3d wheel_axis;
  const Vec3d wheel_half(0.5 * w.cyl.width, w.cyl.radius, w.cyl.radius);
  const double wheel_cone = cone(cam_from_zero, wheel_half, &wheel_axis);
  const double wheel_far = cam_from_zero.t.norm() + wheel_half.norm();
  std::vector<Occluder> near;
  for (const Occluder& oc : occluders) {
    if (oc.link == w.link) continue;
    const Rigid3d cam_from_occ = oc.from_cam.Inverse();
    Vec3d axis;
    const double occ_cone = cone(cam_from_occ, oc.half, &axis);
    const double between = std::acos(std::clamp(axis.dot(wheel_axis), -1.0, 1.0));
    if (!(between < occ_cone + wheel_cone) || !(cam_from_occ.t.norm() - oc.half.norm() < wheel_far))
      continue;
    // A part all inside the tread's (infinite) cylinder, an axle beam at the hub, cannot hide
    // it: the line from the camera to a tread point facing it stays outside the cylinder.
    const Rigid3d zero_from_occ = zero_from_cam * cam_from_occ;
    bool inside = true;
    for (int k = 0; k < 8 && inside; ++k) {
      const Vec3d corner((k & 1 ? 1 : -1) * oc.half[0], (k & 2 ? 1 : -1) * oc.half[1],
                         (k & 4 ? 1 : -1) * oc.half[2]);
      const Vec3d q = zero_from_occ * corner;
      inside = q[1] * q[1] + q[2] * q[2] < w.cyl.radius * w.cyl.radius;
    }
    if (!inside) near.push_back(oc);
  }
  // A first pass on every 6th row and column (6 cells are 6 px; a part narrower than that in
  // the image may slip through it, and then hides the tread as before) keeps only the parts
  // that hide some of it.
  std::vector<Occluder> hiding;
  for (const Occluder& oc : near) {
    const std::vector<Occluder> one = {oc};
    bool hides = false;
    for (int i = u->seen_r0; i <= u->seen_r1 && !hides; i += 6) {
      const double phi = Phi(*u, i, wi);
      for (int j = 0; j < u->seen.cols && !hides; j += 6)
        hides = u->seen.at<std::uint8_t>(i, j) != 0 &&
                Occluded(one, cam_from_zero * TreadPoint(w, phi, X(*u, j, wi)), w.link);
    }
    if (hides) hiding.push_back(oc);
  }
  if (hiding.empty()) return;
  near = std::move(hiding);
  // Every other row and column tested, each result standing for its 2 x 2 block.
  for (int i = u->seen_r0; i <= u->seen_r1; i += 2) {
    const double phi = Phi(*u, i + 0.5, wi);
    for (int j = 0; j < u->seen.cols; j += 2) {
      bool any = false;
      for (int di = 0; di < 2 && i + di <= u->seen_r1; ++di)
        for (int dj = 0; dj < 2 && j + dj < u->seen.cols; ++dj)
          any = any || u->seen.at<std::uint8_t>(i + di, j + dj) != 0;
      if (!any) continue;
      const Vec3d p = cam_from_zero * TreadPoint(w, phi, X(*u, j + 0.5, wi));
      if (!Occluded(near, p, w.link)) continue;
      for (int di = 0; di < 2 && i + di <= u->seen_r1; ++di)
        for (int dj = 0; dj < 2 && j + dj < u->seen.cols; ++dj) {
          u->seen.at<std::uint8_t>(i + di, j + dj) = 0;
          u->lin.at<float>(i + di, j + dj) = 0;
          if (!u->img.empty()) u->img.at<std::uint8_t>(i + di, j + dj) = 0;
        }
    }
  }
}

Unrolled Treads::Unroll(const cv::Mat& rgb, const Rigid3d& cam_from_zero, std::size_t wi) const {
  const TreadWheel& w = wheels_[wi];
  const auto [dphi, dx] = step_[wi];
  Unrolled u;
  // The arc that faces the camera (under half a turn, one piece), in degrees: with
  // n = R (0, sin, cos) and p = t + r n at x = 0, the cosine n.(-p) / |p| is (-n.t - r) / |p|.
  constexpr int ns = 360;
  static const std::array<std::pair<double, double>, ns> kCircle = [] {
    std::array<std::pair<double, double>, ns> out;
    for (int k = 0; k < ns; ++k)
      out[std::size_t(k)] = {std::sin(2 * kPi * k / ns), std::cos(2 * kPi * k / ns)};
    return out;
  }();
  std::vector<char> facing(ns);
  const Vec3d axis_y = cam_from_zero.R.col(1), axis_z = cam_from_zero.R.col(2);
  for (int k = 0; k < ns; ++k) {
    const Vec3d n =
        kCircle[std::size_t(k)].first * axis_y + kCircle[std::size_t(k)].second * axis_z;
    const Vec3d p = cam_from_zero.t + w.cyl.radius * n;
    facing[std::size_t(k)] = (-n.dot(cam_from_zero.t) - w.cyl.radius) / p.norm() > 0.15;
  }
  int start = -1, count = 0;
  for (int k = 0; k < ns; ++k) {
    count += facing[std::size_t(k)];
    if (facing[std::size_t(k)] && !facing[std::size_t((k + ns - 1) % ns)]) start = k;
  }
  if (start < 0 || count < 4) return u;
  // Every frame's grid has the same size (Lucas-Kanade needs it), centred on the arc that
  // faces the camera, on the wheel's fixed grid of angles.
  const int rows = rows_[wi];
  const double mid = 2 * kPi * (start + 0.5 * count) / ns;
  u.phi0 = std::floor((mid - 0.5 * rows * dphi) / dphi) * dphi;
  const int cols = std::max(1, int(std::floor(w.cyl.width / dx)));
  u.lin = cv::Mat(rows, cols, CV_32F, cv::Scalar(0));  // for X()
  // Facing, per cell: with p = p0 + x a (a the wheel axis), n.(-p) = -n.p0 (n is normal to
  // a) and |p|^2 = |p0|^2 + 2 x a.p0 + x^2. Per row the test is a quadratic in x,
  // x^2 + 2 ap0 x + c < 0: only the cells between its roots (widened by a cell; the exact test
  // below decides) can pass, and only the band of rows that has such cells is projected and
  // resampled (a quarter of the grid lies beyond the arc that faces the camera).
  struct RowTest {
    double sin_phi = 0, cos_phi = 1, toward = 0, p0sq = 0, ap0 = 0;
    int j0 = 0, j1 = -1;
  };
  std::vector<RowTest> row_test(static_cast<std::size_t>(rows));
  const Vec3d axis_x = cam_from_zero.R.col(0);
  int r0 = rows, r1 = -1;
  for (int i = 0; i < rows; ++i) {
    const double phi = Phi(u, i, wi);
    RowTest& rt = row_test[std::size_t(i)];
    rt.sin_phi = std::sin(phi);
    rt.cos_phi = std::cos(phi);
    const Vec3d n = rt.sin_phi * axis_y + rt.cos_phi * axis_z;
    const Vec3d p0 = cam_from_zero.t + w.cyl.radius * n;
    rt.toward = -n.dot(p0);
    rt.p0sq = p0.squaredNorm();
    rt.ap0 = axis_x.dot(p0);
    if (!(rt.toward > 0)) continue;
    const double disc = rt.ap0 * rt.ap0 - (rt.p0sq - rt.toward * rt.toward / 0.0225);
    if (!(disc > 0)) continue;
    const double mid_col = 0.5 * (cols - 1), root = std::sqrt(disc);
    rt.j0 = std::max(0, int(std::floor((-rt.ap0 - root) / dx + mid_col)) - 1);
    rt.j1 = std::min(cols - 1, int(std::ceil((-rt.ap0 + root) / dx + mid_col)) + 1);
    if (rt.j0 > rt.j1) continue;
    r0 = std::min(r0, i);
    r1 = std::max(r1, i);
  }
  u.seen = cv::Mat(rows, cols, CV_8U, cv::Scalar(0));
  if (r1 < r0) return u;
  u.seen_r0 = r0;
  u.seen_r1 = r1;
  r0 -= r0 % kGridStep;  // the grid's nodes where the whole grid would have them
  GridMap map;
  ProjectGrid(
      cam_, r1 - r0 + 1, cols,
      [&](double col, double row) {
        // Whole rows of the grid (all but the few cells that do not interpolate) reuse the
        // row's sine and cosine.
        const int i = int(row) + r0;
        if (double(i - r0) == row && i < rows) {
          const RowTest& rt = row_test[std::size_t(i)];
          return Vec3d(cam_from_zero *
                       Vec3d(X(u, col, wi), w.cyl.radius * rt.sin_phi, w.cyl.radius * rt.cos_phi));
        }
        return Vec3d(cam_from_zero * TreadPoint(w, Phi(u, row + r0, wi), X(u, col, wi)));
      },
      &map);
  // The image's pixels, relative to the map's region.
  const float ox = float(map.roi.x), oy = float(map.roi.y);
  const float w_max = float(cam_.width() - 0.5), h_max = float(cam_.height() - 0.5);
  for (int i = r0; i <= r1; ++i) {
    const RowTest& rt = row_test[std::size_t(i)];
    const float* rx = map.mx.ptr<float>(i - r0);
    const float* ry = map.my.ptr<float>(i - r0);
    std::uint8_t* out = u.seen.ptr<std::uint8_t>(i);
    // Without branches, so it vectorises (X(u, j, wi) written out).
    const double toward2 = rt.toward * rt.toward, mid_col = 0.5 * (cols - 1);
    for (int j = rt.j0; j <= rt.j1; ++j) {
      const double x = (double(j) - mid_col) * dx;
      const bool faces = !(toward2 <= 0.0225 * (rt.p0sq + 2 * x * rt.ap0 + x * x));  // cos > 0.15
      const float px = rx[j] + ox, py = ry[j] + oy;  // exact (see ProjectGrid)
      const bool in = (px >= -0.5f) & (py >= -0.5f) & (px < w_max) & (py < h_max);
      out[j] = faces & in ? 255 : 0;
    }
  }
  const cv::Mat raw = Resample(rgb, map, nullptr);
  // Seen cells lie in rows r0 .. r1, and in each row between its j0 and j1.
  for (int i = r0; i <= r1; ++i) {
    const RowTest& rt = row_test[std::size_t(i)];
    const std::uint8_t* seen = u.seen.ptr<std::uint8_t>(i);
    const std::uint8_t* in = raw.ptr<std::uint8_t>(i - r0);
    float* l = u.lin.ptr<float>(i);
    for (int j = rt.j0; j <= rt.j1; ++j)
      if (seen[j]) l[j] = lin_.lut[in[j]];
  }
  // Lighting depends on the row (the tread's normal) and turns with the wheel: divide it out
  // by each row's median smoothed over +-0.2 rad, so a material point keeps its brightness as
  // it moves along the rows.
  const std::vector<float> level = RowLevels(u, -1, int(0.2 / dphi), true);
  u.img = cv::Mat(rows, cols, CV_8U, cv::Scalar(0));
  for (int i = r0; i <= r1; ++i) {
    if (!(level[std::size_t(i)] > 0)) continue;
    const double gain = 80.0 / level[std::size_t(i)];
    const RowTest& rt = row_test[std::size_t(i)];
    const std::uint8_t* seen = u.seen.ptr<std::uint8_t>(i);
    const float* l = u.lin.ptr<float>(i);
    std::uint8_t* out = u.img.ptr<std::uint8_t>(i);
    for (int j = rt.j0; j <= rt.j1; ++j)
      if (seen[j]) out[j] = cv::saturate_cast<std::uint8_t>(gain * l[j]);
  }
  u.valid = true;
  return u;
}

std::vector<float> Treads::RowLevels(const Unrolled& u, double quantile, int half, bool mean) {
  const int rows = u.lin.rows;
  std::vector<float> q(std::size_t(rows), 0.0f), vals;
  vals.reserve(std::size_t(u.lin.cols));
  for (int i = 0; i < rows; ++i) {
    const float* l = u.lin.ptr<float>(i);
    const std::uint8_t* seen = u.seen.ptr<std::uint8_t>(i);
    if (quantile < 0) {  // the row's mean
      double sum = 0;
      int n = 0;
      for (int j = 0; j < u.lin.cols; ++j)
        if (seen[j]) sum += l[j], ++n;
      q[std::size_t(i)] = n > 0 ? float(sum / n) : 0.0f;
      continue;
    }
    vals.clear();
    for (int j = 0; j < u.lin.cols; ++j)
      if (seen[j]) vals.push_back(l[j]);
    if (vals.empty()) continue;
    const std::size_t k = std::min(vals.size() - 1, std::size_t(quantile * double(vals.size())));
    if (k >= kSmallRank) {
      std::nth_element(vals.begin(), vals.begin() + long(k), vals.end());
      q[std::size_t(i)] = vals[k];
      continue;
    }
    // A low rank (the 10th percentile of a row of ~55 cells): the k + 1 smallest kept in
    // order, most values costing one comparison (5x faster than nth_element, the same value).
    std::array<float, kSmallRank> low;
    std::size_t m = 0;
    for (const float v : vals) {
      if (m <= k) {
        ++m;
      } else if (!(v < low[k])) {
        continue;
      }
      std::size_t p = m - 1;
      for (; p > 0 && low[p - 1] > v; --p) low[p] = low[p - 1];
      low[p] = v;
    }
    q[std::size_t(i)] = low[k];
  }
  // A sliding window over the rows: a running sum for the mean, a sorted copy for the median
  // (one insertion and one removal per row instead of a selection over the whole window).
  std::vector<float> out(std::size_t(rows), 0.0f), window;
  window.reserve(std::size_t(2 * half + 2));
  double sum = 0;
  auto add = [&](int k, int sign) {
    if (k < 0 || k >= rows) return;
    const float v = q[std::size_t(k)];
    if (!(v > 0)) return;
    if (mean) {
      sum += sign * double(v);
      if (sign > 0)
        window.push_back(v);
      else
        window.pop_back();  // only the count matters for the mean
      return;
    }
    if (sign > 0)
      window.insert(std::upper_bound(window.begin(), window.end(), v), v);
    else
      window.erase(std::lower_bound(window.begin(), window.end(), v));
  };
  for (int k = 0; k < std::min(rows, half); ++k) add(k, +1);
  for (int i = 0; i < rows; ++i) {
    add(i + half, +1);
    add(i - half - 1, -1);
    if (window.empty()) continue;
    out[std::size_t(i)] = mean ? float(sum / double(window.size())) : window[window.size() / 2];
  }
  return out;
}

}  // namespace optikin::measure
