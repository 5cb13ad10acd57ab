#include "optikin/measure/measurer.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <bitset>
#include <chrono>
#include <cmath>
#include <future>
#include <iterator>
#include <map>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "components.h"
#include "grid_map.h"
#include "morphology.h"
#include "optikin/core/error.h"

namespace optikin::measure {

using kinematics::Rigid3d;

namespace {

using Clock = std::chrono::steady_clock;

// Milliseconds since *t0, and *t0 moved to now (for consecutive stages).
double MsSince(Clock::time_point* t0) {
  const Clock::time_point now = Clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - *t0).count();
  *t0 = now;
  return ms;
}

// Tag corners in the tag frame, in libapriltag's order for an upright tag (bottom-left,
// bottom-right, top-right, top-left of the printed tag; x right, y up, z towards the viewer).
std::array<Vec3d, 4> TagCorners(double size) {
  const double h = 0.5 * size;
  return {Vec3d(-h, -h, 0), Vec3d(h, -h, 0), Vec3d(h, h, 0), Vec3d(-h, h, 0)};
}

// A bearing with its tangent covariance from a pixel covariance in the fisheye image.
bool FromPixel(const camera::Camera& cam, const Vec2d& uv, double sigma_px,
               camera::BearingMeasurement* out) {
  return camera::PixelToBearing(cam, uv, sigma_px * sigma_px * Mat2d::Identity(), out);
}

// A small virtual pinhole camera looking along `axis` (camera frame): pixel (x, y) with centre c
// and focal f is the ray R [(x - c) / f, (y - c) / f, 1].
struct VirtualView {
  Mat3d R = Mat3d::Identity();  // cam_from_view
  double f = 1, c = 0;
  int n = 0;  // n x n pixels
  Vec3d Ray(double x, double y) const {
    return (R * Vec3d((x - c) / f, (y - c) / f, 1)).normalized();
  }
};

struct TagInfo {
  int link = -1;
  int id = -1;
  double size = 0;
  Rigid3d link_from_tag;
};

struct WheelInfo {
  int link = -1;    // the wheel link
  int joint = -1;   // its joint
  int state = -1;   // its state index
  int parent = -1;  // the knuckle link
  kinematics::WheelCylinder cyl;
  std::vector<kinematics::CorrectionMarker> markers;
};

// Linear intensity [0, 1] of an 8-bit gamma-encoded value (gamma 2.2).
struct Linearizer {
  std::array<float, 256> lut{};
  std::array<std::uint8_t, 256> lut8{};
  Linearizer() {
    for (int i = 0; i < 256; ++i) {
      lut[std::size_t(i)] = float(std::pow(i / 255.0, 2.2));
      lut8[std::size_t(i)] = std::uint8_t(std::lround(255.0 * lut[std::size_t(i)]));
    }
  }
};

// --- Tracked tags without the detector ---------------------------------------------------------
//
// A tracked tag's four black-square edges are searched near their predicted lines in the
// rectified view, each fitted as a straight line; the corners are the lines' intersections.
// libapriltag's own refinement (refine_edges) works this way from the quads it finds; here the
// prediction replaces finding the quads, which was most of the tags' time.

// Bilinear sample of an 8-bit image, pixel centres at integer coordinates; -1 outside.
inline double SampleBilinear(const cv::Mat& im, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int x0 = int(fx), y0 = int(fy);
  if (x0 < 0 || y0 < 0 || x0 + 1 >= im.cols || y0 + 1 >= im.rows) return -1;
  const double ax = x - fx, ay = y - fy;
  const std::uint8_t* r0 = im.ptr<std::uint8_t>(y0) + x0;
  const std::uint8_t* r1 = im.ptr<std::uint8_t>(y0 + 1) + x0;
  return (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
}

struct EdgeLine {
  Vec2d point = Vec2d::Zero();   // a point on the line (the edge points' centroid)
  Vec2d normal = Vec2d::Zero();  // unit normal, towards the white border
};

// The edge from a to b (view pixels) within `range` pixels of that line, dark on the side
// opposite `outward`: at each of the samples along its middle 80%, the centroid of the intensity
// step along the normal (the derivative, ±1.5 px about its largest value, which must exceed
// `min_step` grey levels per pixel); a total-least-squares line through those points, points
// more than 3 robust sigmas (at least 0.3 px) off it dropped once. False when fewer than
// `min_found` of the samples (and 6) find the edge.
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

// Where two lines cross; false when they are within ~6 degrees of parallel.
bool Intersect(const EdgeLine& l1, const EdgeLine& l2, Vec2d* x) {
  Mat2d A;
  A.row(0) = l1.normal.transpose();
  A.row(1) = l2.normal.transpose();
  const double det = A.determinant();
  if (!(std::abs(det) > 0.1)) return false;
  *x = A.inverse() * Vec2d(l1.normal.dot(l1.point), l2.normal.dot(l2.point));
  return true;
}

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

struct Measurer::Impl {
  const kinematics::RoverModel rover;
  const camera::Camera cam;
  MeasureOptions opt;
  std::vector<TagInfo> tags;
  std::map<int, std::size_t> tag_by_id;
  std::vector<WheelInfo> wheels;
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;  // full frame
  apriltag_detector_t* local = nullptr;     // rectified views
  Linearizer lin;
  std::vector<double> prev_state;  // the previous frame's prediction, for the flow
  TimestampNs prev_t = 0;          // and its time stamp
  cv::Mat grey_lin;                // full-frame detection's buffer

  Impl(const kinematics::RoverModel& r, const camera::Camera& c, const MeasureOptions& o)
      : rover(r), cam(c), opt(o) {
    for (std::size_t l = 0; l < rover.links.size(); ++l) {
      for (const auto& t : rover.links[l].tags) {
        if (t.family != "tag36h11")
          throw UnsupportedError("rover '" + rover.name + "', link '" + rover.links[l].name +
                                 "': tag family '" + t.family + "' (supported: tag36h11)");
        tag_by_id[t.id] = tags.size();
        tags.push_back({int(l), t.id, t.size, t.link_from_tag});
      }
      if (rover.links[l].wheel) {
        WheelInfo w;
        w.link = int(l);
        for (std::size_t j = 0; j < rover.joints.size(); ++j)
          if (rover.joint_child_link[j] == int(l)) w.joint = int(j);
        if (w.joint >= 0) {
          w.state = rover.joint_state_index[std::size_t(w.joint)];
          w.parent = rover.joint_parent_link[std::size_t(w.joint)];
        }
        w.cyl = *rover.links[l].wheel;
        w.markers = rover.links[l].correction_markers;
        if (w.joint >= 0 && w.state >= 0 &&
            rover.joints[std::size_t(w.joint)].type == kinematics::JointType::kRevolute) {
          // The tread is a cylinder about the wheel link's x axis: the wheel must spin about it.
          if (std::abs(rover.joints[std::size_t(w.joint)].axis.normalized()[0]) < 0.999)
            throw UnsupportedError("rover '" + rover.name + "', joint '" +
                                   rover.joints[std::size_t(w.joint)].name +
                                   "': a wheel joint must turn about the wheel's x axis (the "
                                   "tread cylinder's axis)");
          wheels.push_back(w);
        }
      }
    }
    if (opt.opencv_threads >= 0) cv::setNumThreads(opt.opencv_threads);
    family = tag36h11_create();
    detector = apriltag_detector_create();
    apriltag_detector_add_family(detector, family);
    detector->quad_decimate = float(std::max(1, opt.full_frame_decimate));
    detector->nthreads = 1;
    detector->refine_edges = 1;
    local = apriltag_detector_create();
    apriltag_detector_add_family(local, family);
    local->quad_decimate = float(std::max(1.0, opt.tag_view_decimate));
    local->nthreads = 1;
    local->refine_edges = 1;
  }
  ~Impl() {
    apriltag_detector_destroy(detector);
    apriltag_detector_destroy(local);
    tag36h11_destroy(family);
  }

  Rigid3d CamFromLink(const std::vector<Rigid3d>& poses, int link) const {
    return rover.cam_from_mount * poses[std::size_t(link)];
  }

  // Native resolution at a bearing: fisheye pixels per radian (geometric mean of the axes).
  double PixelsPerRadian(const Vec3d& b) const {
    Mat2d M;
    if (!camera::TangentFromPixelJacobian(cam, b, camera::TangentBasis(b), &M)) return 0;
    const double det = std::abs(M.determinant());
    return det > 0 ? 1.0 / std::sqrt(det) : 0;
  }

  // --- AprilTags -------------------------------------------------------------------------

  // Corner noise in view pixels from the detection's contrast and size: edge noise averages
  // down along the edge; a floor for what the fit cannot resolve.
  double CornerSigma(double contrast, double edge_px, double floor_px) const {
    const double c = std::max(contrast, 0.02);
    const double noise = 0.01 / (c * std::sqrt(std::max(edge_px, 4.0)));  // 8-bit noise ~1.5 DN
    return std::sqrt(floor_px * floor_px + noise * noise);
  }

  void AddCorner(const TagInfo& t, int k, const Vec3d& bearing, const Mat2d& cov,
                 std::vector<Measurement>* out) const {
    Measurement m;
    m.type = MeasurementType::kTagCorner;
    m.link = t.link;
    m.link_name = rover.links[std::size_t(t.link)].name;
    m.id = std::to_string(t.id) + ":" + std::to_string(k);
    m.p_in_link = t.link_from_tag * TagCorners(t.size)[std::size_t(k)];
    m.obs.bearing = bearing;
    m.obs.tangent_basis = camera::TangentBasis(bearing);
    m.obs.cov_tangent = cov;
    cam.Project(bearing, &m.pixel);
    out->push_back(m);
  }

  void DetectFullFrame(const cv::Mat& rgb, FrameMeasurements* fm) {
    // Detect in linear intensity: anti-aliased edges in gamma-encoded values pull the fitted
    // lines (docs/measurements.md).
    cv::cvtColor(rgb, grey_lin, cv::COLOR_RGB2GRAY);
    cv::LUT(grey_lin, cv::Mat(1, 256, CV_8U, lin.lut8.data()), grey_lin);
    image_u8_t im{grey_lin.cols, grey_lin.rows, int(grey_lin.step), grey_lin.data};
    zarray_t* found = apriltag_detector_detect(detector, &im);
    for (int i = 0; i < zarray_size(found); ++i) {
      apriltag_detection_t* d;
      zarray_get(found, i, &d);
      const auto it = tag_by_id.find(d->id);
      if (it == tag_by_id.end() || d->hamming > 1) {
        ++fm->tags_rejected;
        continue;
      }
      const TagInfo& t = tags[it->second];
      for (int k = 0; k < 4; ++k) {
        const Vec2d uv(d->p[k][0] - 0.5, d->p[k][1] - 0.5);  // libapriltag: centres at +0.5
        camera::BearingMeasurement b;
        if (!FromPixel(cam, uv, opt.tag_sigma_full_frame_px, &b)) continue;
        AddCorner(t, k, b.bearing, b.cov_tangent, &fm->measurements);
      }
    }
    apriltag_detections_destroy(found);
    fm->full_frame_tags = true;
  }

  static constexpr double kFitViewMargin = 0.15;  // a tracked tag's view for FitTag
  // The grid's pixels and the resampling through them (src/measure/grid_map.h).
  template <typename F>
  void ProjectGrid(int rows, int cols, F&& point, GridMap* map) const {
    measure::ProjectGrid(cam, rows, cols, std::forward<F>(point), map);
  }
  // Resamples the image through a map (bilinear), converting to grey (and, with `linear`, to
  // linear intensity).
  cv::Mat Resample(const cv::Mat& rgb, const GridMap& map, bool linear) const {
    return measure::Resample(rgb, map, linear ? lin.lut8.data() : nullptr);
  }

  void TrackTags(const cv::Mat& rgb, const std::vector<Rigid3d>& poses, FrameMeasurements* fm) {
    for (const TagInfo& t : tags) {
      const Rigid3d cam_from_tag = CamFromLink(poses, t.link) * t.link_from_tag;
      const Vec3d centre = cam_from_tag.t;
      const Vec3d normal = cam_from_tag.R.col(2);
      if (!(normal.dot(-centre) > 0)) continue;  // facing away
      std::array<Vec3d, 4> pred;
      bool in = true;
      for (int k = 0; k < 4; ++k) {
        pred[std::size_t(k)] = cam_from_tag * TagCorners(t.size)[std::size_t(k)];
        Vec2d uv;
        in = in && cam.Project(pred[std::size_t(k)], &uv) && cam.InImage(uv);
      }
      if (!in) continue;
      // The view: centred on the tag, at the fisheye's native resolution there.
      VirtualView v;
      const Vec3d z = centre.normalized();
      Vec3d x = Vec3d::UnitX() - z.x() * z;
      if (x.norm() < 1e-6) x = Vec3d::UnitY() - z.y() * z;
      x.normalize();
      v.R << x, z.cross(x), z;
      v.f = std::max(1.0, PixelsPerRadian(z));
      double half = 0;  // half-extent of the tag's outer (white) border in the view's plane
      bool in_front = true;
      for (const Vec3d& c : TagCorners(t.size * 10.0 / 8.0)) {
        const Vec3d p = v.R.transpose() * (cam_from_tag * c);
        in_front = in_front && p.z() > 0;
        if (in_front) half = std::max({half, std::abs(p.x() / p.z()), std::abs(p.y() / p.z())});
      }
      if (!in_front) continue;  // a tag spanning half the sphere: no pinhole view holds it
      // The view's pixels (linear grey), `margin` beyond the tag's outline. With `blank`, beyond
      // the predicted outline of the tag's white border grown by the gate, where nothing can be
      // this tag (a corner out there is rejected below), it is blanked: the detector then finds
      // no edges to cluster and fit there. Measured: the detector 1.7x faster, corners the same
      // to the last digit (docs/measurements.md).
      cv::Mat patch;
      auto make_view = [&](double margin, bool blank) {
        v.n = std::clamp(int(std::ceil(2 * (1 + margin) * half * v.f)) + 8, 24, 400);
        v.c = 0.5 * (v.n - 1);
        GridMap map;
        ProjectGrid(
            v.n, v.n, [&](double px, double py) { return v.Ray(px, py); }, &map);
        patch = Resample(rgb, map, true);
        if (!blank) return;
        std::vector<cv::Point> outline;
        for (const Vec3d& c : TagCorners(t.size * 10.0 / 8.0)) {
          const Vec3d p = v.R.transpose() * (cam_from_tag * c);
          outline.emplace_back(int(std::lround(v.f * p.x() / p.z() + v.c)),
                               int(std::lround(v.f * p.y() / p.z() + v.c)));
        }
        cv::Mat keep(patch.size(), CV_8U, cv::Scalar(0));
        cv::fillConvexPoly(keep, outline, cv::Scalar(255));
        const int grow = int(std::ceil(opt.tag_gate_px)) + 2;
        cv::dilate(keep, keep,
                   cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * grow + 1, 2 * grow + 1)));
        patch.setTo(cv::Scalar(255), ~keep);
      };
      // The tag's corners in view pixels: checked against the prediction, with their noise
      // from the tag's contrast and size, then through the view to bearings.
      auto emit = [&](const std::array<Vec2d, 4>& q, double contrast, double floor_px,
                      double ends_corr, double common_sigma) {
        std::array<Vec3d, 4> rays;
        for (int k = 0; k < 4; ++k) {
          rays[std::size_t(k)] = v.Ray(q[std::size_t(k)][0], q[std::size_t(k)][1]);
          Vec2d a, b;
          cam.Project(rays[std::size_t(k)], &a);
          cam.Project(pred[std::size_t(k)], &b);
          if (!((a - b).norm() <= opt.tag_gate_px)) return false;
        }
        const double sigma = CornerSigma(contrast, (q[0] - q[1]).norm(), floor_px);
        // View pixels -> tangent plane at each corner's bearing.
        std::array<Mat2d, 4> M;
        for (int k = 0; k < 4; ++k) {
          const Vec3d b = rays[std::size_t(k)];
          const double e = 0.5;
          const Vec3d bu = v.Ray(q[std::size_t(k)][0] + e, q[std::size_t(k)][1]);
          const Vec3d bv = v.Ray(q[std::size_t(k)][0], q[std::size_t(k)][1] + e);
          const Mat32d B = camera::TangentBasis(b);
          M[std::size_t(k)].col(0) = B.transpose() * (bu - b) / e;
          M[std::size_t(k)].col(1) = B.transpose() * (bv - b) / e;
        }
        // The corners share edges: their covariance from the edges' lines, in view pixels.
        Eigen::Matrix<double, 8, 8> C;
        const bool lines = (ends_corr != 0 || common_sigma != 0) &&
                           TagCornerCovariance(q, sigma, ends_corr, common_sigma, &C);
        for (int k = 0; k < 4; ++k) {
          const std::size_t i = std::size_t(k), i1 = std::size_t((k + 1) % 4),
                            i2 = std::size_t((k + 2) % 4);
          const Mat2d c =
              lines ? Mat2d(C.block<2, 2>(2 * k, 2 * k)) : Mat2d(sigma * sigma * Mat2d::Identity());
          AddCorner(t, k, rays[i], M[i] * c * M[i].transpose(), &fm->measurements);
          if (!lines) continue;
          Measurement& m = fm->measurements.back();
          m.cov_tangent_next = M[i] * C.block<2, 2>(2 * k, 2 * int(i1)) * M[i1].transpose();
          m.cov_tangent_opposite = M[i] * C.block<2, 2>(2 * k, 2 * int(i2)) * M[i2].transpose();
        }
        return true;
      };
      if (opt.tag_fit_edges) {
        // The fit reads the black square, the white border and a few pixels beyond: a view
        // just larger than the tag (a third of the pixels of the detector's).
        make_view(kFitViewMargin, false);
        std::array<Vec2d, 4> pred_view;
        for (int k = 0; k < 4; ++k) {
          const Vec3d p = v.R.transpose() * pred[std::size_t(k)];
          pred_view[std::size_t(k)] = Vec2d(v.f * p.x() / p.z() + v.c, v.f * p.y() / p.z() + v.c);
        }
        std::array<Vec2d, 4> q;
        double contrast = 0;
        if (FitTag(patch, t.id, pred_view, &q, &contrast)) {
          if (!emit(q, contrast, opt.tag_sigma_floor_px, opt.tag_edge_ends_corr,
                    opt.tag_edge_common_sigma_px))
            ++fm->tags_rejected;
          continue;
        }
      }
      // No fit (the prediction too far off, an edge not found, the code not this tag's): the
      // detector in the view.
      ++fm->tags_by_detector;
      make_view(opt.tag_view_margin, true);
      image_u8_t im{patch.cols, patch.rows, int(patch.step), patch.data};
      zarray_t* found = apriltag_detector_detect(local, &im);
      for (int i = 0; i < zarray_size(found); ++i) {
        apriltag_detection_t* d;
        zarray_get(found, i, &d);
        if (d->id != t.id || d->hamming > 1) {
          ++fm->tags_rejected;
          continue;
        }
        // Contrast (linear) between the white border and the black square, along the edges.
        matd_t* H = d->H;
        auto sample = [&](double tx, double ty) {  // tag coordinates in [-1, 1] at the black edge
          const double X = MATD_EL(H, 0, 0) * tx + MATD_EL(H, 0, 1) * ty + MATD_EL(H, 0, 2);
          const double Y = MATD_EL(H, 1, 0) * tx + MATD_EL(H, 1, 1) * ty + MATD_EL(H, 1, 2);
          const double W = MATD_EL(H, 2, 0) * tx + MATD_EL(H, 2, 1) * ty + MATD_EL(H, 2, 2);
          const int px = int(X / W), py = int(Y / W);
          if (px < 0 || py < 0 || px >= patch.cols || py >= patch.rows) return -1.0;
          return double(patch.at<std::uint8_t>(py, px));
        };
        double white = 0, black = 0;
        BorderLevels(sample, &white, &black);
        std::array<Vec2d, 4> q;
        for (int k = 0; k < 4; ++k) q[std::size_t(k)] = Vec2d(d->p[k][0] - 0.5, d->p[k][1] - 0.5);
        const double contrast = white >= 0 && black >= 0 ? (white - black) / 255.0 : 0.0;
        if (!emit(q, contrast, opt.tag_sigma_detector_floor_px, opt.tag_edge_ends_corr_detector,
                  opt.tag_edge_common_sigma_detector_px)) {
          ++fm->tags_rejected;
          continue;
        }
        break;
      }
      apriltag_detections_destroy(found);
    }
  }

