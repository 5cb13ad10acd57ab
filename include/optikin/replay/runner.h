// Running the estimators over a log, frame by frame (docs/replay.md): the images are measured
// once per frame, gated by the joint method's prediction, and every method gets the same
// measurements. Results stream to states.csv / covariance.jsonl per method; memory stays flat.
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "optikin/estimate/joint_estimator.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/measure/measurer.h"
#include "optikin/replay/metrics.h"

namespace optikin::replay {

struct MethodOutput {
  std::string method;           // "joint" or "sequential"
  std::string states_path;      // states.csv
  std::string covariance_path;  // covariance.jsonl (empty: none)
};

struct RunOptions {
  std::vector<MethodOutput> methods;
  estimate::JointOptions joint;
  measure::MeasureOptions measure;
  std::string measurements_file;  // read these instead of measuring the images (empty: measure)
  std::string measurements_out;   // also write what was measured here (empty: no)
  // Offline smoothing (estimate/smoother.h, docs/estimation.md "Smoothing a log offline"): the
  // states to smooth back, "none", "wheels" or "all", and over how many later frames. Only the
  // joint method's estimates carry what it needs; the others are written as estimated.
  std::string smooth = "none";
  std::size_t smooth_lag = 1000;
  // Decode the next two frames' images on other threads while this one is measured and
  // estimated (same results; false: one thread).
  bool prefetch_images = true;
  // Called after every frame with (frames done, frames in the log).
  std::function<void(std::size_t, std::size_t)> progress;
  // Called for every frame that could not be measured, with its time stamp and the reason.
  std::function<void(TimestampNs, const std::string&)> skipped;
  // Set (e.g. by a SIGINT handler) to stop after the current frame; the outputs then hold every
  // frame processed so far and are closed properly.
  const std::atomic<bool>* stop = nullptr;
};

struct MethodRun {
  std::string method;
  // Per processed frame: measuring (shared by the methods) plus this method's estimate [ms].
  std::vector<double> ms_per_frame;
  std::vector<double> estimate_ms;  // the estimate alone [ms]
};

struct SkippedFrame {
  TimestampNs timestamp_ns = 0;
  std::string reason;  // e.g. "LOG/cam0/data/7.png: missing (no such image file)"
};

struct RunResult {
  std::size_t frames = 0;     // camera frames in the log
  std::size_t processed = 0;  // frames handled before the end or a stop
  int skipped = 0;            // frames that could not be read or measured (written as failed)
  std::vector<SkippedFrame> skipped_frames;  // which, and why
  int unmatched = 0;  // measurement lines (--measurements) for no camera frame
  bool interrupted = false;
  std::string smoothed = "none";  // the states smoothed (RunOptions::smooth; none when none were)
  std::size_t smooth_lag = 0;
  std::vector<MethodRun> methods;  // in RunOptions::methods order
  // Per processed frame [ms]: waiting for the image to be read and decoded (with prefetching,
  // only what the decoding thread had not finished), and measuring it (0 when the measurements
  // come from a file).
  std::vector<double> read_ms, measure_ms;
};

// Throws for a method it does not know, and for output files it cannot write; a frame that
// cannot be read or measured is counted, reported through `skipped` and written as failed.
RunResult RunLog(const io::Log& log, const io::RoverSetup& setup, const RunOptions& options);

// A metrics report's header for a run over `log` (frames, frames processed and skipped,
// whether it was interrupted, the log's duration), compared with `reference` (a path inside the
// log, for the record); its methods are to be filled in.
Report NewReport(const io::Log& log, const RunResult& run, const std::string& reference,
                 std::vector<JointInfo> joints);

}  // namespace optikin::replay
