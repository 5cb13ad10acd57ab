// Wheel flow: each wheel's tread tracked from the previous frame's unrolled grid to this one's
// (tread.h) by Lucas-Kanade along the rows, seeded by the predicted rotation (or by a
// correlation search while the wheel's speed is not known), checked forwards and backwards;
// each track a pair of bearings with the covariance of its window's structure.
#pragma once

#include <vector>

#include "optikin/measure/measurement.h"
#include "optikin/measure/options.h"
#include "tread.h"

namespace optikin::measure {

class WheelFlow {
 public:
  // `rover`, `cam` and `treads` must outlive it.
  WheelFlow(const kinematics::RoverModel& rover, const camera::Camera& cam,
            const WheelFlowOptions& options, const Treads& treads)
      : rover_(rover), cam_(cam), opt_(options), treads_(treads) {}

  // What the flow needs of a freshly unrolled tread beside the grid: its pyramid and its seen
  // cells eroded by the window. Built once, used against the previous and the next frame.
  void Prepare(Unrolled* u) const;

  // Tracks from the kept treads (Keep) at `prev_state` to `unrolled` (one per wheel, each
  // prepared) at these link poses and the predicted `state`. Nothing when there is no kept
  // frame of the same rover.
  void Track(const std::vector<Unrolled>& unrolled, const std::vector<kinematics::Rigid3d>& poses,
             const double* state, const std::vector<double>& prev_state, FrameMeasurements* fm);
  // This frame's treads, for the next frame's Track.
  void Keep(std::vector<Unrolled> unrolled) { prev_ = std::move(unrolled); }
  // No wheel tracked in this frame (the angles no longer trusted; the kept treads stay).
  void ForgetTracks() { last_tracks_.clear(); }
  // Forget the kept treads too: the next frame has no flow.
  void Forget() {
    prev_.clear();
    last_tracks_.clear();
  }

  // Per wheel: its flow tracked it in the last frame (enough tracks that its predicted angle is
  // trusted). Empty when no frame was tracked.
  std::vector<bool> AngleTracked() const;

 private:
  const kinematics::RoverModel& rover_;
  const camera::Camera& cam_;
  const WheelFlowOptions opt_;
  const Treads& treads_;
  std::vector<Unrolled> prev_;  // per wheel, from the previous frame
  // Per wheel: tracks found in the previous frame. With fewer than kFewTracks the predicted
  // rotation is not trusted (start-up: the wheel speed is not known yet; or the estimate has
  // drifted off a wheel it barely saw) and the seed comes from a search.
  std::vector<int> last_tracks_;
};

}  // namespace optikin::measure