  // Mean grey level of the white border and of the black square along the tag's edges, from
  // `sample(tx, ty)` at tag coordinates ([-1, 1] the black square; negative: outside the view):
  // the black border cells sit at ±0.875, the white border at ±1.125. -1 when none sampled.
  template <typename F>
  static void BorderLevels(F&& sample, double* white, double* black) {
    double sw = 0, sb = 0;
    int nw = 0, nb = 0;
    for (double s = -0.75; s <= 0.76; s += 0.25) {
      for (const double side : {-1.0, 1.0}) {
        for (const double r : {0.875, 1.125}) {
          for (const double val : {sample(s, side * r), sample(side * r, s)}) {
            if (val < 0) continue;
            (r < 1 ? sb : sw) += val;
            ++(r < 1 ? nb : nw);
          }
        }
      }
    }
    *white = nw ? sw / nw : -1;
    *black = nb ? sb / nb : -1;
  }

  // A tracked tag's corners in its view (pixel centres at integers) from the predicted ones:
  // the four edges searched within ~a cell of their predicted lines and fitted, then again
  // within 1.5 px of the fitted lines until the corners settle; the corners are the lines'
  // intersections. The tag's 36 bits, read through those corners against the middle of the
  // border's two levels, must be this tag's code within one bit (the detector's rule here).
  // `contrast`: white border minus black square, linear, in [0, 1].
  bool FitTag(const cv::Mat& patch, int id, const std::array<Vec2d, 4>& pred,
              std::array<Vec2d, 4>* q, double* contrast) const {
    constexpr double kMinStep = 8;  // grey levels per pixel: an edge, not noise or shading
    if (id < 0 || std::uint32_t(id) >= family->ncodes) return false;
    std::array<Vec2d, 4> c = pred;
    double perimeter = 0;
    for (int k = 0; k < 4; ++k)
      perimeter += (c[std::size_t((k + 1) % 4)] - c[std::size_t(k)]).norm();
    const double cell = perimeter / 32;  // the black square is 8 cells wide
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
        if (n.dot(0.5 * (a + b) - centre) < 0) n = -n;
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
    BorderLevels(sample, &white, &black);
    if (!(white >= 0 && black >= 0 && white - black > 2 * kMinStep)) return false;
    const double threshold = 0.5 * (white + black);
    std::uint64_t code = 0;
    const int wb = family->width_at_border;
    for (std::uint32_t i = 0; i < family->nbits; ++i) {
      const double tx = 2 * ((family->bit_x[i] + 0.5) / wb - 0.5);
      const double ty = 2 * ((family->bit_y[i] + 0.5) / wb - 0.5);
      const double val = sample(tx, ty);
      if (val < 0) return false;
      code = (code << 1) | std::uint64_t(val > threshold);
    }
    if (std::bitset<64>(code ^ family->codes[id]).count() > 1) return false;
    *q = c;
    *contrast = (white - black) / 255.0;
    return true;
  }

