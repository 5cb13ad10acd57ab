// The measurer's connected components (src/measure/components.h) against OpenCV's
// connectedComponentsWithStats, which they replace: the same components with the same areas,
// boxes and centroids, on random masks of every density and on the shapes that join late
// (a U, a diagonal chain).
#include "measure/components.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <random>
#include <tuple>
#include <vector>

namespace optikin::measure {
namespace {

// Each component as (area, left, top, width, height, cx, cy), sorted: a comparison that does
// not depend on how the two number them.
using Row = std::tuple<int, int, int, int, int, double, double>;

std::vector<Row> Ours(const cv::Mat& mask, std::vector<int>* labels) {
  std::vector<Component> c;
  const int n = LabelComponents(mask.data, mask.cols, mask.rows, mask.step, labels, &c);
  EXPECT_EQ(n, int(c.size()));
  std::vector<Row> out;
  for (const Component& k : c)
    out.emplace_back(k.area, k.left, k.top, k.width, k.height, k.cx, k.cy);
  return out;
}

std::vector<Row> OpenCvs(const cv::Mat& mask, cv::Mat* labels) {
  cv::Mat stats, cents;
  const int n = cv::connectedComponentsWithStats(mask, *labels, stats, cents, 8, CV_32S);
  std::vector<Row> out;
  for (int k = 1; k < n; ++k)
    out.emplace_back(stats.at<int>(k, cv::CC_STAT_AREA), stats.at<int>(k, cv::CC_STAT_LEFT),
                     stats.at<int>(k, cv::CC_STAT_TOP), stats.at<int>(k, cv::CC_STAT_WIDTH),
                     stats.at<int>(k, cv::CC_STAT_HEIGHT), cents.at<double>(k, 0),
                     cents.at<double>(k, 1));
  return out;
}

void ExpectSame(const cv::Mat& mask) {
  std::vector<int> ours_labels;
  cv::Mat cv_labels;
  std::vector<Row> a = Ours(mask, &ours_labels), b = OpenCvs(mask, &cv_labels);
  // Labels: a pixel's component is the same, numbered in raster order of first pixels (ours).
  ASSERT_EQ(ours_labels.size(), std::size_t(mask.rows) * std::size_t(mask.cols));
  std::vector<int> cv_to_ours(b.size() + 1, -1);
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      const int o = ours_labels[std::size_t(y * mask.cols + x)], c = cv_labels.at<int>(y, x);
      ASSERT_EQ(o == 0, c == 0) << "(" << x << ", " << y << ")";
      if (c == 0) continue;
      if (cv_to_ours[std::size_t(c)] < 0) cv_to_ours[std::size_t(c)] = o;
      ASSERT_EQ(cv_to_ours[std::size_t(c)], o) << "one OpenCV component split";
    }
  // First pixels in raster order come in label order.
  int next = 1;
  for (int o : ours_labels)
    if (o == next)
      ++next;
    else
      ASSERT_LT(o, next) << "a label before its predecessors";
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
}

TEST(Components, TheSameAsOpenCvsOnRandomMasks) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    const int w = 1 + int(rng() % 60), h = 1 + int(rng() % 60);
    const double density = (trial % 10) / 10.0 + 0.05;
    cv::Mat mask(h, w, CV_8U);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        mask.at<std::uint8_t>(y, x) =
            std::uniform_real_distribution<>(0, 1)(rng) < density ? 255 : 0;
    ExpectSame(mask);
  }
}

TEST(Components, ShapesThatJoinLateAndAWindowIntoALargerImage) {
  cv::Mat u(20, 20, CV_8U, cv::Scalar(0));
  cv::rectangle(u, {2, 2}, {4, 17}, 255, -1);  // a U: two arms joined at the bottom
  cv::rectangle(u, {12, 2}, {14, 17}, 255, -1);
  cv::rectangle(u, {2, 15}, {14, 17}, 255, -1);
  for (int k = 0; k < 4; ++k) u.at<std::uint8_t>(2 + k, 19 - k) = 255;  // a diagonal chain
  ExpectSame(u);
  std::vector<int> labels;
  std::vector<Component> c;
  EXPECT_EQ(LabelComponents(u.data, u.cols, u.rows, u.step, &labels, &c), 2);
  // A window into a larger image: rows `stride` apart.
  cv::Mat big(40, 50, CV_8U, cv::Scalar(0));
  u.copyTo(big(cv::Rect(7, 5, 20, 20)));
  big.at<std::uint8_t>(5, 6) = 255;  // just outside the window
  const cv::Mat window = big(cv::Rect(7, 5, 20, 20));
  ExpectSame(window);
  std::vector<Component> cw;
  EXPECT_EQ(LabelComponents(window.data, window.cols, window.rows, window.step, &labels, &cw), 2);
  EXPECT_EQ(cw[0].area, c[0].area);
  EXPECT_EQ(LabelComponents(u.data, 0, 0, 0, &labels, &c), 0);
  EXPECT_TRUE(labels.empty() && c.empty());
}

}  // namespace
}  // namespace optikin::measure
