// The measurer's square erosion and dilation (src/measure/morphology.h) against cv::erode and
// cv::dilate, which they replace: the same pixels on random masks and grey images of many
// shapes (down to one pixel, and narrower than the square), for every square the measurer uses
// and beyond, in place and into a window of a larger image.
#include "measure/morphology.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

namespace optikin::measure {
namespace {

cv::Mat Ours(MorphOp op, const cv::Mat& src, int half) {
  cv::Mat out(src.size(), CV_8U, cv::Scalar(7));
  MorphSquare(op, src.data, src.step, src.cols, src.rows, half, out.data, out.step);
  return out;
}

cv::Mat OpenCvs(MorphOp op, const cv::Mat& src, int half) {
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * half + 1, 2 * half + 1));
  cv::Mat out;
  if (op == MorphOp::kErode)
    cv::erode(src, out, k);
  else
    cv::dilate(src, out, k);
  return out;
}

bool Same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && cv::countNonZero(a != b) == 0;
}

TEST(Morphology, MatchesOpenCvOnRandomMasksAndImages) {
  std::mt19937 rng(20261214);
  int cases = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int w = 1 + int(rng() % 70), h = 1 + int(rng() % 70), half = int(rng() % 7);
    cv::Mat src(h, w, CV_8U);
    const bool binary = trial % 2 == 0;
    const double density = double(rng() % 101) / 100.0;
    std::uniform_real_distribution<double> u(0, 1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        src.at<std::uint8_t>(y, x) =
            binary ? (u(rng) < density ? 255 : 0) : std::uint8_t(rng() % 256);
    for (MorphOp op : {MorphOp::kErode, MorphOp::kDilate}) {
      ASSERT_TRUE(Same(Ours(op, src, half), OpenCvs(op, src, half)))
          << (op == MorphOp::kErode ? "erode" : "dilate") << " " << w << "x" << h << " half "
          << half << (binary ? " binary" : " grey");
      ++cases;
    }
  }
  EXPECT_EQ(cases, 800);
}

TEST(Morphology, IsOpenCvsDefaultElementIterated) {
  // The colour markers' calls: the default 3 x 3 element, 1, 2 and 4 iterations.
  std::mt19937 rng(7);
  cv::Mat src(27, 27, CV_8U, cv::Scalar(0));
  cv::circle(src, cv::Point(13, 12), 6, cv::Scalar(255), -1);
  for (int i = 0; i < 40; ++i) src.at<std::uint8_t>(int(rng() % 27), int(rng() % 27)) ^= 255;
  for (int it : {1, 2, 4}) {
    cv::Mat e, d;
    cv::erode(src, e, cv::Mat(), cv::Point(-1, -1), it);
    cv::dilate(src, d, cv::Mat(), cv::Point(-1, -1), it);
    EXPECT_TRUE(Same(Ours(MorphOp::kErode, src, it), e)) << it;
    EXPECT_TRUE(Same(Ours(MorphOp::kDilate, src, it), d)) << it;
  }
}

TEST(Morphology, WorksInPlaceAndOnAWindow) {
  std::mt19937 rng(11);
  cv::Mat big(60, 80, CV_8U);
  for (int y = 0; y < big.rows; ++y)
    for (int x = 0; x < big.cols; ++x) big.at<std::uint8_t>(y, x) = rng() % 3 ? 255 : 0;
  const cv::Rect r(13, 9, 41, 37);
  const cv::Mat window = big(r);
  const cv::Mat want = OpenCvs(MorphOp::kErode, window.clone(), 5);
  // From the window (rows a full image's stride apart) into a packed image.
  EXPECT_TRUE(Same(Ours(MorphOp::kErode, window, 5), want));
  // In place, in the window: the pixels around it untouched.
  const cv::Mat before = big.clone();
  cv::Mat win = big(r);
  MorphSquare(MorphOp::kErode, win.data, win.step, win.cols, win.rows, 5, win.data, win.step);
  EXPECT_TRUE(Same(win, want));
  cv::Mat outside = big != before;
  outside(r).setTo(0);
  EXPECT_EQ(cv::countNonZero(outside), 0);
  // A half of 0 copies; no pixels is nothing to do.
  EXPECT_TRUE(Same(Ours(MorphOp::kDilate, window, 0), window));
  MorphSquare(MorphOp::kDilate, nullptr, 0, 0, 0, 3, nullptr, 0);
}

}  // namespace
}  // namespace optikin::measure