  // --- colour markers --------------------------------------------------------------------

  // What of the rover can stand between the camera and a marker: every tag's plate (the black
  // square and its one-cell white border, as the renderer draws it) and every box, in the
  // camera frame at this frame's pose.
  struct Occluder {
    Rigid3d from_cam;  // occluder frame from camera frame
    Vec3d half;        // box: half sizes; plate: (half extent, half extent, 0)
    int link = -1;
    bool plate = false;
  };
  std::vector<Occluder> Occluders(const std::vector<Rigid3d>& poses) const {
    std::vector<Occluder> out;
    for (std::size_t l = 0; l < rover.links.size(); ++l) {
      const Rigid3d cam_from_link = CamFromLink(poses, int(l));
      for (const auto& t : rover.links[l].tags) {
        const double h = 0.625 * t.size;  // 10 cells of size / 8
        out.push_back({(cam_from_link * t.link_from_tag).Inverse(), Vec3d(h, h, 0), int(l), true});
      }
      for (const auto& b : rover.links[l].boxes)
        out.push_back({(cam_from_link * b.link_from_box).Inverse(), 0.5 * b.size, int(l), false});
    }
    return out;
  }
  // True when the segment from the camera to p (camera frame) passes through an occluder before
  // p. The marker's own link's boxes are skipped: the marker sits on their surface.
  static bool Occluded(const std::vector<Occluder>& occluders, const Vec3d& p, int link) {
    for (const Occluder& oc : occluders) {
      if (!oc.plate && oc.link == link) continue;
      const Vec3d o = oc.from_cam.t, d = oc.from_cam.R * p;  // point o + s d, s in (0, 1)
      const double s_max = 1 - 1e-3;
      if (oc.plate) {
        if (!(std::abs(d[2]) > 1e-12)) continue;
        const double s = -o[2] / d[2];
        if (!(s > 1e-6 && s < s_max)) continue;
        if (std::abs(o[0] + s * d[0]) < oc.half[0] && std::abs(o[1] + s * d[1]) < oc.half[1])
          return true;
      } else {
        double lo = 1e-6, hi = s_max;
        for (int k = 0; k < 3 && lo < hi; ++k) {
          if (std::abs(d[k]) < 1e-12) {
            if (std::abs(o[k]) > oc.half[k]) hi = -1;
            continue;
          }
          double a = (-oc.half[k] - o[k]) / d[k], b = (oc.half[k] - o[k]) / d[k];
          if (a > b) std::swap(a, b);
          lo = std::max(lo, a);
          hi = std::min(hi, b);
        }
        if (lo < hi) return true;
      }
    }
    return false;
  }

