// Shi-Tomasi corners for the wheel flow, by the rule of cv::goodFeaturesToTrack in integers and
// mostly without branches (OpenCV's version took three times as long on the treads). The scores
// are exact integers where OpenCV's are rounded floats, so near-ties come out in another order:
// 85-98% of the corners are OpenCV's on random textures (tests/measure/good_features_test.cc).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace optikin::measure {

// Corners by the rule of cv::goodFeaturesToTrack(img(area), ..., mask(area), blockSize 5) --
// the smaller eigenvalue of the gradients' tensor (3 x 3 Sobel) summed over a 5 x 5 block; its
// 3 x 3 local maxima where the mask is set, off the area's outer ring; strongest first (ties to
// the upper left, so the choice is deterministic), each `min_dist` from those before, at most
// `max_count` -- but for the floor, `quality` times the corner ranked max_count / 4 + 1 rather
// than the strongest: a few corners far stronger than the tread's own (a correction marker at
// the arc's edge, a cable or a glint in front of the tread) would set a floor that leaves the
// wheel a handful of features. `img` and `mask` are CV_8U of one size; `area` inside them.
std::vector<cv::Point2f> GoodFeatures(const cv::Mat& img, const cv::Mat& mask, const cv::Rect& area,
                                      int max_count, double quality, double min_dist);

}  // namespace optikin::measure
