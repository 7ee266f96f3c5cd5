// Polhemus-style tables (FORMATS.md, "Generic tables"): a station column,
// azimuth/elevation/roll with R = Rz(az)·Ry(el)·Rx(roll), or scalar-first
// quaternions; inches by default for the Euler layout, cm on request.

#include <gtest/gtest.h>

#include "io_test_util.h"
#include "pivotal/io/open_source.h"
#include "pivotal/io/table_reader.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::readAll;
using test::TempDir;
using test::writeFile;

// Two stations; station 2 is missing from the third frame.
const std::string kTwoStations =
    "# station x y z azimuth elevation roll (inches, degrees)\n"
    "1  1.000  2.000 -3.000  90.00   0.00   0.00\n"
    "2  0.500  0.000 10.000   0.00  90.00   0.00\n"
    "1  1.000  2.000 -3.000  90.00  30.00   0.00\n"
    "2  0.500  0.000 10.000  90.00   0.00  90.00\n"
    "1  4.000  0.000  0.000   0.00   0.00   0.00\n"
    "1 -1.000  0.000  0.000   0.00   0.00 -90.00\n"
    "2  0.000  0.000  1.000   0.00   0.00   0.00\n";

std::unique_ptr<FrameSource> open(const std::string& path, const std::string& columns, const std::string& units = {}) {
  SourceSpec spec;
  spec.path = path;
  spec.columns = columns;
  if (!units.empty()) spec.units = parseLengthUnit(units, path);
  return openSource(spec);
}

Eigen::Vector3d apply(const Frame& f, std::size_t tool, const Eigen::Vector3d& v) {
  return f.tools.at(tool).tracker_from_tool.linear() * v;
}

void expectNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = 1e-12) {
  EXPECT_LT((a - b).norm(), tol) << a.transpose() << " vs " << b.transpose();
}

TEST(Polhemus, TwoStationsInInchesWithPosesComputedByHand) {
  TempDir dir;
  writeFile(dir.file("fastrak.txt"), kTwoStations);
  auto source = open(dir.file("fastrak.txt"), "station,x,y,z,azimuth,elevation,roll");
  ASSERT_EQ(source->tools(), (std::vector<std::string>{"Station1ToTracker", "Station2ToTracker"}));
  EXPECT_NE(source->describe().find("positions [in]"), std::string::npos) << source->describe();
  const auto frames = readAll(*source);
  ASSERT_EQ(frames.size(), 4u);
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(), z = Eigen::Vector3d::UnitZ();
  // Frame 0, station 1: azimuth 90° turns the sensor x axis onto tracker y.
  expectNear(frames[0].tools[0].tracker_from_tool.translation(), {25.4, 50.8, -76.2});
  expectNear(apply(frames[0], 0, x), y);
  expectNear(apply(frames[0], 0, y), -x);
  expectNear(apply(frames[0], 0, z), z);
  // Station 2: elevation 90° (Ry) takes x to -z.
  expectNear(frames[0].tools[1].tracker_from_tool.translation(), {12.7, 0.0, 254.0});
  expectNear(apply(frames[0], 1, x), -z);
  // Frame 1, station 1: Rz(90)·Ry(30)·x = Rz(90)·(cos30, 0, -sin30) = (0, cos30, -sin30).
  expectNear(apply(frames[1], 0, x), {0.0, std::sqrt(3.0) / 2.0, -0.5});
  // Station 2: Rz(90)·Rx(90): y -> z -> z, and z -> -y -> x (the reversed
  // product Rx(90)·Rz(90) would send z to -y).
  expectNear(apply(frames[1], 1, y), z);
  expectNear(apply(frames[1], 1, z), x);
  // Frame 2: station 2 is missing, not an error and not dropped.
  EXPECT_EQ(frames[2].tools[0].status, PoseStatus::kOk);
  EXPECT_EQ(frames[2].tools[1].status, PoseStatus::kMissing);
  expectNear(frames[2].tools[0].tracker_from_tool.translation(), {101.6, 0.0, 0.0});
  // Frame 3: roll -90° takes y to -z.
  expectNear(apply(frames[3], 0, y), -z);
  EXPECT_EQ(frames[3].line, 7);
  EXPECT_EQ(frames[3].timestamp_s, 3.0);  // no time column: the frame index
}

