// Generic pose tables with a declared column layout (FORMATS.md, "Generic
// tables"): real LSQRRecipes recordings, every rotation form, units,
// stations, and broken files.

#include <gtest/gtest.h>

#include <cmath>

#include "io_test_util.h"
#include "pivotal/io/table_reader.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::countStatus;
using test::readAll;
using test::TempDir;
using test::writeFile;

constexpr double kPi = 3.14159265358979323846;

std::vector<Frame> readTable(const std::string& path, const std::string& columns, const std::string& units = {}) {
  std::optional<LengthUnit> unit;
  if (!units.empty()) unit = parseLengthUnit(units, path);
  TableReader reader(path, TableOptions{columns, unit, "Tool"});
  return readAll(reader);
}

TEST(TableReader, RealLsqrRecipesClean) {
  PIVOTAL_REQUIRE_SHARED("lsqrrecipes/pivot_clean.txt");
  const std::string path = (test::sharedData() / "lsqrrecipes/pivot_clean.txt").string();
  TableReader reader(path, TableOptions{"x,y,z,qx,qy,qz,qw", std::nullopt, "Pointer"});
  EXPECT_EQ(reader.tools(), std::vector<std::string>{"PointerToTracker"});
  const auto frames = readAll(reader);
  // wc -l: 481 lines, one pose each (CRLF, a trailing tab on every line).
  ASSERT_EQ(frames.size(), 481u);
  EXPECT_EQ(countStatus(frames, 0, PoseStatus::kOk), 481u);
  // Line 1: 4.29 -128.91 -1025.49 | qx 0.114906 qy -0.700638 qz 0.19231 qw 0.677436 (scalar last).
  const Pose& p = frames[0].tools[0].tracker_from_tool;
  EXPECT_EQ(p.translation(), Eigen::Vector3d(4.29, -128.91, -1025.49));
  const Eigen::Matrix3d expected = Eigen::Quaterniond(6.7743600000000004e-001, 1.1490599999999999e-001,
                                                      -7.0063799999999998e-001, 1.9231000000000001e-001)
                                       .normalized()
                                       .toRotationMatrix();
  EXPECT_LT((p.linear() - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(frames[0].line, 1);
  // Without a time column a pose is timed by its index, and describe() says so.
  EXPECT_EQ(frames[480].timestamp_s, 480.0);
  EXPECT_NE(reader.describe().find("frame index"), std::string::npos);
}

TEST(TableReader, RealLsqrRecipesOutliers) {
  PIVOTAL_REQUIRE_SHARED("lsqrrecipes/pivot_outliers.txt");
  const auto frames = readTable((test::sharedData() / "lsqrrecipes/pivot_outliers.txt").string(), "x,y,z,qx,qy,qz,qw");
  // wc -l: 480 lines.
  ASSERT_EQ(frames.size(), 480u);
  EXPECT_EQ(countStatus(frames, 0, PoseStatus::kOk), 480u);
  // Line 1: 7.25 10.18 -1035.4 (positions in mm).
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(7.25, 10.18, -1035.4));
}

TEST(TableReader, QuaternionInEitherOrder) {
  TempDir dir;
  const Eigen::Quaterniond q = Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized();
  char line[256];
  std::snprintf(line, sizeof(line), "1 2 3 %.17g %.17g %.17g %.17g\n", q.w(), q.x(), q.y(), q.z());
  writeFile(dir.file("first.txt"), line);
  std::snprintf(line, sizeof(line), "1,2,3,%.17g,%.17g,%.17g,%.17g\n", q.x(), q.y(), q.z(), q.w());
  writeFile(dir.file("last.csv"), line);
  const auto a = readTable(dir.file("first.txt"), "x,y,z,qw,qx,qy,qz");
  const auto b = readTable(dir.file("last.csv"), "x,y,z,qx,qy,qz,qw");
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_LT((a[0].tools[0].tracker_from_tool.linear() - q.toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((b[0].tools[0].tracker_from_tool.linear() - q.toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(TableReader, RotationMatrixColumnsAreRowMajor) {
  TempDir dir;
  writeFile(dir.file("r.txt"), "0 -1 0 1 0 0 0 0 1 10 20 30\n");
  const auto frames = readTable(dir.file("r.txt"), "r11,r12,r13,r21,r22,r23,r31,r32,r33,x,y,z");
  ASSERT_EQ(frames.size(), 1u);
  Eigen::Matrix3d r;
  r << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.linear(), r);
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(10, 20, 30));
}

TEST(TableReader, PolhemusEulerAnglesAndInches) {
  // R = Rz(azimuth) Ry(elevation) Rx(roll); positions in inches by default.
  TempDir dir;
  writeFile(dir.file("p.txt"), "1 1.0 2.0 -0.5 90 0 0\n1 0 0 0 0 0 90\n1 0 0 0 30 20 10\n");
  TableReader reader(dir.file("p.txt"), TableOptions{"station,x,y,z,azimuth,elevation,roll", std::nullopt, "Sensor"});
  EXPECT_EQ(reader.tools(), std::vector<std::string>{"SensorToTracker"});
  EXPECT_NE(reader.describe().find("positions [in]"), std::string::npos);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 3u);
  const Pose& a = frames[0].tools[0].tracker_from_tool;
  EXPECT_LT((a.translation() - Eigen::Vector3d(25.4, 50.8, -12.7)).norm(), 1e-12);
  EXPECT_LT((a.linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);  // azimuth 90
  EXPECT_LT(
      (frames[1].tools[0].tracker_from_tool.linear() * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(),
      1e-15);  // roll 90
  const double d = kPi / 180.0;
  const Eigen::Matrix3d expected =
      (Eigen::AngleAxisd(30 * d, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(20 * d, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(10 * d, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  EXPECT_LT((frames[2].tools[0].tracker_from_tool.linear() - expected).cwiseAbs().maxCoeff(), 1e-15);
  // Aliases az,el,ro and explicit units.
  const auto cm = readTable(dir.file("p.txt"), "_,x,y,z,az,el,ro", "cm");
  EXPECT_LT((cm[0].tools[0].tracker_from_tool.translation() - Eigen::Vector3d(10, 20, -5)).norm(), 1e-12);
}

TEST(TableReader, UnitsScalePositions) {
  TempDir dir;
  writeFile(dir.file("u.txt"), "1 2 3 1 0 0 0\n");
  const std::string columns = "x,y,z,qw,qx,qy,qz";
  EXPECT_EQ(readTable(dir.file("u.txt"), columns)[0].tools[0].tracker_from_tool.translation(),
            Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(readTable(dir.file("u.txt"), columns, "cm")[0].tools[0].tracker_from_tool.translation(),
            Eigen::Vector3d(10, 20, 30));
  EXPECT_EQ(readTable(dir.file("u.txt"), columns, "m")[0].tools[0].tracker_from_tool.translation(),
            Eigen::Vector3d(1000, 2000, 3000));
  EXPECT_LT((readTable(dir.file("u.txt"), columns, "in")[0].tools[0].tracker_from_tool.translation() -
             Eigen::Vector3d(25.4, 50.8, 76.2))
                .norm(),
            1e-12);
  PIVOTAL_EXPECT_INPUT_ERROR(readTable(dir.file("u.txt"), columns, "furlong"), dir.file("u.txt") + ": ",
                             "unknown units 'furlong'");
}

TEST(TableReader, TimeFrameAndSkippedColumns) {
  TempDir dir;
  writeFile(dir.file("t.txt"),
            "# time frame x y z qw qx qy qz flag\n\n1778067471.318767388 7 1 2 3 1 0 0 0 99\n"
            "   # a comment\n1778067471.335 8 1 2 3 1 0 0 0 99\n");
  TableReader reader(dir.file("t.txt"), TableOptions{"time,frame,x,y,z,qw,qx,qy,qz,skip", std::nullopt, "Tool"});
  EXPECT_EQ(reader.describe().find("frame index"), std::string::npos);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].timestamp_s, 1778067471.318767388);
  EXPECT_EQ(frames[1].timestamp_s, 1778067471.335);
  EXPECT_EQ(frames[0].line, 3);
  EXPECT_EQ(frames[1].line, 5);
  EXPECT_EQ(frames[1].index, 1);
  // A frame column without a time column gives the time, in seconds.
  const auto by_frame = readTable(dir.file("t.txt"), "_,frame,x,y,z,qw,qx,qy,qz,_");
  EXPECT_EQ(by_frame[1].timestamp_s, 8.0);
}

TEST(TableReader, BadQuaternionsAndRotationsAreFlaggedNotThrown) {
  TempDir dir;
  writeFile(dir.file("q.txt"),
            "1 0 0 0 0 0 0\n"      // zero quaternion
            "0 0 0 2 0 0 0\n"      // far from unit length
            "0 0 0 nan 0 0 0\n"    // NaN
            "inf 0 0 1 0 0 0\n"    // Inf position
            "-0 0 0 1 0 0 1e-4\n"  // within tolerance: normalized, usable
  );
  const auto f = readTable(dir.file("q.txt"), "x,y,z,qw,qx,qy,qz");
  ASSERT_EQ(f.size(), 5u);
  EXPECT_EQ(f[0].tools[0].status, PoseStatus::kZeroQuaternion);
  EXPECT_EQ(f[1].tools[0].status, PoseStatus::kZeroQuaternion);
  EXPECT_EQ(f[2].tools[0].status, PoseStatus::kNonFinite);
  EXPECT_EQ(f[3].tools[0].status, PoseStatus::kNonFinite);
  EXPECT_EQ(f[4].tools[0].status, PoseStatus::kOk);
  writeFile(dir.file("r.txt"), "2 0 0 0 1 0 0 0 1 0 0 0\n");
  EXPECT_EQ(readTable(dir.file("r.txt"), "r11,r12,r13,r21,r22,r23,r31,r32,r33,x,y,z")[0].tools[0].status,
            PoseStatus::kNotOrthonormal);
}

TEST(TableReader, LayoutProblemsAreExplained) {
  TempDir dir;
  const std::string path = dir.file("l.txt");
  writeFile(path, "1 2 3\n");
  const auto layoutError = [&](const std::string& columns, const std::string& what) {
    PIVOTAL_EXPECT_INPUT_ERROR(readTable(path, columns), path + ": column layout '" + columns + "': ", what);
  };
  layoutError("x,y,qx,qy,qz,qw", "needs all of x,y,z");
  layoutError("x,y,z", "exactly one way");
  layoutError("x,y,z,qx,qy,qz,qw,azimuth,elevation,roll", "exactly one way");
  layoutError("x,y,z,qx,qy,qz", "incomplete rotation");
  layoutError("x,y,z,r11,r12,r13", "incomplete rotation");
  layoutError("x,y,z,qx,qy,qz,qw,banana", "unknown column 'banana'");
  layoutError("x,y,z,x,qx,qy,qz,qw", "'x' given twice");
  layoutError("x,y,z,,qx,qy,qz,qw", "empty column name");
  PIVOTAL_EXPECT_INPUT_ERROR(readTable(path, ""), path + ": ", "a table needs its column layout");
}

TEST(TableReader, WrongFieldCountNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("n.txt");
  writeFile(path, "1 2 3 0 0 0 1\n1 2 3 0 0 0 1\n\n# note\n1 2 3 0 0 1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readTable(path, "x,y,z,qx,qy,qz,qw"), path + ":5: ", "expected 7 numbers");
  writeFile(path, "1 2 3 0 0 0 1 8\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readTable(path, "x,y,z,qx,qy,qz,qw"), path + ":1: ", "found 8");
}

TEST(TableReader, GarbageNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("g.csv");
  writeFile(path, "x,y,z,qx,qy,qz,qw,w\n1,2,3,0,0,0,1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readTable(path, "x,y,z,qx,qy,qz,qw"), path + ":1: ", "give --skip-lines 1");
  writeFile(path, "1,2,3,0,0,0,1\n1,2,x,0,0,0,1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readTable(path, "x,y,z,qx,qy,qz,qw"), path + ":2: ", "'x' is not a number");
}

TEST(TableReader, CrlfBomTrailingTabsAndCommas) {
  TempDir dir;
  const std::string path = dir.file("w.csv");
  writeFile(path, "\xEF\xBB\xBF 1.5e+000,\t-2 , 3,0,0,0,1,\t\r\n4\t5\t6\t0\t0\t0\t1\t\r\n7 8 9 0 0 0 1");
  const auto frames = readTable(path, "x,y,z,qx,qy,qz,qw");
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(1.5, -2, 3));
  EXPECT_EQ(frames[1].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(frames[2].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(7, 8, 9));
}

TEST(TableReader, StationsBecomeTools) {
  // Polhemus interleaves one line per station; a station may miss a frame.
  TempDir dir;
  const std::string path = dir.file("s.txt");
  writeFile(path,
            "1 1 0 0 0 0 0\n2 2 0 0 0 0 0\n"
            "1 3 0 0 0 0 0\n2 4 0 0 0 0 0\n"
            "2 5 0 0 0 0 0\n"
            "1 6 0 0 0 0 0\n3 9 0 0 0 0 0\n2 7 0 0 0 0 0\n");
  TableReader reader(path, TableOptions{"station,x,y,z,az,el,ro", LengthUnit::kMillimetre, "Tool"});
  ASSERT_EQ(reader.tools(), (std::vector<std::string>{"Station1ToTracker", "Station2ToTracker"}));
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation().x(), 1.0);
  EXPECT_EQ(frames[0].tools[1].tracker_from_tool.translation().x(), 2.0);
  EXPECT_EQ(frames[1].tools[1].tracker_from_tool.translation().x(), 4.0);
  EXPECT_EQ(frames[2].tools[0].status, PoseStatus::kMissing);
  EXPECT_EQ(frames[2].tools[1].tracker_from_tool.translation().x(), 5.0);
  EXPECT_EQ(frames[3].tools[0].tracker_from_tool.translation().x(), 6.0);
  EXPECT_EQ(frames[3].tools[1].tracker_from_tool.translation().x(), 7.0);
  EXPECT_EQ(frames[2].line, 5);
  ASSERT_EQ(reader.warnings().size(), 2u);
  EXPECT_NE(reader.warnings()[0].find("no time column and no --rate"), std::string::npos);
  EXPECT_EQ(reader.warnings()[1], path + ":7: station 3 was not in the first frame; its lines are ignored");
}

TEST(TableReader, EmptyFileIsAnError) {
  TempDir dir;
  const std::string path = dir.file("e.txt");
  writeFile(path, "");
  PIVOTAL_EXPECT_INPUT_ERROR(readTable(path, "x,y,z,qx,qy,qz,qw"), path + ": ", "empty file");
}

TEST(TableReader, BinaryFileGivenAsText) {
  TempDir dir;
  const std::string path = dir.file("b.txt");
  const char bytes[] =
      "1 2 3 0 0 0 1\n\x7f"
      "ELF\0\0\0\x02\n";
  writeFile(path, std::string(bytes, sizeof(bytes) - 1));
  PIVOTAL_EXPECT_INPUT_ERROR(readTable(path, "x,y,z,qx,qy,qz,qw"), path + ":2: ", "NUL byte");
}

// Many megabytes: lines cross the reader's chunks (and its read-ahead thread)
// without losing a line or a line number.
TEST(TableReader, LargeFileAcrossChunks) {
  TempDir dir;
  const std::string path = dir.file("large.txt");
  const int n = 200000;  // about 12 MB
  std::string text;
  text.reserve(static_cast<std::size_t>(n) * 64);
  char line[96];
  for (int i = 0; i < n; ++i) {
    std::snprintf(line, sizeof(line), "%d.25\t-1e-3\t%.9f\t0\t0\t0.6\t0.8\t%d\r\n", i, 1000.0 + 1e-6 * i, i);
    text += line;
  }
  writeFile(path, text);
  TableReader reader(path, TableOptions{"x,y,z,qx,qy,qz,qw,frame", std::nullopt, "Tool"});
  Frame f;
  int count = 0;
  while (reader.next(f)) {
    ASSERT_EQ(f.line, count + 1);
    ASSERT_EQ(f.timestamp_s, static_cast<double>(count));
    ASSERT_EQ(f.tools[0].tracker_from_tool.translation().x(), count + 0.25);
    ASSERT_EQ(f.tools[0].status, PoseStatus::kOk);
    ++count;
  }
  EXPECT_EQ(count, n);

  // A NUL byte far into the file is found, with its line.
  const std::size_t at = text.find("\n150000.25") + 3;
  text[at] = '\0';
  writeFile(path, text);
  TableReader broken(path, TableOptions{"x,y,z,qx,qy,qz,qw,frame", std::nullopt, "Tool"});
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(broken), path + ":150001: ", "NUL byte");
}

}  // namespace
}  // namespace pivotal::io
