#include "grid_map.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

namespace optikin::measure {

cv::Rect ReadRegion(double x0, double x1, double y0, double y1, int pad, int width, int height) {
  return cv::Rect(cv::Point(int(std::floor(std::max(x0, -1.0))) - 1 - pad,
                            int(std::floor(std::max(y0, -1.0))) - 1 - pad),
                  cv::Point(int(std::ceil(x1)) + 2 + pad, int(std::ceil(y1)) + 2 + pad)) &
         cv::Rect(0, 0, width, height);
}

cv::Mat Resample(const cv::Mat& rgb, const GridMap& map, const std::uint8_t* lut) {
  cv::Mat out(map.mx.size(), CV_8U, cv::Scalar(0));
  if (map.roi.area() <= 0) return out;
  cv::Mat grey;
  cv::cvtColor(rgb(map.roi), grey, cv::COLOR_RGB2GRAY);
  if (lut) cv::LUT(grey, cv::Mat(1, 256, CV_8U, const_cast<std::uint8_t*>(lut)), grey);
  cv::remap(grey, out, map.mx, map.my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

}  // namespace optikin::measure
