// How a tag's four corners err together when they are the intersections of its edges' fitted
// lines (docs/measurements.md, "Corners that share an edge").
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>

#include "optikin/core/types.h"

namespace optikin::measure {

// The noise of a tag's four corners (pixels of one image, in order around the tag) found as the
// intersections of its edges' fitted lines, edge j running from corner j to corner j + 1:
// - each end of an edge is off across it by `sigma_px`, the two ends of one edge with
//   correlation `ends_corr` (an angle error moves them oppositely), edges independent;
// - and all four edges are off outwards together by a common offset of sd `common_sigma_px`
//   (what blur and the edge finder leave in the tag's apparent size).
// Gives the 8 x 8 covariance [px^2] of (corner 0 x, y, corner 1 x, y, ...); for a square and
// no common term, each corner's block is (sigma_px^2 I) and corners across the tag are
// independent. False when two adjacent edges are within ~6 degrees of parallel.
bool TagCornerCovariance(const std::array<Vec2d, 4>& corners_px, double sigma_px, double ends_corr,
                         double common_sigma_px, Eigen::Matrix<double, 8, 8>* cov_px);
// The same with each edge's own `sigma_px[j]` (edge j from corner j to corner j + 1).
bool TagCornerCovariance(const std::array<Vec2d, 4>& corners_px,
                         const std::array<double, 4>& sigma_px, double ends_corr,
                         double common_sigma_px, Eigen::Matrix<double, 8, 8>* cov_px);

// The cells of a tag's code grid across each of its edges [px]: the distance from edge j's line
// to the midpoint of the edge across from it, over the border square's `width_at_border` cells
// (8 for tag36h11, kinematics/tag_family.h). A tag seen obliquely has narrow cells across the
// edges nearly along the line of sight.
std::array<double, 4> CellsAcrossEdges(const std::array<Vec2d, 4>& corners_px, int width_at_border);

// The sd [px] an edge's fitted line gains when the cells beside it are narrow: the blur of a
// cell's width mixes the black border cell's and white border cell's neighbours into the
// step (a bit of the code, what lies beyond the tag), and the fitted line follows them.
// `a_px` at 1.75 px cells, falling as (1.75 / cell)^2.5 (docs/measurements.md, "Narrow cells").
inline double NarrowCellSigma(double cell_px, double a_px) {
  const double c = std::max(cell_px, 0.5);
  return a_px * std::pow(1.75 / c, 2.5);
}

}  // namespace optikin::measure