  void ColourMarkers(const cv::Mat& rgb, const std::vector<Rigid3d>& poses, FrameMeasurements* fm) {
    const std::vector<Occluder> occluders = Occluders(poses);
    for (std::size_t l = 0; l < rover.links.size(); ++l) {
      for (const auto& mk : rover.links[l].colour_markers) {
        const Rigid3d cam_from_link = CamFromLink(poses, int(l));
        const Vec3d c = cam_from_link * mk.p_in_link;
        const Vec3d n = cam_from_link.R * mk.normal_in_link.normalized();
        if (!(n.dot(-c) > 0)) continue;
        Vec2d uv_c;
        if (!cam.Project(c, &uv_c) || !cam.InImage(uv_c)) continue;
        // Predicted outline: the rim projected.
        const Vec3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
        double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
        std::vector<cv::Point> outline;
        for (int k = 0; k < 16; ++k) {
          const double a = 2 * kPi * k / 16;
          Vec2d uv;
          if (!cam.Project(Vec3d(c + mk.radius * (std::cos(a) * e1 + std::sin(a) * e2)), &uv))
            continue;
          umin = std::min(umin, uv[0]);
          umax = std::max(umax, uv[0]);
          vmin = std::min(vmin, uv[1]);
          vmax = std::max(vmax, uv[1]);
          outline.emplace_back(int(std::lround(uv[0] * 8)), int(std::lround(uv[1] * 8)));
        }
        if (outline.size() < 3) continue;
        // Partly hidden by the rover itself (a tag plate, a beam): its visible part's centroid
        // is not the marker's centre (1-1.4 px off on rendered logs), so drop it. Tested on the
        // centre and on a rim 15% wider than the marker (the image blurs its edge).
        bool hidden = Occluded(occluders, c, int(l));
        for (int k = 0; k < 16 && !hidden; ++k) {
          const double a = 2 * kPi * k / 16;
          hidden = Occluded(occluders, c + 1.15 * mk.radius * (std::cos(a) * e1 + std::sin(a) * e2),
                            int(l));
        }
        if (hidden) {
          ++fm->markers_dropped;
          continue;
        }
        const double pred_area = std::abs(cv::contourArea(outline)) / 64.0;
        const double g = opt.colour_gate_px;
        const cv::Rect box = cv::Rect(cv::Point(int(umin - g), int(vmin - g)),
                                      cv::Point(int(umax + g) + 1, int(vmax + g) + 1)) &
                             cv::Rect(0, 0, rgb.cols, rgb.rows);
        if (box.area() <= 0) continue;
        // Chromaticity of the marker colour and of each pixel (linear).
        const double ms = mk.rgb[0] + mk.rgb[1] + mk.rgb[2];
        const Vec3d mchroma(mk.rgb[0] / ms, mk.rgb[1] / ms, mk.rgb[2] / ms);
        const double tol2 = opt.colour_chroma_tol * opt.colour_chroma_tol;
        cv::Mat mask(box.size(), CV_8U, cv::Scalar(0));
        cv::Mat lum(box.size(), CV_32F);
        std::vector<Vec3d> linrgb(std::size_t(box.area()));
        const float* lut = lin.lut.data();  // local pointers: the byte stores alias nothing
        for (int y = 0; y < box.height; ++y) {
          const std::uint8_t* p = rgb.ptr<std::uint8_t>(box.y + y) + 3 * box.x;
          float* lum_row = lum.ptr<float>(y);
          std::uint8_t* mask_row = mask.ptr<std::uint8_t>(y);
          Vec3d* lin_row = linrgb.data() + std::size_t(y) * std::size_t(box.width);
          for (int x = 0; x < box.width; ++x) {
            const Vec3d L(lut[p[3 * x]], lut[p[3 * x + 1]], lut[p[3 * x + 2]]);
            lin_row[x] = L;
            const double s = L.sum();
            lum_row[x] = float(s);
            // |L / s - mchroma| < tol, without the division and the square root.
            const bool in = s >= 0.03 && (L - s * mchroma).squaredNorm() < tol2 * s * s;
            mask_row[x] = in ? 255 : 0;
          }
        }
        std::vector<int> labels;
        std::vector<Component> comps;
        LabelComponents(mask.data, mask.cols, mask.rows, mask.step, &labels, &comps);
        int best = -1;
        double best_d = 1e18;
        for (std::size_t k = 0; k < comps.size(); ++k) {
          const double d = std::hypot(comps[k].cx + box.x - uv_c[0], comps[k].cy + box.y - uv_c[1]);
          if (comps[k].area >= 3 && d < best_d) {
            best_d = d;
            best = int(k);
          }
        }
        if (best < 0) continue;
        const int area = comps[std::size_t(best)].area;
        cv::Mat core(box.size(), CV_8U);
        for (std::size_t i = 0; i < labels.size(); ++i)
          core.data[i] = labels[i] == best + 1 ? 255 : 0;
        // Half shadow: the marker's own pixels split into bright and dark.
        // (Square erosion and dilation: cv::erode and cv::dilate with their default element.)
        auto morph = [&](MorphOp op, int half) {
          cv::Mat out(core.size(), CV_8U);
          MorphSquare(op, core.data, core.step, core.cols, core.rows, half, out.data, out.step);
          return out;
        };
        const cv::Mat inner = morph(MorphOp::kErode, 1);
        std::vector<float> vals;
        for (int y = 0; y < box.height; ++y)
          for (int x = 0; x < box.width; ++x)
            if (inner.at<std::uint8_t>(y, x)) vals.push_back(lum.at<float>(y, x));
        if (vals.size() < 3) {
          for (int y = 0; y < box.height; ++y)
            for (int x = 0; x < box.width; ++x)
              if (core.at<std::uint8_t>(y, x)) vals.push_back(lum.at<float>(y, x));
        }
        std::sort(vals.begin(), vals.end());
        const double p10 = vals[vals.size() / 10], p90 = vals[(vals.size() * 9) / 10];
        const bool half_shadow = p10 <= 0 || p90 / p10 > opt.shadow_ratio;
        const bool partial = area < 0.5 * pred_area || area > 2.5 * pred_area + 6;
        if (half_shadow || partial || best_d > g) {
          ++fm->markers_dropped;
          continue;
        }
        // Sub-pixel centroid: each pixel weighted by its marker fraction along the line from
        // the surrounding colour to the marker's (anti-aliased rims count partly).
        const cv::Mat grown = morph(MorphOp::kDilate, 2);
        const cv::Mat ring = morph(MorphOp::kDilate, 4) & ~grown;
        // The marker's colour from its interior (from all of it when too small to have one),
        // the surroundings' from the ring.
        const cv::Mat& interior = cv::countNonZero(inner) > 0 ? inner : core;
        Vec3d mcol = Vec3d::Zero(), bg = Vec3d::Zero();
        int nm = 0, nbg = 0;
        for (int y = 0; y < box.height; ++y)
          for (int x = 0; x < box.width; ++x) {
            const Vec3d& L = linrgb[std::size_t(y * box.width + x)];
            if (interior.at<std::uint8_t>(y, x)) {
              mcol += L;
              ++nm;
            }
            if (ring.at<std::uint8_t>(y, x)) {
              bg += L;
              ++nbg;
            }
          }
        mcol /= std::max(nm, 1);  // core has >= 3 pixels
        if (nbg > 0) bg /= nbg;
        const Vec3d span = mcol - bg;
        if (!(span.squaredNorm() > 1e-9)) {  // no contrast with the surroundings to weigh by
          ++fm->markers_dropped;
          continue;
        }
        double sw = 0, su = 0, sv = 0;
        for (int y = 0; y < box.height; ++y)
          for (int x = 0; x < box.width; ++x) {
            if (!grown.at<std::uint8_t>(y, x)) continue;
            const double a = std::clamp(
                (linrgb[std::size_t(y * box.width + x)] - bg).dot(span) / span.squaredNorm(), 0.0,
                1.0);
            sw += a;
            su += a * (box.x + x);
            sv += a * (box.y + y);
          }
        if (!(sw > 0)) continue;
        const Vec2d uv(su / sw, sv / sw);
        Measurement m;
        m.type = MeasurementType::kColourMarker;
        m.link = int(l);
        m.link_name = rover.links[l].name;
        m.id = mk.name;
        m.p_in_link = mk.p_in_link;
        m.pixel = uv;
        // Centroid noise: rim noise averaged over the area; floor for the centroid's offset from
        // the projected centre (perspective and lens), ~0.1 px on rendered logs (measured as the
        // whitened error against the truth: chi2/dof 4.3 with a 0.05 px floor).
        const double sigma = std::max(0.3, 0.6 / std::sqrt(double(area)));
        if (!FromPixel(cam, uv, sigma, &m.obs)) continue;
        fm->measurements.push_back(m);
      }
    }
  }

