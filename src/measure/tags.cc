#include "tags.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "apriltag_families.h"
#include "grid_map.h"
#include "optikin/core/error.h"
#include "optikin/measure/tag_noise.h"
#include "tag_edges.h"

namespace optikin::measure {

using kinematics::Rigid3d;

namespace {
constexpr double kFitViewMargin = 0.15;  // a tracked tag's view for FitTag
}  // namespace

TagMeasurer::TagMeasurer(const kinematics::RoverModel& rover, const camera::Camera& cam,
                         const TagOptions& options, const Linearizer& lin)
    : rover_(rover), cam_(cam), opt_(options), lin_(lin) {
  detector_ = apriltag_detector_create();
  detector_->quad_decimate = float(std::max(1, opt_.full_frame_decimate));
  detector_->nthreads = 1;
  detector_->refine_edges = 1;
  local_ = apriltag_detector_create();
  local_->quad_decimate = float(std::max(1.0, opt_.view_decimate));
  local_->nthreads = 1;
  local_->refine_edges = 1;
  for (std::size_t l = 0; l < rover_.links.size(); ++l) {
    for (const auto& t : rover_.links[l].tags) {
      const kinematics::TagFamilyLayout* layout = kinematics::FindTagFamily(t.family);
      if (!families_.count(t.family)) {
        apriltag_family_t* f = layout ? CreateApriltagFamily(t.family) : nullptr;
        if (!f)
          throw UnsupportedError("rover '" + rover_.name + "', link '" + rover_.links[l].name +
                                 "': tag family '" + t.family +
                                 "' (supported: " + kinematics::TagFamilyNames() + ")");
        families_[t.family] = f;
        // The full frame: one bit corrected, as its detections are accepted. Tracked tags in
        // their views: as many as they may have misread (apriltag_families.h).
        apriltag_detector_add_family_bits(detector_, f, 1);
        apriltag_detector_add_family_bits(local_, f, TrackedDecodeBits(*f));
      }
      tag_by_id_[t.id] = tags_.size();
      tags_.push_back({int(l), t.id, t.size, t.link_from_tag, layout, families_.at(t.family)});
    }
  }
}

TagMeasurer::~TagMeasurer() {
  apriltag_detector_destroy(detector_);
  apriltag_detector_destroy(local_);
  for (auto& [name, f] : families_) DestroyApriltagFamily(f);
}

// Edge noise averages down along the edge; a floor for what the fit cannot resolve.
double TagMeasurer::CornerSigma(double contrast, double edge_px, double floor_px) {
  const double c = std::max(contrast, 0.02);
  const double noise = 0.01 / (c * std::sqrt(std::max(edge_px, 4.0)));  // 8-bit noise ~1.5 DN
  return std::sqrt(floor_px * floor_px + noise * noise);
}

void TagMeasurer::AddCorner(const TagInfo& t, int k, const Vec3d& bearing, const Mat2d& cov,
                            std::vector<Measurement>* out) const {
  Measurement m;
  m.type = MeasurementType::kTagCorner;
  m.link = t.link;
  m.link_name = rover_.links[std::size_t(t.link)].name;
  m.id = std::to_string(t.id) + ":" + std::to_string(k);
  m.p_in_link = t.link_from_tag * TagCorners(t.size)[std::size_t(k)];
  m.obs.bearing = bearing;
  m.obs.tangent_basis = camera::TangentBasis(bearing);
  m.obs.cov_tangent = cov;
  cam_.Project(bearing, &m.pixel);
  out->push_back(m);
}

void TagMeasurer::DetectFullFrame(const cv::Mat& rgb, FrameMeasurements* fm, bool start) {
  // Detect in linear intensity: anti-aliased edges in gamma-encoded values pull the fitted
  // lines (docs/measurements.md).
  cv::cvtColor(rgb, grey_lin_, cv::COLOR_RGB2GRAY);
  cv::LUT(grey_lin_, cv::Mat(1, 256, CV_8U, const_cast<std::uint8_t*>(lin_.lut8.data())),
          grey_lin_);
  std::vector<bool> found_tag(tags_.size(), false);
  std::size_t n_found = 0;
  // One pass of libapriltag on `im` (its pixels `scale` times the camera's), quads found at
  // 1/`decimate`; the rover's tags not found yet are added.
  auto detect = [&](const cv::Mat& im_mat, double scale, double decimate) {
    detector_->quad_decimate = float(decimate);
    image_u8_t im{im_mat.cols, im_mat.rows, int(im_mat.step), im_mat.data};
    zarray_t* found = apriltag_detector_detect(detector_, &im);
    for (int i = 0; i < zarray_size(found); ++i) {
      apriltag_detection_t* d;
      zarray_get(found, i, &d);
      const auto it = tag_by_id_.find(d->id);
      if (it == tag_by_id_.end() || d->hamming > 1 || d->family != tags_[it->second].family) {
        ++fm->tags_rejected;
        continue;
      }
      if (found_tag[it->second]) continue;
      found_tag[it->second] = true;
      ++n_found;
      const TagInfo& t = tags_[it->second];
      for (int k = 0; k < 4; ++k) {
        // libapriltag's pixel centres at +0.5; the scaled image's pixel x_up is the camera's
        // (x_up + 0.5) / scale - 0.5 (cv::resize).
        const Vec2d uv(d->p[k][0] / scale - 0.5, d->p[k][1] / scale - 0.5);
        camera::BearingMeasurement b;
        if (!FromPixel(cam_, uv, opt_.sigma_full_frame_px, &b)) continue;
        AddCorner(t, k, b.bearing, b.cov_tangent, &fm->measurements);
      }
    }
    apriltag_detections_destroy(found);
  };
  detect(grey_lin_, 1, std::max(1, opt_.full_frame_decimate));
  // At start-up, a tag missed is a link the estimator cannot place: look again at full
  // resolution, then upsampled (small or oblique tags, ~1 px cells, are found only there:
  // docs/measurements.md). Once, so the cost (~0.2 s at 800 x 600) is paid once.
  if (start && n_found < tags_.size() && opt_.full_frame_decimate > 1) detect(grey_lin_, 1, 1);
  if (start && n_found < tags_.size() && opt_.start_upsample > 1) {
    cv::resize(grey_lin_, grey_up_, cv::Size(), opt_.start_upsample, opt_.start_upsample,
               cv::INTER_LINEAR);
    detect(grey_up_, opt_.start_upsample, 1);
  }
  detector_->quad_decimate = float(std::max(1, opt_.full_frame_decimate));
  fm->full_frame_tags = true;
}

bool TagMeasurer::Emit(const TagInfo& t, const VirtualView& v, double up,
                       const std::array<Vec3d, 4>& pred, const std::array<Vec2d, 4>& q,
                       double contrast, double floor_px, double ends_corr, double common_sigma,
                       FrameMeasurements* fm) const {
  std::array<Vec3d, 4> rays;
  for (int k = 0; k < 4; ++k) {
    rays[std::size_t(k)] = v.Ray(q[std::size_t(k)][0], q[std::size_t(k)][1]);
    Vec2d a, b;
    cam_.Project(rays[std::size_t(k)], &a);
    cam_.Project(pred[std::size_t(k)], &b);
    if (!((a - b).norm() <= opt_.gate_px)) return false;
  }
  // Noise in the fisheye's pixels (the view's divided by `up`), then in the view's.
  const double sigma = CornerSigma(contrast, (q[0] - q[1]).norm() / up, floor_px);
  // Each edge's own: wider where the cells across it are narrow (an oblique tag).
  const std::array<double, 4> cells = CellsAcrossEdges(q, t.layout->width_at_border);
  std::array<double, 4> edge_sigma;
  for (std::size_t j = 0; j < 4; ++j)
    edge_sigma[j] =
        up * std::hypot(sigma, NarrowCellSigma(cells[j] / up, opt_.narrow_cell_sigma_px));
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
                     TagCornerCovariance(q, edge_sigma, ends_corr, up * common_sigma, &C);
  for (int k = 0; k < 4; ++k) {
    const std::size_t i = std::size_t(k), i1 = std::size_t((k + 1) % 4),
                      i2 = std::size_t((k + 2) % 4);
    // (Without the lines: the worse of the corner's two edges, each way.)
    const double s = std::max(edge_sigma[i], edge_sigma[std::size_t((k + 3) % 4)]);
    const Mat2d c = lines ? Mat2d(C.block<2, 2>(2 * k, 2 * k)) : Mat2d(s * s * Mat2d::Identity());
    AddCorner(t, k, rays[i], M[i] * c * M[i].transpose(), &fm->measurements);
    if (!lines) continue;
    Measurement& m = fm->measurements.back();
    m.cov_tangent_next = M[i] * C.block<2, 2>(2 * k, 2 * int(i1)) * M[i1].transpose();
    m.cov_tangent_opposite = M[i] * C.block<2, 2>(2 * k, 2 * int(i2)) * M[i2].transpose();
  }
  return true;
}

void TagMeasurer::Track(const cv::Mat& rgb, const std::vector<Rigid3d>& poses,
                        FrameMeasurements* fm) {
  for (const TagInfo& t : tags_) {
    const Rigid3d cam_from_tag = CamFromLink(rover_, poses, t.link) * t.link_from_tag;
    const Vec3d centre = cam_from_tag.t;
    const Vec3d normal = cam_from_tag.R.col(2);
    if (!(normal.dot(-centre) > 0)) continue;  // facing away
    std::array<Vec3d, 4> pred;
    bool in = true;
    for (int k = 0; k < 4; ++k) {
      pred[std::size_t(k)] = cam_from_tag * TagCorners(t.size)[std::size_t(k)];
      Vec2d uv;
      in = in && cam_.Project(pred[std::size_t(k)], &uv) && cam_.InImage(uv);
    }
    if (!in) continue;
    // The view: centred on the tag, at the fisheye's native resolution there.
    VirtualView v = ViewTowards(cam_, centre);
    // half-extent of the printed tag (a classic family's white border) in the view's plane
    const double printed = kinematics::TagPrintedSize(*t.layout, t.size);
    double half = 0;
    bool in_front = true;
    for (const Vec3d& c : TagCorners(printed)) {
      const Vec3d p = v.R.transpose() * (cam_from_tag * c);
      in_front = in_front && p.z() > 0;
      if (in_front) half = std::max({half, std::abs(p.x() / p.z()), std::abs(p.y() / p.z())});
    }
    if (!in_front) continue;  // a tag spanning half the sphere: no pinhole view holds it
    // A tag whose cells are narrow at the fisheye's resolution is seen in a finer view: the
    // detector finds no quad where a cell is ~1 px (its gradients cluster too few pixels), yet
    // decodes the same tag upsampled 2x (world 6 of the randomised worlds: knuckle tags with
    // 1.1 px cells never found). The information is the fisheye's: noise stays in its pixels.
    double up = 1;
    {
      std::array<Vec2d, 4> pred_native;
      for (int k = 0; k < 4; ++k) pred_native[std::size_t(k)] = v.Pixel(pred[std::size_t(k)]);
      const std::array<double, 4> cells = CellsAcrossEdges(pred_native, t.layout->width_at_border);
      const double narrowest = *std::min_element(cells.begin(), cells.end());
      if (narrowest > 0 && narrowest < opt_.view_min_cell_px)
        up = std::min(opt_.view_max_upsample, opt_.view_min_cell_px / narrowest);
      v.f *= up;
    }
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
          cam_, v.n, v.n, [&](double px, double py) { return v.Ray(px, py); }, &map);
      patch = Resample(rgb, map, lin_.lut8.data());
      if (!blank) return;
      std::vector<cv::Point> outline;
      for (const Vec3d& c : TagCorners(printed)) {
        const Vec2d px = v.Pixel(cam_from_tag * c);
        outline.emplace_back(int(std::lround(px.x())), int(std::lround(px.y())));
      }
      cv::Mat keep(patch.size(), CV_8U, cv::Scalar(0));
      cv::fillConvexPoly(keep, outline, cv::Scalar(255));
      const int grow = int(std::ceil(opt_.gate_px)) + 2;
      cv::dilate(keep, keep,
                 cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * grow + 1, 2 * grow + 1)));
      patch.setTo(cv::Scalar(255), ~keep);
    };
    if (opt_.fit_edges) {
      // The fit reads the black square, the white border and a few pixels beyond: a view
      // just larger than the tag (a third of the pixels of the detector's).
      make_view(kFitViewMargin, false);
      std::array<Vec2d, 4> pred_view;
      for (int k = 0; k < 4; ++k) pred_view[std::size_t(k)] = v.Pixel(pred[std::size_t(k)]);
      std::array<Vec2d, 4> q;
      double contrast = 0;
      if (FitTag(patch, *t.family, t.id, pred_view, &q, &contrast)) {
        if (!Emit(t, v, up, pred, q, contrast, opt_.sigma_floor_px, opt_.edge_ends_corr,
                  opt_.edge_common_sigma_px, fm))
          ++fm->tags_rejected;
        continue;
      }
    }
    // No fit (the prediction too far off, an edge not found, the code not this tag's): the
    // detector in the view.
    ++fm->tags_by_detector;
    make_view(opt_.view_margin, true);
    image_u8_t im{patch.cols, patch.rows, int(patch.step), patch.data};
    zarray_t* found = apriltag_detector_detect(local_, &im);
    for (int i = 0; i < zarray_size(found); ++i) {
      apriltag_detection_t* d;
      zarray_get(found, i, &d);
      if (d->id != t.id || d->hamming > TrackedBitErrors(*t.family) || d->family != t.family) {
        ++fm->tags_rejected;
        continue;
      }
      // Contrast (linear) between the border's white and black cells, along the edges.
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
      BorderLevels(sample, t.layout->width_at_border, t.layout->reversed_border, &white, &black);
      std::array<Vec2d, 4> q;
      for (int k = 0; k < 4; ++k) q[std::size_t(k)] = Vec2d(d->p[k][0] - 0.5, d->p[k][1] - 0.5);
      const double contrast = white >= 0 && black >= 0 ? (white - black) / 255.0 : 0.0;
      if (!Emit(t, v, up, pred, q, contrast, opt_.sigma_detector_floor_px,
                opt_.edge_ends_corr_detector, opt_.edge_common_sigma_detector_px, fm)) {
        ++fm->tags_rejected;
        continue;
      }
      break;
    }
    apriltag_detections_destroy(found);
  }
}

