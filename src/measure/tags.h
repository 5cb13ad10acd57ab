// AprilTags as bearings with covariance: full-frame libapriltag detection (start-up, recovery)
// and tracked tags, each in a small rectified view around its predicted place (views.h), its
// edges fitted there (tag_edges.h) or, when that fails, libapriltag run in the view. Each
// tag's four corners come with their joint covariance (TagCornerCovariance).
#pragma once

#include <apriltag/apriltag.h>

#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "common.h"
#include "optikin/kinematics/tag_family.h"
#include "optikin/measure/measurement.h"
#include "optikin/measure/options.h"
#include "views.h"

namespace optikin::measure {

class TagMeasurer {
 public:
  // Throws UnsupportedError for a tag of a family libapriltag does not have (the rover model
  // refuses those first). `rover`, `cam` and `lin` must outlive it.
  TagMeasurer(const kinematics::RoverModel& rover, const camera::Camera& cam,
              const TagOptions& options, const Linearizer& lin);
  ~TagMeasurer();
  TagMeasurer(const TagMeasurer&) = delete;
  TagMeasurer& operator=(const TagMeasurer&) = delete;

  // Every tag of the rover found in the whole image (`rgb`, 8-bit RGB); sets full_frame_tags.
  // `start`: nothing is known yet, so tags missed at the detector's decimation are looked for
  // again at full resolution and upsampled (TagOptions::start_upsample).
  void DetectFullFrame(const cv::Mat& rgb, FrameMeasurements* fm, bool start = false);
  // Every tag at its place predicted by the link poses (mount frame), in its rectified view.
  void Track(const cv::Mat& rgb, const std::vector<kinematics::Rigid3d>& poses,
             FrameMeasurements* fm);

 private:
  struct TagInfo {
    int link = -1;
    int id = -1;
    double size = 0;
    kinematics::Rigid3d link_from_tag;
    const kinematics::TagFamilyLayout* layout = nullptr;
    apriltag_family_t* family = nullptr;  // owned by families_
  };
  // Corner noise in view pixels from the detection's contrast and size.
  static double CornerSigma(double contrast, double edge_px, double floor_px);
  void AddCorner(const TagInfo& t, int k, const Vec3d& bearing, const Mat2d& cov,
                 std::vector<Measurement>* out) const;
  // One tracked tag, its corners in the view `v` (`up` times the fisheye's resolution): checked
  // against the prediction (camera frame), noise from contrast and size, through the view to
  // bearings. False when a corner is beyond the gate.
  bool Emit(const TagInfo& t, const VirtualView& v, double up, const std::array<Vec3d, 4>& pred,
            const std::array<Vec2d, 4>& q, double contrast, double floor_px, double ends_corr,
            double common_sigma, FrameMeasurements* fm) const;

  const kinematics::RoverModel& rover_;
  const camera::Camera& cam_;
  const TagOptions opt_;
  const Linearizer& lin_;
  std::vector<TagInfo> tags_;
  std::map<int, std::size_t> tag_by_id_;
  std::map<std::string, apriltag_family_t*> families_;  // by name, the rover's families
  apriltag_detector_t* detector_ = nullptr;             // full frame
  apriltag_detector_t* local_ = nullptr;                // rectified views
  cv::Mat grey_lin_, grey_up_;                          // full-frame detection's buffers
};

}  // namespace optikin::measure
