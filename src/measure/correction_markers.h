// Correction markers: the bright patch on each wheel's tread, found on the unrolled tread
// (tread.h) as a component of the size the rover file gives, centred on its four edges. Each
// gives the wheel's absolute angle with its sigma, which stops the flow's drift.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "optikin/measure/measurement.h"
#include "optikin/measure/options.h"
#include "tread.h"

namespace optikin::measure {

class CorrectionMarkerFinder {
 public:
  // `rover`, `cam` and `treads` must outlive it.
  CorrectionMarkerFinder(const kinematics::RoverModel& rover, const camera::Camera& cam,
                         const CorrectionMarkerOptions& options, const Treads& treads)
      : rover_(rover), cam_(cam), opt_(options), treads_(treads) {}

  // The markers on this frame's unrolled treads (one per wheel of `treads`), at the link poses
  // (mount frame) and the predicted state. `angle_tracked[wi]`: the wheel's angle is trusted
  // (its flow tracked it in the last frame), so its marker is searched only where that angle
  // can put it; otherwise (or when `angle_tracked` is shorter) everywhere on the seen arc. A
  // wheel whose marker has not been found yet is searched everywhere too: its predicted angle
  // is the estimator's start, anywhere in a turn off. So is one whose marker was predicted on
  // the arc in kUnmetFramesBeforeSearchingAll frames in a row and not found there.
  void Find(const std::vector<Unrolled>& unrolled, const std::vector<kinematics::Rigid3d>& poses,
            const double* state, const std::vector<bool>& angle_tracked, FrameMeasurements* fm);
  static constexpr int kUnmetFramesBeforeSearchingAll = 8;

  // A correction marker's centre on the tread grid [cells] from its edges: the mean profile
  // along the rows over the middle 60% of the marker's columns gives the leading and trailing
  // edges, the profile along the columns over the middle 60% of its rows the two sides.
  // `comp` is the thresholded component. False (and `row`, `col` untouched) when a profile
  // leaves the grid or the seen cells, or an edge is not found.
  static bool MarkerCentre(const Unrolled& u, const cv::Rect& comp, double* row, double* col);

  // A stripe across (nearly) the whole tread, which is all of its rows (no row level beside
  // it): a rise and a fall of the rows' mean level by `opt.stripe_brightness` or more, its
  // length apart (in rows); below `opt.brightness` only one that looks like paint (a flat
  // plateau between sharp edges, the only one of its kind). `comp`: the rows between.
  // Lighting changes along the rows, slowly next to a step.
  static bool FindStripe(const Unrolled& u, double length_rows, const CorrectionMarkerOptions& opt,
                         cv::Rect* comp);

 private:
  // A patch narrower than the tread: thresholded against the tread's level per row, the
  // component of the expected area [cells]; its box, centroid and area.
  bool FindPatch(const Unrolled& u, double expected, double dphi, cv::Rect* comp, double* row,
                 double* col, double* area) const;
  // One pair of those edges: along the rows (the leading and trailing edges; `centre` a row) or
  // along the columns (the sides; a column). False when either edge is not found or is a step
  // of less than `min_ratio`, inside over outside. `span`: the two edges' distance apart.
  static bool MarkerEdges(const Unrolled& u, const cv::Rect& comp, bool along_rows,
                          double min_ratio, double* centre, double* span = nullptr);
  bool MarkerCanBeSeen(const Unrolled& u, std::size_t wi, const double* state,
                       const std::vector<bool>& angle_tracked) const;

  const kinematics::RoverModel& rover_;
  const camera::Camera& cam_;
  const CorrectionMarkerOptions opt_;
  const Treads& treads_;
  std::vector<bool> found_;  // per wheel: its marker was found at least once
  std::vector<int> unmet_;   // per wheel: frames in a row predicted on the arc, not found
};

}  // namespace optikin::measure
