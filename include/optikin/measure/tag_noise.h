// How a tag's four corners err together when they are the intersections of its edges' fitted
// lines (docs/measurements.md, "Corners that share an edge").
#pragma once

#include <Eigen/Core>
#include <array>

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

}  // namespace optikin::measure
