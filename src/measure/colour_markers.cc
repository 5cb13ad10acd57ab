#include "colour_markers.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "components.h"
#include "morphology.h"
#include "occlusion.h"

namespace optikin::measure {

using kinematics::Rigid3d;

void ColourMarkerMeasurer::Measure(const cv::Mat& rgb, const std::vector<Rigid3d>& poses,
                                   FrameMeasurements* fm) const {
  const std::vector<Occluder> occluders = Occluders(rover_, poses);
  for (std::size_t l = 0; l < rover_.links.size(); ++l) {
    for (const auto& mk : rover_.links[l].colour_markers) {
      const Rigid3d cam_from_link = CamFromLink(rover_, poses, int(l));
      const Vec3d c = cam_from_link * mk.p_in_link;
      const Vec3d n = cam_from_link.R * mk.normal_in_link.normalized();
      if (!(n.dot(-c) > 0)) continue;
      Vec2d uv_c;
      if (!cam_.Project(c, &uv_c) || !cam_.InImage(uv_c)) continue;
      // Predicted outline: the rim projected.
      const Vec3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
      double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
      std::vector<cv::Point> outline;
      for (int k = 0; k < 16; ++k) {
        const double a = 2 * kPi * k / 16;
        Vec2d uv;
        if (!cam_.Project(Vec3d(c + mk.radius * (std::cos(a) * e1 + std::sin(a) * e2)), &uv))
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
      const double g = opt_.gate_px;
      const cv::Rect box = cv::Rect(cv::Point(int(umin - g), int(vmin - g)),
                                    cv::Point(int(umax + g) + 1, int(vmax + g) + 1)) &
                           cv::Rect(0, 0, rgb.cols, rgb.rows);
      if (box.area() <= 0) continue;
      // Chromaticity of the marker colour and of each pixel (linear).
      const double ms = mk.rgb[0] + mk.rgb[1] + mk.rgb[2];
      const Vec3d mchroma(mk.rgb[0] / ms, mk.rgb[1] / ms, mk.rgb[2] / ms);
      const double tol2 = opt_.chroma_tol * opt_.chroma_tol;
      cv::Mat mask(box.size(), CV_8U, cv::Scalar(0));
      cv::Mat lum(box.size(), CV_32F);
      std::vector<Vec3d> linrgb(std::size_t(box.area()));
      const float* lut = lin_.lut.data();  // local pointers: the byte stores alias nothing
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
      const bool half_shadow = p10 <= 0 || p90 / p10 > opt_.shadow_ratio;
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
      m.link_name = rover_.links[l].name;
      m.id = mk.name;
      m.p_in_link = mk.p_in_link;
      m.pixel = uv;
      // Centroid noise: rim noise averaged over the area; floor for the centroid's offset from
      // the projected centre (perspective and lens), ~0.1 px on rendered logs (measured as the
      // whitened error against the truth: chi2/dof 4.3 with a 0.05 px floor).
      const double sigma = std::max(0.3, 0.6 / std::sqrt(double(area)));
      if (!FromPixel(cam_, uv, sigma, &m.obs)) continue;
      fm->measurements.push_back(m);
    }
  }
}

}  // namespace optikin::measure
