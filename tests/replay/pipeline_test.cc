// replay::Pipeline on a small rendered log: a second measuring thread changes nothing, a user's
// own FrameSource (a camera driver) gets the same results as the log's, a bad frame is skipped
// and the next one recovers, and a stop request ends the stream.
#include "optikin/replay/pipeline.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>

#include "optikin/core/error.h"
#include "optikin/io/camera_io.h"
#include "optikin/io/log.h"
#include "optikin/io/rover_io.h"
#include "optikin/sim/synth.h"

namespace optikin::replay {
namespace {

namespace fs = std::filesystem;

class PipelineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = (fs::temp_directory_path() / ("optikin_pipeline_" + std::to_string(getpid()))).string();
    fs::remove_all(dir_);
    sim::SynthOptions o;
    o.preset = "short";
    o.fps = 5;
    o.duration_s = 1.4;
    o.width = 640;  // a quarter of the pixels: the same code paths, a quarter of the time
    o.height = 512;
    sim::Synthesize(std::string(OPTIKIN_SOURCE_DIR) + "/calib/rover.yaml", o, dir_);
    log_ = new io::Log(io::ReadLog(dir_));
    setup_ = new io::RoverSetup(io::ReadRoverSetup(log_->rover_file));
    setup_->camera = io::ReadCamera(log_->camera_file);  // the log's (scaled) camera
  }
  static void TearDownTestSuite() {
    delete log_;
    delete setup_;
    fs::remove_all(dir_);
  }

  static std::vector<FrameResult> RunAll(FrameSource& source, const PipelineOptions& o) {
    Pipeline pipeline(*setup_, o);
    std::vector<FrameResult> out;
    RunStream(source, pipeline, [&](FrameResult& r) { out.push_back(std::move(r)); });
    return out;
  }

  static std::string dir_;
  static io::Log* log_;
  static io::RoverSetup* setup_;
};
std::string PipelineTest::dir_;
io::Log* PipelineTest::log_ = nullptr;
io::RoverSetup* PipelineTest::setup_ = nullptr;

// A camera driver's frames, handed over one by one from memory.
class MemorySource : public FrameSource {
 public:
  explicit MemorySource(std::vector<Frame> frames) : frames_(std::move(frames)) {}
  bool Next(Frame* frame) override {
    if (next_ >= frames_.size()) return false;
    *frame = frames_[next_++];
    return true;
  }

 private:
  std::vector<Frame> frames_;
  std::size_t next_ = 0;
};

std::vector<Frame> Decoded(const io::Log& log) {
  std::vector<Frame> frames(log.frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    frames[i].timestamp_ns = log.frames[i].timestamp_ns;
    DecodeFrame(log, i, &frames[i]);
  }
  return frames;
}

void ExpectSameEstimates(const std::vector<FrameResult>& a, const std::vector<FrameResult>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].timestamp_ns, b[i].timestamp_ns);
    ASSERT_EQ(a[i].estimates.size(), b[i].estimates.size()) << i;
    for (std::size_t k = 0; k < a[i].estimates.size(); ++k) {
      const auto &x = a[i].estimates[k], &y = b[i].estimates[k];
      ASSERT_EQ(x.status.estimated, y.status.estimated) << i;
      // Bit for bit: the same measurements reach the same solver in the same order.
      EXPECT_TRUE(x.state == y.state) << "frame " << i << " method " << k;
      EXPECT_TRUE(x.covariance == y.covariance) << "frame " << i << " method " << k;
    }
  }
}