TEST(Polhemus, CentimetresOnRequest) {
  TempDir dir;
  writeFile(dir.file("metric.txt"), kTwoStations);
  const auto frames = readAll(*open(dir.file("metric.txt"), "station,x,y,z,az,el,roll", "cm"));
  ASSERT_EQ(frames.size(), 4u);
  expectNear(frames[0].tools[0].tracker_from_tool.translation(), {10.0, 20.0, -30.0});
  expectNear(frames[0].tools[1].tracker_from_tool.translation(), {5.0, 0.0, 100.0});
}

TEST(Polhemus, QuaternionsScalarFirst) {
  // Polhemus quaternions are scalar first: q = (cos45°, 0, 0, sin45°) is
  // azimuth 90°. Only the Euler layout defaults to inches (FORMATS.md), so a
  // quaternion layout names its units.
  TempDir dir;
  writeFile(dir.file("q.txt"), "1 1 2 3 0.70710678 0 0 0.70710678\n2 0 0 1 1 0 0 0\n");
  const std::string columns = "station,x,y,z,qw,qx,qy,qz";
  auto mm = open(dir.file("q.txt"), columns);
  EXPECT_NE(mm->describe().find("positions [mm]"), std::string::npos);
  const auto frames = readAll(*open(dir.file("q.txt"), columns, "in"));
  ASSERT_EQ(frames.size(), 1u);
  expectNear(apply(frames[0], 0, Eigen::Vector3d::UnitX()), Eigen::Vector3d::UnitY(), 1e-8);
  expectNear(frames[0].tools[0].tracker_from_tool.translation(), {25.4, 50.8, 76.2});
  expectNear(frames[0].tools[1].tracker_from_tool.translation(), {0.0, 0.0, 25.4});
}

TEST(Polhemus, CrlfBomAndACutLastLine) {
  TempDir dir;
  std::string text = "\xEF\xBB\xBF";
  for (const char c : kTwoStations) text += c == '\n' ? std::string("\r\n") : std::string(1, c);
  writeFile(dir.file("cut.txt"), text + "1  1.000  2.0");
  auto source = open(dir.file("cut.txt"), "station,x,y,z,az,el,roll");
  const auto frames = readAll(*source);
  ASSERT_EQ(frames.size(), 4u);
  expectNear(frames[0].tools[0].tracker_from_tool.translation(), {25.4, 50.8, -76.2});
  const auto warnings = source->warnings();
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("no time column and no --rate"), std::string::npos) << warnings[0];
  EXPECT_EQ(warnings[1], dir.file("cut.txt") + ":9: the last line was cut off and is ignored");
}

TEST(Polhemus, BadLinesNameFileAndLine) {
  TempDir dir;
  writeFile(dir.file("short.txt"), "1 1 2 3 90 0 0\n1 1 2 3 90 0\n2 1 1 1 0 0 0\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(*open(dir.file("short.txt"), "station,x,y,z,az,el,roll")),
                             dir.file("short.txt") + ":2: ", "expected 7 numbers");
  writeFile(dir.file("station.txt"), "1 1 2 3 90 0 0\n1.5 1 2 3 90 0 0\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(*open(dir.file("station.txt"), "station,x,y,z,az,el,roll")),
                             dir.file("station.txt") + ":2: ", "not a whole number");
  writeFile(dir.file("text.txt"), "1 1 2 3 90 0 0\n1 1 2 3 ninety 0 0\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(*open(dir.file("text.txt"), "station,x,y,z,az,el,roll")),
                             dir.file("text.txt") + ":2: ", "'ninety' is not a number");
}

}  // namespace
}  // namespace pivotal::io
