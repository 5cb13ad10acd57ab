// Tracked tags without the detector: a tracked tag's four black-square edges are searched near
// their predicted lines in its rectified view (views.h), each fitted as a straight line; the
// corners are the lines' intersections, and the tag's code is read through them. libapriltag's
// own refinement (refine_edges) works this way from the quads it finds; here the prediction
// replaces finding the quads, which was most of the tags' time (docs/measurements.md).
#pragma once

#include <apriltag/apriltag.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>

#include "optikin/core/types.h"

namespace optikin::measure {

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
             double min_step, double min_found, EdgeLine* line);

// Where two lines cross; false when they are within ~6 degrees of parallel.
bool Intersect(const EdgeLine& l1, const EdgeLine& l2, Vec2d* x);

// Mean grey level of the white border and of the black square along the tag's edges, from
// `sample(tx, ty)` at tag coordinates ([-1, 1] the black square; negative: outside the view):
// the black border cells sit at ±0.875, the white border at ±1.125. -1 when none sampled.
template <typename F>
void BorderLevels(F&& sample, double* white, double* black) {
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

// A tracked tag's corners in its view `patch` (linear grey, pixel centres at integers) from the
// predicted ones: the four edges searched within ~a cell of their predicted lines and fitted,
// then again within 1.5 px of the fitted lines until the corners settle; the corners are the
// lines' intersections. The tag's bits, read through those corners against the middle of the
// border's two levels, must be code `id` of `family` within one bit (the detector's rule here).
// `contrast`: white border minus black square, linear, in [0, 1].
bool FitTag(const cv::Mat& patch, const apriltag_family_t& family, int id,
            const std::array<Vec2d, 4>& pred, std::array<Vec2d, 4>* q, double* contrast);

}  // namespace optikin::measure