TEST_F(PipelineTest, ASecondMeasuringThreadGivesIdenticalResults) {
  PipelineOptions one, two;
  one.methods = two.methods = {"joint", "sequential"};
  two.measure.threads = 2;
  LogFrameSource s1(*log_, 0), s2(*log_, 2);
  const std::vector<FrameResult> a = RunAll(s1, one), b = RunAll(s2, two);
  ASSERT_EQ(a.size(), log_->frames.size());
  ExpectSameEstimates(a, b);
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].measurements.measurements.size(), b[i].measurements.measurements.size());
    for (std::size_t m = 0; m < a[i].measurements.measurements.size(); ++m) {
      EXPECT_EQ(a[i].measurements.measurements[m].id, b[i].measurements.measurements[m].id);
      EXPECT_TRUE(a[i].measurements.measurements[m].obs.bearing ==
                  b[i].measurements.measurements[m].obs.bearing);
    }
    EXPECT_TRUE(a[i].skipped.empty()) << a[i].skipped;
    EXPECT_TRUE(a[i].estimates[0].status.estimated) << i;
  }
  // Every stage was timed: tags tracked (after the start-up frame), the solve, the total.
  const StageTimes& t = a.back().times;
  EXPECT_GT(t.decode_ms, 0);
  EXPECT_GT(t.measure.tags_ms, 0);
  EXPECT_GT(t.measure.flow_ms, 0);
  EXPECT_GT(t.solve_ms, 0);
  EXPECT_GE(t.total_ms, t.estimate_ms);
  ASSERT_EQ(t.method_ms.size(), 2u);
}

TEST_F(PipelineTest, ACameraDriverFeedsItThroughFrameSource) {
  MemorySource driver(Decoded(*log_));
  LogFrameSource files(*log_);
  ExpectSameEstimates(RunAll(driver, {}), RunAll(files, {}));
  EXPECT_EQ(files.Size(), log_->frames.size());
  EXPECT_EQ(driver.Size(), 0u) << "a live source does not know its length";
}

TEST_F(PipelineTest, ABadFrameIsSkippedAndTheNextOneRecovers) {
  std::vector<Frame> frames = Decoded(*log_);
  frames[2].image = Image();
  frames[2].error = "frame 2: the driver lost it";
  frames[4].image.width /= 2;  // the wrong size
  MemorySource driver(frames);
  const std::vector<FrameResult> r = RunAll(driver, {});
  ASSERT_EQ(r.size(), frames.size());
  EXPECT_EQ(r[2].skipped, "frame 2: the driver lost it");
  EXPECT_TRUE(r[2].estimates.empty());
  EXPECT_NE(r[4].skipped.find("frame " + std::to_string(frames[4].timestamp_ns) +
                              " ns: image: expected the camera's"),
            std::string::npos)
      << r[4].skipped;
  for (const std::size_t i : {3u, 5u, 6u}) {
    ASSERT_EQ(r[i].estimates.size(), 1u) << i;
    EXPECT_TRUE(r[i].estimates[0].status.estimated) << i;
  }
  // Frame 2 was lost before it was measured: frame 3's wheel flow is tracked from frame 1 (the
  // joint method takes it where the tracks survive the longer gap: at 15 frames/s, most do).
  // Frame 4 failed while being measured: frame 5 has no flow, it starts afresh.
  EXPECT_EQ(r[3].measurements.prev_timestamp_ns, frames[1].timestamp_ns);
  auto flow_tracks = [](const FrameResult& f) {
    int n = 0;
    for (const auto& m : f.measurements.measurements)
      n += m.type == measure::MeasurementType::kFlow;
    return n;
  };
  EXPECT_GT(flow_tracks(r[3]), 0);
  EXPECT_EQ(flow_tracks(r[5]), 0);
}

TEST_F(PipelineTest, AStopRequestEndsTheStream) {
  LogFrameSource source(*log_);
  Pipeline pipeline(*setup_);
  std::atomic<bool> stop{false};
  std::size_t seen = 0;
  const std::size_t n = RunStream(
      source, pipeline,
      [&](FrameResult&) {
        if (++seen == 2) stop = true;
      },
      &stop);
  EXPECT_EQ(n, 2u);
  EXPECT_THROW(Pipeline(*setup_, PipelineOptions{{"kalman"}, {}, {}}), UsageError);
}

}  // namespace
}  // namespace optikin::replay