bool TagCornerCovariance(const std::array<Vec2d, 4>& q, double sigma_px, double ends_corr,
                         double common_sigma_px, Eigen::Matrix<double, 8, 8>* cov_px) {
  return TagCornerCovariance(q, {sigma_px, sigma_px, sigma_px, sigma_px}, ends_corr,
                             common_sigma_px, cov_px);
}

std::array<double, 4> CellsAcrossEdges(const std::array<Vec2d, 4>& q, int width_at_border) {
  std::array<double, 4> out{};
  for (std::size_t j = 0; j < 4; ++j) {
    const Vec2d a = q[j], d = q[(j + 1) % 4] - a;
    const Vec2d across = 0.5 * (q[(j + 2) % 4] + q[(j + 3) % 4]) - a;
    const double len = d.norm();
    out[j] =
        len > 0 ? std::abs(d.x() * across.y() - d.y() * across.x()) / len / width_at_border : 0;
  }
  return out;
}

bool TagCornerCovariance(const std::array<Vec2d, 4>& q, const std::array<double, 4>& sigma_px,
                         double ends_corr, double common_sigma_px,
                         Eigen::Matrix<double, 8, 8>* cov_px) {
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
    const double v = sigma_px[std::size_t(j)] * sigma_px[std::size_t(j)];
    E(2 * j, 2 * j) = E(2 * j + 1, 2 * j + 1) = v;
    E(2 * j, 2 * j + 1) = E(2 * j + 1, 2 * j) = ends_corr * v;
  }
  *cov_px = A * E * A.transpose() + common_sigma_px * common_sigma_px * u * u.transpose();
  return true;
}

}  // namespace optikin::measure
