#include "tag_edges.h"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <vector>

#include "apriltag_families.h"

namespace optikin::measure {

namespace {

// The homography from libapriltag's tag coordinates ([-1, 1]², the black square's outline;
// corner k of TagCorners at (-1, 1), (1, 1), (1, -1), (-1, -1)) to view pixels through q.
Mat3d TagHomography(const std::array<Vec2d, 4>& q) {
  static constexpr double kTag[4][2] = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
  Eigen::Matrix<double, 8, 8> A;
  Eigen::Matrix<double, 8, 1> rhs;
  for (int k = 0; k < 4; ++k) {
    const double X = kTag[k][0], Y = kTag[k][1], u = q[std::size_t(k)][0], v = q[std::size_t(k)][1];
    A.row(2 * k) << X, Y, 1, 0, 0, 0, -u * X, -u * Y;
    A.row(2 * k + 1) << 0, 0, 0, X, Y, 1, -v * X, -v * Y;
    rhs[2 * k] = u;
    rhs[2 * k + 1] = v;
  }
  const Eigen::Matrix<double, 8, 1> h = A.partialPivLu().solve(rhs);
  Mat3d H;
  H << h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1;
  return H;
}

inline Vec2d ApplyHomography(const Mat3d& H, double x, double y) {
  const Vec3d p = H * Vec3d(x, y, 1);
  return Vec2d(p[0] / p[2], p[1] / p[2]);
}

}  // namespace

bool FitEdge(const cv::Mat& im, const Vec2d& a, const Vec2d& b, const Vec2d& outward, double range,
             double min_step, double min_found, EdgeLine* line) {
  const Vec2d d = b - a;
  const double len = d.norm();
  if (!(len > 4)) return false;
  const int ns = std::clamp(int(len * 0.8 / 1.25), 8, 160);
  constexpr double kStep = 0.5;
  const int half = int(std::ceil(range / kStep)) + 2;  // profile samples each side
  std::vector<Vec2d> pts;
  pts.reserve(std::size_t(ns));
  std::array<double, 64> g{}, dg{};
  const int np = std::min(2 * half + 1, int(g.size()));
  for (int s = 0; s < ns; ++s) {
    const double alpha = 0.1 + 0.8 * (s + 0.5) / ns;
    const Vec2d x0 = a + alpha * d;
    bool ok = true;
    for (int i = 0; i < np && ok; ++i) {
      const double off = (i - half) * kStep;
      g[std::size_t(i)] = SampleBilinear(im, x0[0] + off * outward[0], x0[1] + off * outward[1]);
      ok = g[std::size_t(i)] >= 0;
    }
    if (!ok) continue;
    int best = -1;
    double best_d = min_step;
    for (int i = 2; i < np - 2; ++i) {  // derivative over 1 px, per px
      dg[std::size_t(i)] = g[std::size_t(i + 1)] - g[std::size_t(i - 1)];
      const double off = (i - half) * kStep;
      if (std::abs(off) <= range && dg[std::size_t(i)] > best_d) {
        best_d = dg[std::size_t(i)];
        best = i;
      }
    }
    // A step at the end of the search may be the flank of one beyond it.
    if (best < 0 || std::abs((best - half) * kStep) > range - kStep) continue;
    double sw = 0, swo = 0;
    for (int i = std::max(2, best - 3); i <= std::min(np - 3, best + 3); ++i) {
      const double w = std::max(dg[std::size_t(i)], 0.0);
      sw += w;
      swo += w * (i - half) * kStep;
    }
    pts.push_back(x0 + (swo / sw) * outward);
  }
  auto fit = [&](const std::vector<Vec2d>& p, EdgeLine* l) {
    Vec2d m = Vec2d::Zero();
    for (const Vec2d& q : p) m += q;
    m /= double(p.size());
    Mat2d S = Mat2d::Zero();
    for (const Vec2d& q : p) S += (q - m) * (q - m).transpose();
    Eigen::SelfAdjointEigenSolver<Mat2d> es(S);
    Vec2d n = es.eigenvectors().col(0);
    if (n.dot(outward) < 0) n = -n;
    l->point = m;
    l->normal = n;
  };
  const std::size_t need = std::max<std::size_t>(6, std::size_t(std::ceil(min_found * ns)));
  if (pts.size() < need) return false;
  fit(pts, line);
  std::vector<double> r(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    r[i] = std::abs(line->normal.dot(pts[i] - line->point));
  std::vector<double> sorted = r;
  std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
  const double tol = std::max(0.3, 3 * 1.4826 * sorted[sorted.size() / 2]);
  std::vector<Vec2d> kept;
  kept.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (r[i] <= tol) kept.push_back(pts[i]);
  if (kept.size() < need) return false;
  if (kept.size() < pts.size()) fit(kept, line);
  return true;
}

bool Intersect(const EdgeLine& l1, const EdgeLine& l2, Vec2d* x) {
  Mat2d A;
  A.row(0) = l1.normal.transpose();
  A.row(1) = l2.normal.transpose();
  const double det = A.determinant();
  if (!(std::abs(det) > 0.1)) return false;
  *x = A.inverse() * Vec2d(l1.normal.dot(l1.point), l2.normal.dot(l2.point));
  return true;
}

bool FitTag(const cv::Mat& patch, const apriltag_family_t& family, int id,
            const std::array<Vec2d, 4>& pred, std::array<Vec2d, 4>* q, double* contrast) {
  constexpr double kMinStep = 8;  // grey levels per pixel: an edge, not noise or shading
  if (id < 0 || std::uint32_t(id) >= family.ncodes) return false;
  std::array<Vec2d, 4> c = pred;
  double perimeter = 0;
  for (int k = 0; k < 4; ++k) perimeter += (c[std::size_t((k + 1) % 4)] - c[std::size_t(k)]).norm();
  const int wb = family.width_at_border;
  const double cell = perimeter / (4 * wb);
  // Searched within ~a cell of the prediction first, then within 1.5 px of the last fit until
  // the corners stop moving; 80% of each edge must be found in the end.
  constexpr int kMaxPasses = 5;
  bool converged = false;
  for (int pass = 0; pass < kMaxPasses && !converged; ++pass) {
    const double range = pass == 0 ? std::clamp(0.9 * cell, 1.5, 4.0) : 1.5;
    const double min_found = pass == 0 ? 0.6 : 0.8;
    const Vec2d centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
    std::array<EdgeLine, 4> lines;
    for (int e = 0; e < 4; ++e) {
      const Vec2d& a = c[std::size_t(e)];
      const Vec2d& b = c[std::size_t((e + 1) % 4)];
      Vec2d n(b.y() - a.y(), a.x() - b.x());
      n.normalize();
      // Towards the border's white: outwards, or inwards for a reversed border.
      if ((n.dot(0.5 * (a + b) - centre) < 0) != family.reversed_border) n = -n;
      if (!FitEdge(patch, a, b, n, range, kMinStep, min_found, &lines[std::size_t(e)]))
        return false;
    }
    double moved = 0;
    for (int k = 0; k < 4; ++k) {
      Vec2d x;
      if (!Intersect(lines[std::size_t((k + 3) % 4)], lines[std::size_t(k)], &x)) return false;
      moved = std::max(moved, (x - c[std::size_t(k)]).norm());
      c[std::size_t(k)] = x;
    }
    converged = pass > 0 && moved < 0.05;  // below the corners' noise (~0.03 px RMS)
  }
  if (!converged) return false;
  const Mat3d H = TagHomography(c);
  auto sample = [&](double tx, double ty) {
    const Vec2d p = ApplyHomography(H, tx, ty);
    return SampleBilinear(patch, p[0], p[1]);
  };
  double white = 0, black = 0;
  BorderLevels(sample, wb, family.reversed_border, &white, &black);
  if (!(white >= 0 && black >= 0 && white - black > 2 * kMinStep)) return false;
  // Each bit against both the arithmetic and the geometric mean of the border's levels. In
  // linear light a shadow scales a cell's level: a white cell in a cast shadow (a quarter of
  // its light) lies between the two means, as does a black one blurred by white neighbours.
  // Such a bit is an erasure, not an error; the code must be this tag's within the
  // errors-and-erasures bound, 2 errors + erasures <= the family's distance - 3, with at most
  // TrackedBitErrors errors (apriltag_families.h).
  const double mid = 0.5 * (white + black);
  const double geo = std::sqrt(white * std::max(black, 1.0));
  int errors = 0, erasures = 0;
  for (std::uint32_t i = 0; i < family.nbits; ++i) {
    // (Cells outside the border square, as the standard families have, at negative indices
    // stored in unsigned fields: libapriltag reads them as int too.)
    const double tx = 2 * ((double(std::int32_t(family.bit_x[i])) + 0.5) / wb - 0.5);
    const double ty = 2 * ((double(std::int32_t(family.bit_y[i])) + 0.5) / wb - 0.5);
    const double val = sample(tx, ty);
    if (val < 0) return false;
    const bool want = (family.codes[id] >> (family.nbits - 1 - i)) & 1;
    if (val > mid ? !want : val < geo ? want : false) ++errors;
    if (val <= mid && val >= geo) ++erasures;
  }
  if (errors > TrackedBitErrors(family) || 2 * errors + erasures > int(family.h) - 3) return false;
  *q = c;
  *contrast = (white - black) / 255.0;
  return true;
}

}  // namespace optikin::measure