  // --- wheels ------------------------------------------------------------------------------

  // The wheel's frame at angle zero (its joint frame) in the camera frame.
  Rigid3d CamFromWheelZero(const std::vector<Rigid3d>& poses, const WheelInfo& w) const {
    return CamFromLink(poses, w.parent) * rover.joints[std::size_t(w.joint)].parent_from_joint;
  }

  // A wheel's tread as seen in one frame, unrolled: row i is the angle phi0 + i dphi in the
  // wheel's zero frame (its joint frame at angle 0), column j the position across the tread. A
  // wheel rotation is a pure shift along the rows, so translational Lucas-Kanade is exact here
  // (it is not in the image, where the curved tread foreshortens and turns a window as it
  // rotates), and a correction marker is an upright rectangle of known size.
  struct Unrolled {
    cv::Mat lin;                   // CV_32F linear intensity of each cell
    cv::Mat img;                   // CV_8U, the lighting divided out (for the flow)
    cv::Mat seen;                  // CV_8U, 255 where the cell faces the camera inside the image
    cv::Mat inner;                 // seen eroded by the flow's window (its whole window seen)
    std::vector<cv::Mat> pyramid;  // of img, with derivatives, for Lucas-Kanade
    double phi0 = 0;
    int seen_r0 = 0, seen_r1 = -1;  // the rows that can have seen cells
    bool valid = false;
  };
  std::vector<Unrolled> prev_unrolled;  // per wheel, from the previous frame
  // Per wheel: tracks found in the previous frame. With fewer than kFewTracks the predicted
  // rotation is not trusted (start-up: the wheel speed is not known yet; or the estimate has
  // drifted off a wheel it barely saw) and the seed comes from a search.
  mutable std::vector<int> last_tracks;
  static constexpr int kFewTracks = 8;
  // A correction marker's centre from its edges: its noise per axis [cells].
  static constexpr double kMarkerEdgeSigmaCells = 0.05;
  // Rows [cells] between the predicted motion and standing still beyond which a track nearer to
  // standing still is refused (Flow).
  static constexpr double kStaticSeparation = 2.0;
  std::vector<std::pair<double, double>> unroll_step;  // per wheel: dphi [rad], dx [m]
  std::vector<int> unroll_rows;                        // per wheel: rows of its grid

  // The grid steps, fixed per wheel (from the nominal pose) so that frames share one scale:
  // about one image pixel per cell.
  void InitUnrollSteps() {
    const std::vector<double> zero(std::size_t(rover.num_states()), 0.0);
    std::vector<Rigid3d> poses;
    kinematics::ForwardKinematics(rover, zero.data(), &poses);
    for (const WheelInfo& w : wheels) {
      const Rigid3d T = CamFromWheelZero(poses, w);
      const double cells_per_m =
          std::max(PixelsPerRadian(T.t.normalized()), 1.0) / T.t.norm() / opt.tread_px_per_cell;
      const double dphi = 1.0 / (cells_per_m * w.cyl.radius);
      unroll_step.push_back({dphi, 1.0 / cells_per_m});
      // Rows: the arc facing the camera at the nominal pose, with a third more for other
      // poses, at most half a turn.
      int facing = 0;
      for (int k = 0; k < 360; ++k) facing += Facing(T, w, 2 * kPi * k / 360, 0) > 0.15;
      unroll_rows.push_back(int(std::ceil(std::min(kPi, 1.35 * 2 * kPi * facing / 360) / dphi)));
    }
  }

  Vec3d TreadPoint(const WheelInfo& w, double phi, double x) const {
    return Vec3d(x, w.cyl.radius * std::sin(phi), w.cyl.radius * std::cos(phi));
  }

  // Cosine between the tread's normal at (phi, x) and the line of sight.
  double Facing(const Rigid3d& cam_from_zero, const WheelInfo& w, double phi, double x) const {
    const Vec3d p = cam_from_zero * TreadPoint(w, phi, x);
    const Vec3d n = cam_from_zero.R * Vec3d(0, std::sin(phi), std::cos(phi));
    return n.dot(-p) / p.norm();
  }

  double Phi(const Unrolled& u, double row, std::size_t wi) const {
    return u.phi0 + row * unroll_step[wi].first;
  }
  double X(const Unrolled& u, double col, std::size_t wi) const {
    return (col - 0.5 * (u.lin.cols - 1)) * unroll_step[wi].second;
  }

  // +1 when turning the wheel joint raises phi (a rotation about -x), -1 about +x.
  double PhiSign(const WheelInfo& w) const {
    return rover.joints[std::size_t(w.joint)].axis[0] < 0 ? 1.0 : -1.0;
  }

