// A camera's response from what its frames show, for a camera file that does not say
// (docs/camera-formats.md, "The response"). A lens blurs light, not code values: across a tag's
// black-to-white edge the light is point-symmetric about the edge for any symmetric blur, and
// only the right response makes the code values so once they are linearised. The estimator
// fits the pixels about the edges of the tags libapriltag finds through each exponent G
// (response_estimate.cc says how), takes the G that explains them best, and keeps
// optikin's default (gamma 2.2) unless the edges reject it, else linear or sRGB when they fit,
// else gamma G. The corners the image layer fits sit where the linearised step is halfway: the
// curve that makes the edges symmetric is the one that leaves them unbiased.
#pragma once

#include <memory>
#include <string>

#include "optikin/camera/camera.h"
#include "optikin/camera/response.h"
#include "optikin/core/image.h"
#include "optikin/kinematics/rover_model.h"

namespace optikin::measure {

struct ResponseEstimate {
  bool ok = false;            // enough edges to say; else `response` is the default
  camera::Response response;  // the curve to use (specified stays false: not the file's)
  double gamma = 0;           // the exponent that makes the edges symmetric
  double gamma_sigma = 0;     // its standard error (from the spread over tags and frames)
  int frames = 0, tags = 0;   // frames that showed a usable tag; tag sightings used
  int edges = 0;              // tag edges used
  int pixels = 0;             // their pixels
  std::string summary;        // one line for the user: what was found and why this curve
};

class ResponseEstimator {
 public:
  // Tags of `rover` are looked for with libapriltag in each frame (full resolution).
  ResponseEstimator(const kinematics::RoverModel& rover, const camera::Camera& camera);
  ~ResponseEstimator();
  ResponseEstimator(const ResponseEstimator&) = delete;
  ResponseEstimator& operator=(const ResponseEstimator&) = delete;

  // The edges of the tags found in one frame (8-bit RGB of the camera's size); returns how
  // many tags it used (a tag whose cells are under ~3 px is too small to show its blur).
  int Add(const Image& rgb);
  // True once the frames added hold as many edges as an estimate uses (more add nothing).
  bool Enough() const;
  // The response that fits the frames added so far.
  ResponseEstimate Estimate() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace optikin::measure
