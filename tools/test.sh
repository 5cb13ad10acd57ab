#!/usr/bin/env bash
# The README's test command: installs what optikin needs, builds everything with warnings as
# errors and runs the whole test suite.
#   tools/test.sh              Release build in build/
#   tools/test.sh --sanitize   AddressSanitizer + UndefinedBehaviorSanitizer build in build-asan/
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [ "${1:-}" = "--sanitize" ]; then
  dir="$root/build-asan"
  bash "$root/tools/build.sh" --dir "$dir" --sanitize -- -DOPTIKIN_BUILD_BENCHMARKS=OFF
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:halt_on_error=1
  # Third-party leaks only, each with why (liburdfdom's on a URDF it refuses).
  export LSAN_OPTIONS=suppressions="$root/tests/fuzz/lsan.supp":print_suppressions=0
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
else
  dir="$root/build"
  bash "$root/tools/build.sh" --dir "$dir"
fi
cd "$dir"
if [ "${1:-}" = "--sanitize" ]; then
  # End-to-end commands on rendered logs and accuracy sweeps over many frames or seeds, checked
  # for their figures in the Release run; under the sanitizers they cost over a third of the
  # suite's time, and the code they drive runs here in the other tests (docs/development.md).
  ctest --output-on-failure -j"$(nproc)" \
    -E '^(Cli\.(BenchPrintsTheStagesAsOneJsonObject|CalibrateWritesARoverFileThatRemovesTheOffsets|ReplayComparesBothMethodsWithTheReference|DemoRendersTheSampleOnceAndReplaysIt|EstimateWritesOneRowPerFrameForBothMethods|MeasureWritesOneLinePerFrameAndSkipsACorruptFrame)|CorrectionMarkers\.ReportedExactlyWhenVisible|Tags\.TrackedCornersLandOnTheTruth|Tags\.TrackedEdgesFittedFromAnInexactPredictionAndCloserThanTheDetector|ColourMarkers\.LandOnTheirCentres|WheelFlow\.FollowsTheTreadFromAnInexactSeed|WheelFlow\.IgnoresWhatDoesNotTurnWithTheWheel|Renderer\.(TagCornersLandWhereTheModelsProjectThem|ColourMarkersLandWhereTheModelsProjectThem)|JointEstimator\.(NoisyMeasurementsLandInsideTheReportedCovariance|CorrelatedTagCornersLandInsideTheReportedCovariance|AFramesPolarBiasIsMarginalisedIntoTheHeights)|Calibrate\.(NoisyDataLandInsideTheReportedUncertainty|ADriveThatNeverSteersLeavesTheSteeringOffsetsHeld)|Trajectory\.(CalibrationPresetExcitesEveryJoint|OuterWheelsRollFurtherInATurn))$'
else
  ctest --output-on-failure -j"$(nproc)"
fi