  Unrolled Unroll(const cv::Mat& rgb, const Rigid3d& cam_from_zero, std::size_t wi) const {
    const WheelInfo& w = wheels[wi];
    const auto [dphi, dx] = unroll_step[wi];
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
    const int rows = unroll_rows[wi];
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
        r1 - r0 + 1, cols,
        [&](double col, double row) {
          // Whole rows of the grid (all but the few cells that do not interpolate) reuse the
          // row's sine and cosine.
          const int i = int(row) + r0;
          if (double(i - r0) == row && i < rows) {
            const RowTest& rt = row_test[std::size_t(i)];
            return Vec3d(cam_from_zero * Vec3d(X(u, col, wi), w.cyl.radius * rt.sin_phi,
                                               w.cyl.radius * rt.cos_phi));
          }
          return Vec3d(cam_from_zero * TreadPoint(w, Phi(u, row + r0, wi), X(u, col, wi)));
        },
        &map);
    // The image's pixels, relative to the map's region.
    const float ox = float(map.roi.x), oy = float(map.roi.y);
    const float w_max = float(cam.width() - 0.5), h_max = float(cam.height() - 0.5);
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
    const cv::Mat raw = Resample(rgb, map, false);
    // Seen cells lie in rows r0 .. r1, and in each row between its j0 and j1.
    for (int i = r0; i <= r1; ++i) {
      const RowTest& rt = row_test[std::size_t(i)];
      const std::uint8_t* seen = u.seen.ptr<std::uint8_t>(i);
      const std::uint8_t* in = raw.ptr<std::uint8_t>(i - r0);
      float* l = u.lin.ptr<float>(i);
      for (int j = rt.j0; j <= rt.j1; ++j)
        if (seen[j]) l[j] = lin.lut[in[j]];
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

  // Per row: the `quantile` of its seen cells (their mean for a negative quantile), then over
  // rows i +- half the mean (`mean`) or the median of those (rows with no seen cell left out).
  static constexpr std::size_t kSmallRank = 16;
  std::vector<float> RowLevels(const Unrolled& u, double quantile, int half, bool mean) const {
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

  // The unrolled treads of this frame, one per wheel (computed once, shared by the correction
  // markers and the flow, kept for the next frame's flow).
  std::vector<Unrolled> UnrollAll(const cv::Mat& rgb, const std::vector<Rigid3d>& poses) {
    if (unroll_step.empty()) InitUnrollSteps();
    std::vector<Unrolled> out(wheels.size());
    for (std::size_t wi = 0; wi < wheels.size(); ++wi) {
      out[wi] = Unroll(rgb, CamFromWheelZero(poses, wheels[wi]), wi);
      if (opt.flow && out[wi].valid) {  // built once, used against the previous and next frame
        cv::buildOpticalFlowPyramid(out[wi].img, out[wi].pyramid,
                                    cv::Size(opt.flow_window_px, opt.flow_window_px),
                                    opt.flow_levels);
        const int hw = opt.flow_window_px / 2;
        const cv::Mat& seen = out[wi].seen;
        cv::Mat& inner = out[wi].inner;
        inner.create(seen.size(), CV_8U);
        MorphSquare(MorphOp::kErode, seen.data, seen.step, seen.cols, seen.rows, hw, inner.data,
                    inner.step);
      }
    }
    return out;
  }

  // Where a step in `p` from the darker outside to the brighter inside crosses halfway between
  // the two levels beside it: `edge` is the first index the threshold took as inside, `dir` the
  // way inward (+1 or -1). The levels are read 3-4 cells out and 3-4 cells in (past the blur),
  // the crossing is searched within 2 cells of `edge` (the threshold is a fifth of the way up).
  static bool HalfCrossing(const std::vector<double>& p, int edge, int dir, double* at) {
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

  // A correction marker's centre on the tread grid [cells] from its edges: the mean profile
  // along the rows over the middle 60% of the marker's columns gives the leading and trailing
  // edges, the profile along the columns over the middle 60% of its rows the two sides.
  // `comp` is the thresholded component. False (and `row`, `col` untouched) when a profile
  // leaves the grid or the seen cells, or an edge is not found.
  static bool MarkerCentre(const Unrolled& u, const cv::Rect& comp, double* row, double* col) {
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

  // Wheel angle [rad] beyond which a correction marker predicted off the seen arc is not
  // searched for, once the wheel's flow tracks it (CorrectionMarkers).
  static constexpr double kCorrectionSearchMargin = 0.3;

  // True when the marker can be on the seen arc of wheel wi: always while the wheel's flow had
  // few tracks (start-up, or an estimate that lost the wheel: its angle is not trusted);
  // otherwise when its predicted place is within the marker's half length and
  // kCorrectionSearchMargin of the arc. A wheel whose estimate drifted by less than the arc's
  // width (~2 rad) still meets its marker: both are on the arc in some frames.
  bool MarkerCanBeSeen(const Unrolled& u, std::size_t wi, const double* state) const {
    const WheelInfo& w = wheels[wi];
    if (last_tracks.size() != wheels.size() || last_tracks[wi] < kFewTracks) return true;
    const kinematics::CorrectionMarker& cm = w.markers.front();
    const double dphi = unroll_step[wi].first;
    const double phi = cm.angle + PhiSign(w) * state[w.state];  // where the marker is predicted
    const double mid = Phi(u, 0.5 * (u.seen_r0 + u.seen_r1), wi);
    const double half = 0.5 * (u.seen_r1 - u.seen_r0 + 1) * dphi;
    return std::abs(std::remainder(phi - mid, 2 * kPi)) <=
           half + 0.5 * cm.length / w.cyl.radius + kCorrectionSearchMargin;
  }

  void CorrectionMarkers(const std::vector<Unrolled>& treads, const std::vector<Rigid3d>& poses,
                         const double* state, FrameMeasurements* fm) const {
    for (std::size_t wi = 0; wi < wheels.size(); ++wi) {
      const WheelInfo& w = wheels[wi];
      const Unrolled& u = treads[wi];
      if (w.markers.empty() || !u.valid || !MarkerCanBeSeen(u, wi, state)) continue;
      const auto [dphi, dx] = unroll_step[wi];
      // The bare tread's level per row: the 10th percentile of the row (the marker and its
      // blurred rim cover up to ~80% of its width), then the median over +-0.1 rad (grousers,
      // bright rows, fill under half of such a window; the lighting changes fast near the
      // terminator, so the window stays short).
      const std::vector<float> base = RowLevels(u, 0.1, int(0.1 / dphi), false);
      cv::Mat bright(u.lin.size(), CV_8U, cv::Scalar(0));
      for (int i = 0; i < u.lin.rows; ++i) {
        const float level = float(opt.correction_brightness) * base[std::size_t(i)];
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
      const Rigid3d T = CamFromWheelZero(poses, w);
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
      const double phi = Phi(u, row, wi), x = X(u, col, wi);
      if (Facing(T, w, phi, x) < kCorrectionMarkerMinCos) continue;
      Measurement m;
      m.type = MeasurementType::kCorrectionMarker;
      m.link = w.link;
      m.link_name = rover.links[std::size_t(w.link)].name;
      m.id = m.link_name + ":correction";
      m.p_in_link = TreadPoint(w, cm.angle, 0);
      if (!cam.Project(Vec3d(T * TreadPoint(w, phi, x)), &m.pixel)) continue;
      // Centroid noise in cells (about pixels), and the same as an angle.
      const double area = best->area;
      const double sigma_cells =
          from_edges ? kMarkerEdgeSigmaCells : std::max(0.2, 1.2 / std::sqrt(area));
      if (!FromPixel(cam, m.pixel, sigma_cells, &m.obs)) continue;
      // The marker (material angle a) is seen at phi = a + sign * theta.
      double theta = std::remainder(PhiSign(w) * (phi - cm.angle), 2 * kPi);
      if (theta < 0) theta += 2 * kPi;
      m.wheel_angle = theta;
      m.wheel_angle_sigma = sigma_cells * dphi;
      fm->measurements.push_back(m);
    }
  }

  // The row shift (material motion along the unrolled tread) that best matches the previous
  // tread to this one: normalised cross-correlation of the cells both frames see, for integer
  // shifts within +-range of `around`, refined by a parabola through the peak; on every
  // `stride`-th row and column.
  static double SearchRowShift(const Unrolled& prev, const Unrolled& cur, double around, int range,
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
        const std::uint8_t *ma = prev.seen.ptr<std::uint8_t>(i),
                           *mb = cur.seen.ptr<std::uint8_t>(j);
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

  // Shi-Tomasi corners by the rule of cv::goodFeaturesToTrack(img(area), ..., mask(area),
  // blockSize 5) -- the smaller eigenvalue of the gradients' tensor (3 x 3 Sobel) summed over a
  // 5 x 5 block; its 3 x 3 local maxima where the mask is set, off the area's outer ring;
  // strongest first (ties to the upper left, so the choice is deterministic), each `min_dist`
  // from those before, at most `max_count` -- but for the floor, `quality` times a strong corner
  // rather than the strongest (below). In integers and free of branches where it can be:
  // OpenCV's version took three times as long on the treads.
  static std::vector<cv::Point2f> GoodFeatures(const cv::Mat& img, const cv::Mat& mask,
                                               const cv::Rect& area, int max_count, double quality,
                                               double min_dist) {
    constexpr int kBlock = 2;            // half the block
    constexpr int kMargin = kBlock + 2;  // Sobel's pixel, the block, the 3 x 3 maximum
    std::vector<cv::Point2f> out;
    if (area.width <= 0 || area.height <= 0) return out;
    // The area with its margin, the image's edge reflected (OpenCV's default border).
    const cv::Rect ext(area.x - kMargin, area.y - kMargin, area.width + 2 * kMargin,
                       area.height + 2 * kMargin);
    const cv::Rect in = ext & cv::Rect(0, 0, img.cols, img.rows);
    cv::Mat pad;
    cv::copyMakeBorder(img(in), pad, in.y - ext.y, ext.br().y - in.br().y, in.x - ext.x,
                       ext.br().x - in.br().x, cv::BORDER_REFLECT_101);
    // Gradients on the area grown by kMargin - 1, their products summed over the block on the
    // area grown by 1 (separably: 5 rows per column, then 5 columns).
    const int gw = ext.width - 2, gh = ext.height - 2;
    std::vector<std::int32_t> gxx(std::size_t(gw * gh)), gxy(gxx.size()), gyy(gxx.size());
    for (int y = 0; y < gh; ++y) {
      const std::uint8_t* r0 = pad.ptr<std::uint8_t>(y);
      const std::uint8_t* r1 = pad.ptr<std::uint8_t>(y + 1);
      const std::uint8_t* r2 = pad.ptr<std::uint8_t>(y + 2);
      std::int32_t* oxx = &gxx[std::size_t(y * gw)];
      std::int32_t* oxy = &gxy[std::size_t(y * gw)];
      std::int32_t* oyy = &gyy[std::size_t(y * gw)];
      for (int x = 0; x < gw; ++x) {
        const std::int32_t dx = (r0[x + 2] - r0[x]) + 2 * (r1[x + 2] - r1[x]) + (r2[x + 2] - r2[x]);
        const std::int32_t dy =
            (r2[x] - r0[x]) + 2 * (r2[x + 1] - r0[x + 1]) + (r2[x + 2] - r0[x + 2]);
        oxx[x] = dx * dx;
        oxy[x] = dx * dy;
        oyy[x] = dy * dy;
      }
    }
    const int sw = area.width + 2, sh = area.height + 2;  // the scores: the area grown by 1
    std::vector<float> score(std::size_t(sw * sh));
    std::vector<std::int32_t> cxx(static_cast<std::size_t>(gw), 0), cxy(cxx.size(), 0),
        cyy(cxx.size(), 0);
    std::vector<float> sa(static_cast<std::size_t>(sw)), sb(sa.size()), sc(sa.size());
    for (int y = 0; y < sh; ++y) {
      // Column sums over the block's rows y .. y + 4 of the gradients (score row y is centred
      // on gradient row y + 2).
      if (y == 0) {
        for (int k = 0; k < 2 * kBlock + 1; ++k)
          for (int x = 0; x < gw; ++x) {
            const std::size_t i = std::size_t(k * gw + x);
            cxx[std::size_t(x)] += gxx[i];
            cxy[std::size_t(x)] += gxy[i];
            cyy[std::size_t(x)] += gyy[i];
          }
      } else {
        const std::size_t add = std::size_t((y + 2 * kBlock) * gw), sub = std::size_t((y - 1) * gw);
        for (int x = 0; x < gw; ++x) {
          cxx[std::size_t(x)] += gxx[add + std::size_t(x)] - gxx[sub + std::size_t(x)];
          cxy[std::size_t(x)] += gxy[add + std::size_t(x)] - gxy[sub + std::size_t(x)];
          cyy[std::size_t(x)] += gyy[add + std::size_t(x)] - gyy[sub + std::size_t(x)];
        }
      }
      // Row sums over the block's columns x .. x + 4, then the smaller eigenvalue (both loops
      // free of carried sums, so they vectorise).
      for (int x = 0; x < sw; ++x) {
        std::int32_t a = 0, b = 0, c = 0;
        for (int k = 0; k <= 2 * kBlock; ++k) {
          a += cxx[std::size_t(x + k)];
          b += cxy[std::size_t(x + k)];
          c += cyy[std::size_t(x + k)];
        }
        sa[std::size_t(x)] = float(a);
        sb[std::size_t(x)] = float(b);
        sc[std::size_t(x)] = float(c);
      }
      float* s = &score[std::size_t(y * sw)];
      for (int x = 0; x < sw; ++x) {
        const float h = 0.5f * (sa[std::size_t(x)] - sc[std::size_t(x)]), b = sb[std::size_t(x)];
        s[x] = 0.5f * (sa[std::size_t(x)] + sc[std::size_t(x)]) - std::sqrt(h * h + b * b);
      }
    }
    struct Candidate {
      float score;
      int x, y;
    };
    std::vector<Candidate> cand;
    // The 3 x 3 maxima: each score row's maximum over 3 columns, then over 3 rows (loops without
    // branches, which vectorise); like OpenCV, none on the area's outer ring.
    std::vector<float> row_max(score.size(), 0.0f);
    for (int r = 0; r < sh; ++r) {
      const float* sr = &score[std::size_t(r * sw)];
      float* h = &row_max[std::size_t(r * sw)];
      for (int x = 1; x + 1 < sw; ++x) h[x] = std::max(std::max(sr[x - 1], sr[x]), sr[x + 1]);
    }
    std::vector<std::uint8_t> keep(static_cast<std::size_t>(area.width));
    for (int y = 1; y + 1 < area.height; ++y) {
      const std::uint8_t* m = mask.ptr<std::uint8_t>(area.y + y) + area.x;
      const float* s = &score[std::size_t((y + 1) * sw + 1)];
      const float* up = &row_max[std::size_t(y * sw + 1)];
      const float* mid = up + sw;
      const float* down = mid + sw;
      for (int x = 0; x < area.width; ++x)
        keep[std::size_t(x)] =
            (m[x] != 0) & (s[x] > 0) & (s[x] >= std::max(std::max(up[x], mid[x]), down[x]));
      for (int x = 1; x + 1 < area.width; ++x)
        if (keep[std::size_t(x)]) cand.push_back({s[x], area.x + x, area.y + y});
    }
    if (cand.empty()) return out;
    auto stronger = [](const Candidate& p, const Candidate& q) {
      return p.score > q.score || (p.score == q.score && (p.y < q.y || (p.y == q.y && p.x < q.x)));
    };
    // The floor: `quality` times the corner ranked max_count / 4 + 1 (the 21st of 80), not the
    // strongest: a few corners far stronger than the tread's own (a correction marker at the
    // arc's edge, a cable or a glint in front of the tread) would set a floor that leaves the
    // wheel a handful of features.
    const std::size_t k_ref = std::min(cand.size() - 1, std::size_t(std::max(0, max_count / 4)));
    std::nth_element(cand.begin(), cand.begin() + long(k_ref), cand.end(), stronger);
    const float floor_score = float(quality) * cand[k_ref].score;
    cand.erase(std::remove_if(cand.begin(), cand.end(),
                              [&](const Candidate& c) { return c.score < floor_score; }),
               cand.end());
    std::sort(cand.begin(), cand.end(), stronger);
    // Spacing on a grid of min_dist cells: a point's neighbours sit in its 3 x 3 cells.
    const int cell = std::max(1, int(std::ceil(min_dist)));
    const int cw = area.width / cell + 1, ch = area.height / cell + 1;
    std::vector<std::vector<cv::Point2f>> grid(std::size_t(cw * ch));
    const float d2 = float(min_dist * min_dist);
    for (const Candidate& k : cand) {
      if (int(out.size()) >= max_count) break;
      const int gx = (k.x - area.x) / cell, gy = (k.y - area.y) / cell;
      bool free = true;
      for (int yy = std::max(0, gy - 1); free && yy <= std::min(ch - 1, gy + 1); ++yy)
        for (int xx = std::max(0, gx - 1); free && xx <= std::min(cw - 1, gx + 1); ++xx)
          for (const cv::Point2f& q : grid[std::size_t(yy * cw + xx)]) {
            const float dx = q.x - float(k.x), dy = q.y - float(k.y);
            if (dx * dx + dy * dy < d2) {
              free = false;
              break;
            }
          }
      if (!free) continue;
      const cv::Point2f p(float(k.x), float(k.y));
      grid[std::size_t(gy * cw + gx)].push_back(p);
      out.push_back(p);
    }
    return out;
  }

  void Flow(const std::vector<Unrolled>& treads, const std::vector<Rigid3d>& poses,
            const double* state, FrameMeasurements* fm) const {
    if (prev_unrolled.size() != treads.size() ||
        prev_state.size() != std::size_t(rover.num_states())) {
      last_tracks.clear();
      return;
    }
    std::vector<Rigid3d> prev_poses;
    kinematics::ForwardKinematics(rover, prev_state.data(), &prev_poses);
    if (last_tracks.size() != wheels.size()) last_tracks.assign(wheels.size(), 0);
    for (std::size_t wi = 0; wi < wheels.size(); ++wi) {
      const WheelInfo& w = wheels[wi];
      const Unrolled &cur = treads[wi], &prev = prev_unrolled[wi];
      const int tracks_before = last_tracks[wi];
      last_tracks[wi] = 0;  // this frame's, counted below (none when the wheel is not tracked)
      if (!cur.valid || !prev.valid || cur.pyramid.empty() || prev.pyramid.empty()) continue;
      const Rigid3d cam_from_zero = CamFromWheelZero(poses, w);
      const Rigid3d prev_cam_from_zero = CamFromWheelZero(prev_poses, w);
      // The seed: a material point moves along the rows by the predicted rotation.
      const double dtheta = state[w.state] - prev_state[std::size_t(w.state)];
      double row_shift = (prev.phi0 - cur.phi0 + PhiSign(w) * dtheta) / unroll_step[wi].first;
      if (tracks_before < kFewTracks) {
        // Up to 0.8 rad of wheel rotation either way of the prediction; coarse to fine: every
        // shift on every 4th row and column, then +-3 cells around the best on every other one
        // (a third of the work of the fine search over the whole range).
        const int range = std::min(int(0.8 / unroll_step[wi].first), cur.img.rows / 2);
        row_shift = SearchRowShift(prev, cur, SearchRowShift(prev, cur, row_shift, range, 4), 3, 2);
      }
      // Where a point that does not turn with the wheel moves along the rows (the grids of the
      // two frames are centred on different angles).
      const double static_shift = (prev.phi0 - cur.phi0) / unroll_step[wi].first;
      // Features only where the window is seen now and, moved by the predicted rotation, will
      // still be seen in this frame.
      cv::Mat mask(prev.inner.size(), CV_8U, cv::Scalar(0));
      const int hw = opt.flow_window_px / 2;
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
          GoodFeatures(prev.img, mask, area, opt.flow_max_features, 0.01, 3);
      if (a.empty()) continue;
      std::vector<cv::Point2f> b(a.size());
      for (std::size_t i = 0; i < a.size(); ++i)
        b[i] = cv::Point2f(a[i].x, a[i].y + float(row_shift));
      const cv::Size win(opt.flow_window_px, opt.flow_window_px);
      const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 8, 0.02);
      std::vector<std::uint8_t> st, st_back;
      std::vector<float> err, err_back;
      cv::calcOpticalFlowPyrLK(prev.pyramid, cur.pyramid, a, b, st, err, win, opt.flow_levels, term,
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
        if (std::hypot(b[i].x - a[i].x, b[i].y - a[i].y - float(row_shift)) > opt.flow_gate_px)
          continue;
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
        if (std::hypot(back[k].x - a[i].x, back[k].y - a[i].y) > opt.flow_fb_px) continue;
        const int bx = int(std::lround(b[i].x)), by = int(std::lround(b[i].y));
        // Back to the image: each end through its own frame's geometry.
        auto pixel = [&](const Rigid3d& T, const Unrolled& u, double col, double row, Vec2d* uv) {
          return cam.Project(Vec3d(T * TreadPoint(w, Phi(u, row, wi), X(u, col, wi))), uv);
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
        m.link_name = rover.links[std::size_t(w.link)].name;
        m.id = m.link_name + ":" + std::to_string(track++);
        if (!camera::PixelToBearing(cam, m.pixel, J * cov_cell * J.transpose(), &m.obs)) continue;
        if (!cam.Unproject(m.pixel_prev, &m.bearing_prev)) continue;
        fm->measurements.push_back(m);
        ++last_tracks[wi];
      }
    }
  }

  FrameMeasurements Measure(const Image& rgb_in, TimestampNs t, const double* predicted,
                            bool full_frame) {
    if (rgb_in.width != cam.width() || rgb_in.height != cam.height() ||
        rgb_in.rgb.size() != std::size_t(rgb_in.width) * rgb_in.height * 3)
      throw InputError("frame " + std::to_string(t) + " ns", "image",
                       "expected the camera's " + std::to_string(cam.width()) + "x" +
                           std::to_string(cam.height()) + " px, got " +
                           std::to_string(rgb_in.width) + "x" + std::to_string(rgb_in.height) +
                           (rgb_in.rgb.empty() ? " (no pixel data)" : ""));
    Clock::time_point t_start = Clock::now();
    FrameMeasurements fm;
    fm.timestamp_ns = t;
    const cv::Mat rgb(rgb_in.height, rgb_in.width, CV_8UC3,
                      const_cast<std::uint8_t*>(rgb_in.rgb.data()));
    std::vector<Rigid3d> poses;
    if (predicted) kinematics::ForwardKinematics(rover, predicted, &poses);
    MeasureTimes& times = fm.times;
    auto t0 = Clock::now();
    // With two threads the tracked tags and the colour markers are measured beside the treads
    // (they share nothing but the image and the poses) and put first, as in one thread: the
    // same measurements in the same order.
    const bool beside = opt.tags && predicted && !full_frame && opt.threads > 1;
    std::future<FrameMeasurements> tags_beside;
    if (beside) {
      tags_beside = std::async(std::launch::async, [this, &rgb, &poses] {
        FrameMeasurements side;
        Clock::time_point start = Clock::now();
        TrackTags(rgb, poses, &side);
        side.times.tags_ms = MsSince(&start);
        if (opt.colour) {
          ColourMarkers(rgb, poses, &side);
          side.times.colour_ms = MsSince(&start);
        }
        return side;
      });
    } else if (opt.tags) {
      if (!predicted || full_frame)
        DetectFullFrame(rgb, &fm);
      else
        TrackTags(rgb, poses, &fm);
      times.tags_ms = MsSince(&t0);
    }
    if (predicted) {
      if (opt.colour && !beside) {
        ColourMarkers(rgb, poses, &fm);
        times.colour_ms = MsSince(&t0);
      }
      if (opt.correction || opt.flow) {
        std::vector<Unrolled> treads = UnrollAll(rgb, poses);
        times.treads_ms = MsSince(&t0);
        if (opt.correction) {
          CorrectionMarkers(treads, poses, predicted, &fm);
          times.correction_ms = MsSince(&t0);
        }
        if (opt.flow && !prev_state.empty()) {
          Flow(treads, poses, predicted, &fm);
          fm.prev_timestamp_ns = prev_t;
          times.flow_ms = MsSince(&t0);
        } else {
          last_tracks.clear();  // no wheel tracked in this frame
        }
        prev_unrolled = std::move(treads);
      }
      prev_state.assign(predicted, predicted + rover.num_states());
      prev_t = t;
    } else {
      prev_state.clear();
      prev_unrolled.clear();
      last_tracks.clear();
    }
    if (tags_beside.valid()) {
      FrameMeasurements side = tags_beside.get();
      fm.measurements.insert(fm.measurements.begin(),
                             std::make_move_iterator(side.measurements.begin()),
                             std::make_move_iterator(side.measurements.end()));
      fm.tags_rejected += side.tags_rejected;
      fm.tags_by_detector += side.tags_by_detector;
      fm.markers_dropped += side.markers_dropped;
      times.tags_ms = side.times.tags_ms;
      times.colour_ms = side.times.colour_ms;
    }
    times.total_ms = MsSince(&t_start);
    return fm;
  }
};

Measurer::Measurer(const kinematics::RoverModel& rover, const camera::Camera& camera,
                   const MeasureOptions& options)
    : impl_(std::make_unique<Impl>(rover, camera, options)) {}

Measurer::~Measurer() = default;

FrameMeasurements Measurer::Measure(const Image& rgb, TimestampNs timestamp_ns,
                                    const double* predicted, bool full_frame) {
  return impl_->Measure(rgb, timestamp_ns, predicted, full_frame);
}

void Measurer::Reset() {
  impl_->prev_unrolled.clear();
  impl_->last_tracks.clear();
  impl_->prev_state.clear();
}

bool TagCornerCovariance(const std::array<Vec2d, 4>& q, double sigma_px, double ends_corr,
                         double common_sigma_px, Eigen::Matrix<double, 8, 8>* cov_px) {
  std::array<Vec2d, 4> normal;  // all outward or all inward, as the corners run
  for (std::size_t j = 0; j < 4; ++j) {
    const Vec2d d = q[(j + 1) % 4] - q[j];
    if (!(d.norm() > 0)) return false;
    normal[j] = Vec2d(-d.y(), d.x()).normalized();
  }
  // Corner k's offset from its edges' offsets across them: N_k dx = (d_(k-1), d_k), the rows
  // of N_k the normals of edges k - 1 and k.
  Eigen::Matrix<double, 8, 8> A = Eigen::Matrix<double, 8, 8>::Zero();  // corners from the
  // edges' end offsets (e_j start, e_j end for edge j at 2 j, 2 j + 1)
  Eigen::Matrix<double, 8, 1> u;  // the corners' offsets for a unit offset of every edge
  for (int k = 0; k < 4; ++k) {
    Mat2d N;
    N.row(0) = normal[std::size_t((k + 3) % 4)].transpose();
    N.row(1) = normal[std::size_t(k)].transpose();
    if (!(std::abs(N.determinant()) > 0.1)) return false;  // as Intersect
    const Mat2d N_inv = N.inverse();
    // Corner k is the end of edge k - 1 and the start of edge k.
    A.block<2, 1>(2 * k, 2 * ((k + 3) % 4) + 1) = N_inv.col(0);
    A.block<2, 1>(2 * k, 2 * k) = N_inv.col(1);
    u.segment<2>(2 * k) = N_inv * Vec2d(1, 1);
  }
  Eigen::Matrix<double, 8, 8> E = Eigen::Matrix<double, 8, 8>::Zero();  // the edges' end offsets
  for (int j = 0; j < 4; ++j) {
    E(2 * j, 2 * j) = E(2 * j + 1, 2 * j + 1) = sigma_px * sigma_px;
    E(2 * j, 2 * j + 1) = E(2 * j + 1, 2 * j) = ends_corr * sigma_px * sigma_px;
  }
  *cov_px = A * E * A.transpose() + common_sigma_px * common_sigma_px * u * u.transpose();
  return true;
}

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
