// Fixed-lag smoothing of the joint method's estimates for logs replayed offline
// (docs/estimation.md, "Smoothing a log offline").
//
// The per-frame problem is a lag-one smoother: it solves this frame's state x together with the
// previous frame's x_prev, and so gives the covariance of the pair given every frame up to this
// one (StateEstimate::previous_*). That is all a Rauch-Tung-Striebel backward pass needs: with
// (xs, Ps) the smoothed state of frame k,
//   C          = Cov(x_prev, x) Cov(x)^-1
//   xs_prev    = x_prev + C (xs - x)
//   Ps_prev    = Cov(x_prev | x) + C Ps C^T,   Cov(x_prev | x) = Cov(x_prev) - C Cov(x, x_prev)
// and back frame by frame. What it is for: a wheel's angle is unknown (sd of pi) until its first
// correction marker is seen, and a marker that corrects a drifted angle corrects only the frames
// from its own on. Offline, the frames before know what the frames after saw: the flow carries
// the marker's angle back to the first frame, with the flow's variance accumulated on the way.
//
// Causal use (a rover running live) has no future to wait for: the pipeline does not smooth.
#pragma once

#include <cstddef>
#include <deque>
#include <string>
#include <vector>

#include "optikin/core/types.h"
#include "optikin/estimate/estimate.h"

namespace optikin::estimate {

// One frame as it goes to the output: its estimate (none when `has_estimate` is false, then
// `status` and `message` say why, as io::StatesWriter::Append takes them).
struct SmootherFrame {
  TimestampNs timestamp_ns = 0;
  bool has_estimate = false;
  StateEstimate estimate;
  std::string status, message;
};

// The backward pass over `frames` (in time order) for the states `states` (indices into the
// state vector): each frame's estimate of those states and of their covariance is replaced by
// the smoothed one, the covariance between them and the other states set to zero (the others
// keep their own estimate). A chain is cut where a frame is not tied to the one before it (a
// start, a failure, a covariance not formed, another frame's previous state): its frames before
// then keep what later frames of their own chain say. The last frame's estimate is unchanged.
void SmoothBackward(const std::vector<int>& states, std::vector<SmootherFrame>* frames);

// The states a smoother acts on, from the rover's state kinds: "none", "wheels" or "all".
// `is_wheel[s]` says whether state s is a wheel's angle.
std::vector<int> StatesToSmooth(const std::string& which, const std::vector<bool>& is_wheel);

// Buffers frames and hands them out smoothed once `lag` later frames have been seen (and at
// Flush, all of them): a frame's estimate then uses at least `lag` frames after it, or every
// frame up to the end. Memory stays within 2 lag frames whatever the log's length.
class FixedLagSmoother {
 public:
  FixedLagSmoother(std::vector<int> states, std::size_t lag);
  // Takes the next frame; returns the frames now final, oldest first.
  std::vector<SmootherFrame> Push(SmootherFrame frame);
  // Returns every frame still held, smoothed over what there is.
  std::vector<SmootherFrame> Flush();
  std::size_t held() const { return buffer_.size(); }

 private:
  std::vector<SmootherFrame> Release(std::size_t count);
  std::vector<int> states_;
  std::size_t lag_;
  std::deque<SmootherFrame> buffer_;  // filtered, as the estimator gave them
};

}  // namespace optikin::estimate
