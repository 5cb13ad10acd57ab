// Tracked tags without the detector: a tracked tag's four black-square edges are searched near
// their predicted lines in its rectified view (views.h), each fitted as a straight line; the
// corners are the lines' intersections, and the tag's code is read through them. libapriltag's
// own refinement (refine_edges) works this way from the quads it finds; here the prediction
// replaces finding the quads, which was most of the tags' time (docs/measurements.md).
#pragma once

#include <apriltag/apriltag.h>

#include <algorithm>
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

// Mean grey level of the white and of the black cells along a tag's border square, from
// `sample(tx, ty)` at tag coordinates ([-1, 1] the border square of `width_at_border` cells;
// negative: outside the view): the ring of cells just inside the square (black in a classic
// family, white when `reversed_border`) and the ring just outside it (the other colour), at
// ±(1 ∓ 1 / width_at_border). -1 when none sampled.
template <typename F>
void BorderLevels(F&& sample, int width_at_border, bool reversed_border, double* white,
                  double* black) {
  double s_in = 0, s_out = 0;
  int n_in = 0, n_out = 0;
  const double cell = 2.0 / double(std::max(width_at_border, 3));
  const double along = 1 - cell;  // within the square's corner cells
  for (int i = 0; i <= 6; ++i) {
    const double s = -along + (2 * along) * i / 6.0;
    for (const double side : {-1.0, 1.0}) {
      for (const double r : {1 - 0.5 * cell, 1 + 0.5 * cell}) {
        for (const double val : {sample(s, side * r), sample(side * r, s)}) {
          if (val < 0) continue;
          (r < 1 ? s_in : s_out) += val;
          ++(r < 1 ? n_in : n_out);
        }
      }
    }
  }
  const double in = n_in ? s_in / n_in : -1, out = n_out ? s_out / n_out : -1;
  *white = reversed_border ? in : out;
  *black = reversed_border ? out : in;
}

// A tracked tag's corners in its view `patch` (linear grey, pixel centres at integers) from the
// predicted ones (its border square's, kinematics/tag_family.h; a reversed border's edges are
// white inside): the four edges searched within ~a cell of their predicted lines and fitted,
// then again within 1.5 px of the fitted lines until the corners settle; the corners are the
// lines' intersections. The tag's bits, read through those corners against the border's two
// levels (a bit between their geometric and arithmetic means, as a white cell in a cast shadow
// is, counts as an erasure), must be code `id` of `family` within the errors-and-erasures bound
// (at most TrackedBitErrors errors, apriltag_families.h; 2 errors + erasures <= distance - 3).
// `contrast`: the border's white minus its black, linear, in [0, 1].
bool FitTag(const cv::Mat& patch, const apriltag_family_t& family, int id,
            const std::array<Vec2d, 4>& pred, std::array<Vec2d, 4>* q, double* contrast);

}  // namespace optikin::measure
