// Colour markers as bearings with covariance: discs of a known colour, found near their
// predicted outline by their linear chromaticity, centred sub-pixel by each pixel's marker
// fraction; a marker in half shadow, partly hidden by the rover (occlusion.h) or of the wrong
// size is dropped rather than reported off its centre.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "common.h"
#include "optikin/measure/measurement.h"
#include "optikin/measure/options.h"

namespace optikin::measure {

class ColourMarkerMeasurer {
 public:
  // `rover`, `cam` and `lin` must outlive it.
  ColourMarkerMeasurer(const kinematics::RoverModel& rover, const camera::Camera& cam,
                       const ColourMarkerOptions& options, const Linearizer& lin)
      : rover_(rover), cam_(cam), opt_(options), lin_(lin) {}

  // Every colour marker of the rover at its place predicted by the link poses (mount frame), in
  // `rgb` (8-bit RGB).
  void Measure(const cv::Mat& rgb, const std::vector<kinematics::Rigid3d>& poses,
               FrameMeasurements* fm) const;

 private:
  const kinematics::RoverModel& rover_;
  const camera::Camera& cam_;
  const ColourMarkerOptions opt_;
  const Linearizer& lin_;
};

}  // namespace optikin::measure
