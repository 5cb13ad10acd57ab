// The files optikin writes and reads back (states.csv, measurements.jsonl): what a hand-edited,
// cut-short or corrupted one gets.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "expect_input_error.h"
#include "optikin/core/error.h"
#include "optikin/io/measurements_io.h"
#include "optikin/io/states_io.h"

namespace optikin::io {
namespace {

using test_util::ExpectInputError;

constexpr const char* kStatesHeader = "#timestamp [ns],a,a_sigma,b,b_sigma,status\n";

TEST(StatesIo, CellsMustBeWholeFiniteNumbers) {
  const StatesTable t = ParseStates(std::string(kStatesHeader) + "5,0.5,0.1,,,ok\n", "s.csv");
  ASSERT_EQ(t.timestamps_ns.size(), 1u);
  EXPECT_EQ(t.timestamps_ns[0], 5);
  EXPECT_DOUBLE_EQ(t.values[0][0], 0.5);
  EXPECT_TRUE(std::isnan(t.values[0][1]));  // an empty cell
  for (const char* cell : {"nan", "inf", "0.5x", "--1"})
    ExpectInputError(
        [&] { ParseStates(std::string(kStatesHeader) + "5," + cell + ",0.1,,,ok\n", "s.csv"); },
        {"s.csv", "line 2: a", "expected a finite number or an empty cell"});
  for (const char* stamp : {"12abc", "-5", "1.5e9", "99999999999999999999"})
    ExpectInputError(
        [&] { ParseStates(std::string(kStatesHeader) + stamp + ",0.5,0.1,,,ok\n", "s.csv"); },
        {"s.csv", "line 2", "integer nanoseconds"});
  ExpectInputError([&] { ParseStates("5,0.5\n", "s.csv"); }, {"line 1", "header"});
}

std::string Line(const std::string& measurement) {
  return R"({"timestamp_ns":7,"measurements":[)" + measurement + "]}";
}
const std::string kGood = R"({"type":"colour_marker","link":"front_axle","id":"A","pixel":[1,2],)"
                          R"("bearing":[0,0,1],"cov_tangent":[1e-6,0,0,1e-6]})";

TEST(MeasurementsIo, ALineMustHoldFiniteUnitBearingsAndPositiveCovariances) {
  const measure::FrameMeasurements f = ParseMeasurementsLine(Line(kGood), "m.jsonl", 3);
  EXPECT_EQ(f.timestamp_ns, 7);
  ASSERT_EQ(f.measurements.size(), 1u);
  auto with = [](const std::string& from, const std::string& to) {
    std::string s = kGood;
    s.replace(s.find(from), from.size(), to);
    return Line(s);
  };
  ExpectInputError([&] { ParseMeasurementsLine(with("[0,0,1]", "[0,0,2]"), "m.jsonl", 3); },
                   {"m.jsonl", "line 3: bearing", "unit vector"});
  ExpectInputError([&] { ParseMeasurementsLine(with("[0,0,1]", "[0,0,1e999]"), "m.jsonl", 3); },
                   {"m.jsonl", "line 3"});
  ExpectInputError(
      [&] { ParseMeasurementsLine(with("[1e-6,0,0,1e-6]", "[1e-6,0,0,-1e-6]"), "m.jsonl", 3); },
      {"line 3: cov_tangent", "positive-definite"});
  ExpectInputError(
      [&] { ParseMeasurementsLine(with("[1e-6,0,0,1e-6]", "[1e-6,5e-7,0,1e-6]"), "m.jsonl", 3); },
      {"line 3: cov_tangent", "symmetric"});
  ExpectInputError([&] { ParseMeasurementsLine(with("[1,2]", "[1,\"x\"]"), "m.jsonl", 3); },
                   {"line 3: pixel", "expected a number"});
  ExpectInputError(
      [&] { ParseMeasurementsLine(R"({"timestamp_ns":7.5,"measurements":[]})", "m.jsonl", 3); },
      {"line 3: timestamp_ns", "integer nanoseconds"});
  ExpectInputError(
      [&] { ParseMeasurementsLine(R"({"timestamp_ns":7,"measurements":5})", "m.jsonl", 3); },
      {"line 3: measurements", "expected an array"});
  ExpectInputError([&] { ParseMeasurementsLine("[1,2]", "m.jsonl", 3); },
                   {"line 3", "expected a frame object"});
}

// A tag corner's cross-covariances with the other corners are written when it has them, read back
// exactly, and refused on anything but a tag corner.
TEST(MeasurementsIo, ATagCornersCrossCovarianceRoundTrips) {
  measure::FrameMeasurements f;
  f.timestamp_ns = 12;
  measure::Measurement m;
  m.type = measure::MeasurementType::kTagCorner;
  m.link_name = "front_axle";
  m.id = "3:1";
  m.obs.bearing = Vec3d(0.1, -0.2, 0.9).normalized();
  m.obs.cov_tangent << 2e-7, 1e-8, 1e-8, 3e-7;
  m.cov_tangent_next << -9e-8, 2e-9, -3e-9, -1.1e-7;
  m.cov_tangent_opposite << 4e-9, 1e-10, -2e-10, 5e-9;
  f.measurements.push_back(m);
  m.id = "3:2";
  m.cov_tangent_next.setZero();
  m.cov_tangent_opposite.setZero();
  f.measurements.push_back(m);
  const std::string line = MeasurementsToJsonLine(f);
  EXPECT_EQ(line.find("cov_tangent_next"), line.rfind("cov_tangent_next")) << "written once";
  const measure::FrameMeasurements back = ParseMeasurementsLine(line, "m.jsonl", 1);
  ASSERT_EQ(back.measurements.size(), 2u);
  EXPECT_EQ(back.measurements[0].cov_tangent_next, f.measurements[0].cov_tangent_next);
  EXPECT_EQ(back.measurements[0].cov_tangent_opposite, f.measurements[0].cov_tangent_opposite);
  EXPECT_TRUE(back.measurements[1].cov_tangent_next.isZero(0));
  EXPECT_TRUE(back.measurements[1].cov_tangent_opposite.isZero(0));
  const std::string colour =
      R"({"type":"colour_marker","link":"front_axle","id":"A","pixel":[1,2],)"
      R"("bearing":[0,0,1],"cov_tangent":[1e-6,0,0,1e-6],)"
      R"("cov_tangent_next":[1e-7,0,0,1e-7]})";
  ExpectInputError([&] { ParseMeasurementsLine(Line(colour), "m.jsonl", 4); },
                   {"m.jsonl", "line 4: cov_tangent_next", "only tag corners"});
  std::string bad = line;
  const std::size_t first = bad.find("\"cov_tangent_next\":[") + 20;
  bad.replace(first, bad.find(',', first) - first, "\"x\"");
  ExpectInputError([&] { ParseMeasurementsLine(bad, "m.jsonl", 5); },
                   {"line 5: cov_tangent_next", "expected a number"});
}

TEST(MeasurementsIo, AFileCutShortLosesItsLastLineWithAWarning) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("optikin_cut_" + std::to_string(getpid())))
          .string();
  {
    std::ofstream f(path);
    f << Line(kGood) << "\n" << Line(kGood).substr(0, 40);  // cut in the middle of a line
  }
  MeasurementsReader reader(path);
  measure::FrameMeasurements f;
  EXPECT_TRUE(reader.Next(&f));
  EXPECT_FALSE(reader.Next(&f));
  ASSERT_EQ(reader.warnings().size(), 1u);
  EXPECT_NE(reader.warnings()[0].find("line 2 has no line end"), std::string::npos);
  {
    std::ofstream f2(path);
    f2 << Line(kGood).substr(0, 40) << "\n" << Line(kGood) << "\n";  // cut inside: an error
  }
  MeasurementsReader inside(path);
  ExpectInputError([&] { inside.Next(&f); }, {"line 1"});
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace optikin::io
