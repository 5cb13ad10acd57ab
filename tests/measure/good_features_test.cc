// The wheel flow's corner selector (src/measure/good_features.h) against the rule it follows,
// cv::goodFeaturesToTrack with blockSize 5: on random textures, with and without a mask and an
// area inside the image, the same strongest corner and at least 85% of the same corners when
// the quality floor plays no part (its integer scores order near-ties differently from OpenCV's
// float ones, and the spacing rule then keeps another of two neighbours: 70-78 of 80 shared,
// measured); and its own floor, relative to a strong corner of the tread rather than the
// strongest, keeps a wheel's features when one glint outshines the tread.
#include "measure/good_features.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <random>

namespace optikin::measure {
namespace {

cv::Mat Texture(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, 255);
  cv::Mat im(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) im.at<std::uint8_t>(y, x) = std::uint8_t(u(rng));
  cv::GaussianBlur(im, im, cv::Size(0, 0), 1.5);
  return im;
}

// OpenCV's corners on img(area) under mask(area), in the image's coordinates.
std::vector<cv::Point2f> OpenCv(const cv::Mat& img, const cv::Mat& mask, const cv::Rect& area,
                                int max_count, double quality, double min_dist) {
  std::vector<cv::Point2f> out;
  cv::goodFeaturesToTrack(img(area), out, max_count, quality, min_dist, mask(area), 5, false);
  for (cv::Point2f& p : out) p += cv::Point2f(float(area.x), float(area.y));
  return out;
}

TEST(GoodFeatures, MostlyTheCornersOpenCvPicksWhenTheFloorPlaysNoPart) {
  int compared = 0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const cv::Mat img = Texture(70, 180, seed);
    cv::Mat mask(img.size(), CV_8U, cv::Scalar(255));
    if (seed % 2 == 0) cv::circle(mask, cv::Point(35, 90), 30, cv::Scalar(0), -1);
    const cv::Rect area = seed % 3 == 0 ? cv::Rect(0, 0, 70, 180) : cv::Rect(6, 11, 55, 150);
    const double quality = 1e-6;  // both floors far below every corner
    const auto ours = GoodFeatures(img, mask, area, 80, quality, 3);
    const auto theirs = OpenCv(img, mask, area, 80, quality, 3);
    ASSERT_EQ(ours.size(), theirs.size()) << "seed " << seed;
    int same_place = 0, in_both = 0;
    for (std::size_t i = 0; i < ours.size(); ++i) {
      same_place += ours[i] == theirs[i];
      in_both += std::find(theirs.begin(), theirs.end(), ours[i]) != theirs.end();
    }
    std::printf("seed %u: %zu corners, %d in the same place, %d in both\n", seed, ours.size(),
                same_place, in_both);
    EXPECT_EQ(ours.front(), theirs.front()) << "seed " << seed;
    EXPECT_GE(in_both, int(0.85 * double(ours.size()))) << "seed " << seed;
    compared += int(ours.size());
  }
  EXPECT_GT(compared, 300);
}

TEST(GoodFeatures, AGlintDoesNotRaiseTheFloorOverTheTread) {
  cv::Mat img = Texture(70, 180, 9);
  img *= 0.1;                                                       // a faint tread
  cv::rectangle(img, cv::Rect(30, 80, 8, 8), cv::Scalar(255), -1);  // and one bright glint
  const cv::Mat mask(img.size(), CV_8U, cv::Scalar(255));
  const cv::Rect area(0, 0, 70, 180);
  const auto ours = GoodFeatures(img, mask, area, 80, 0.01, 3);
  const auto theirs = OpenCv(img, mask, area, 80, 0.01, 3);
  EXPECT_EQ(ours.size(), 80u);
  EXPECT_LT(theirs.size(), 40u);  // OpenCV's floor, a hundredth of the glint's corners
}

TEST(GoodFeatures, NothingFromAnEmptyAreaOrMask) {
  const cv::Mat img = Texture(40, 40, 3);
  const cv::Mat none(img.size(), CV_8U, cv::Scalar(0));
  const cv::Mat all(img.size(), CV_8U, cv::Scalar(255));
  EXPECT_TRUE(GoodFeatures(img, none, cv::Rect(0, 0, 40, 40), 80, 0.01, 3).empty());
  EXPECT_TRUE(GoodFeatures(img, all, cv::Rect(5, 5, 0, 10), 80, 0.01, 3).empty());
}

}  // namespace
}  // namespace optikin::measure
