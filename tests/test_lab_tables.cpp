// Pose tables as labs' own logging programs write them: a preamble before the
// header row, the clock in hour/minute/second/ms columns (across midnight),
// several tools per row, all-zero groups for "not seen", trailing commas,
// CRLF and spaces around the numbers. Each table is made from known poses,
// times and statuses, and read back through the table reader and the CLI.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/io/plus_reader.h"
#include "pivotal/io/table_reader.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::readAll;
using test::TempDir;
using test::writeFile;

// One sensor's truth in one row.
struct Truth {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  bool seen = true;
};

// A four-sensor log (sensors a..d) as a lab's Aurora logger writes it: the
// preamble, a blank line, the header row, then rows with a trailing comma,
// CRLF and spaces, at about 21 Hz from 23:59:58.900, so midnight falls inside.
struct AuroraLog {
  std::vector<double> times;               // seconds after the first row
  std::vector<std::array<Truth, 4>> rows;  // per row, sensors a..d
  std::string text;
};

AuroraLog makeAuroraLog(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(-200.0, 200.0);
  std::normal_distribution<double> g(0.0, 1.0);
  AuroraLog log;
  log.text =
      "Test Date: 22/12/2026\r\n"
      "day, month, year, hour, minute, second, milliseconds\r\n"
      "22, 12, 2026, 23, 59, 58, 900\r\n"
      "\r\n"
      "Sample:,Hour,Minutes,Seconds,ms,";
  for (const char s : {'a', 'b', 'c', 'd'})
    for (const char* f : {"X", "Y", "Z", "qo", "qx", "qy", "qz"}) log.text += std::string(f) + s + ",";
  log.text += "\r\n";
  int ms_of_day = (23 * 3600 + 59 * 60 + 58) * 1000 + 900;
  const int start = ms_of_day;
  for (int i = 0; i < n; ++i) {
    log.times.push_back((ms_of_day - start) / 1000.0);
    const int day_ms = ms_of_day % (24 * 3600 * 1000);
    char head[96];
    std::snprintf(head, sizeof(head), " %d, %d, %d, %d, %d,", i + 1, day_ms / 3600000, day_ms / 60000 % 60,
                  day_ms / 1000 % 60, day_ms % 1000);
    log.text += head;
    std::array<Truth, 4> row;
    for (int s = 0; s < 4; ++s) {
      Truth& t = row[static_cast<std::size_t>(s)];
      t.x = Eigen::Vector3d(pos(rng), pos(rng), pos(rng));
      t.q = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
      if (t.q.w() < 0) t.q.coeffs() *= -1.0;
      // Sensor b drops out in every fifth row, c in rows 10..19.
      t.seen = !((s == 1 && i % 5 == 2) || (s == 2 && i >= 10 && i < 20));
      char fields[160];
      if (t.seen)
        std::snprintf(fields, sizeof(fields), " %.4f , %.4f , %.4f , %.6f , %.6f , %.6f , %.6f ,", t.x.x(), t.x.y(),
                      t.x.z(), t.q.w(), t.q.x(), t.q.y(), t.q.z());
      else
        std::snprintf(fields, sizeof(fields), " 0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000,");
      log.text += fields;
    }
    log.text += "\r\n";
    log.rows.push_back(row);
    ms_of_day += 47 + (i % 3 == 0 ? 1 : 0);  // about 21 Hz
  }
  return log;
}

void expectPose(const ToolSample& s, const Truth& t, const std::string& what) {
  ASSERT_EQ(s.status, t.seen ? PoseStatus::kOk : PoseStatus::kMissing) << what;
  if (!t.seen) return;
  EXPECT_LT((s.tracker_from_tool.translation() - t.x).norm(), 1e-4) << what;
  EXPECT_LT((s.tracker_from_tool.linear() - t.q.toRotationMatrix()).norm(), 1e-5) << what;
}

std::string layoutOfAllFour() {
  std::string layout = "frame,hour,minute,second,ms";
  for (const char* tool : {"Stylus", "B", "C", "Reference"})
    for (const char* f : {"x", "y", "z", "qw", "qx", "qy", "qz"}) layout += std::string(",") + tool + ":" + f;
  return layout;
}

TEST(LabTables, FourSensorLogByHeaderSuffixes) {
  TempDir dir;
  const AuroraLog log = makeAuroraLog(60, 11);
  writeFile(dir.file("aurora.csv"), log.text);
  TableOptions o;
  o.tools = "a=Stylus,d=Reference";
  TableReader reader(dir.file("aurora.csv"), o);
  ASSERT_EQ(reader.tools(), (std::vector<std::string>{"StylusToTracker", "ReferenceToTracker"}));
  const std::vector<Frame> frames = readAll(reader);
  ASSERT_EQ(frames.size(), 60u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    // The clock runs on across midnight: 23:59:58.900 + the row's offset.
    EXPECT_NEAR(frames[i].timestamp_s, 86398.9 + log.times[i], 1e-6) << i;
    EXPECT_EQ(frames[i].line, static_cast<std::int64_t>(6 + i));
    expectPose(frames[i].tools[0], log.rows[i][0], "a, row " + std::to_string(i));
    expectPose(frames[i].tools[1], log.rows[i][3], "d, row " + std::to_string(i));
  }
  EXPECT_NE(reader.describe().find("columns from the header row (line 5), lines 1-5 skipped"), std::string::npos)
      << reader.describe();
  EXPECT_NE(reader.describe().find("time from the clock columns"), std::string::npos) << reader.describe();
  EXPECT_TRUE(reader.warnings().empty()) << reader.warnings().front();
}

TEST(LabTables, FourSensorLogByDeclaredGroups) {
  TempDir dir;
  const AuroraLog log = makeAuroraLog(40, 12);
  writeFile(dir.file("aurora.csv"), log.text);
  TableOptions o;
  o.columns = layoutOfAllFour();
  TableReader reader(dir.file("aurora.csv"), o);
  ASSERT_EQ(reader.tools(),
            (std::vector<std::string>{"StylusToTracker", "BToTracker", "CToTracker", "ReferenceToTracker"}));
  const std::vector<Frame> frames = readAll(reader);
  ASSERT_EQ(frames.size(), 40u);
  std::size_t b_missing = 0;
  for (std::size_t i = 0; i < frames.size(); ++i)
    for (std::size_t s = 0; s < 4; ++s) {
      expectPose(frames[i].tools[s], log.rows[i][s], "row " + std::to_string(i) + " sensor " + std::to_string(s));
      b_missing += s == 1 && frames[i].tools[s].status == PoseStatus::kMissing ? 1 : 0;
    }
  EXPECT_EQ(b_missing, 8u);
  // The header row names the declared columns, so it and the preamble go.
  EXPECT_NE(reader.describe().find("lines 1-5 skipped: 4 before the header row (line 5) and that row"),
            std::string::npos)
      << reader.describe();
  // The dropouts are counted, per tool.
  const std::vector<std::string> w = reader.warnings();
  ASSERT_EQ(w.size(), 2u);
  EXPECT_NE(w[0].find("BToTracker not seen in 8 of 40 rows"), std::string::npos) << w[0];
  EXPECT_NE(w[1].find("CToTracker not seen in 10 of 40 rows"), std::string::npos) << w[1];

  // --tools maps declared group keys to names: a:x with a=Stylus.
  TableOptions keyed;
  keyed.columns = "frame,hour,minute,second,ms,a:x,a:y,a:z,a:qw,a:qx,a:qy,a:qz";
  for (int i = 0; i < 14; ++i) keyed.columns += ",_";
  keyed.columns += ",d:x,d:y,d:z,d:qw,d:qx,d:qy,d:qz";
  keyed.tools = "a=Stylus,d=Reference";
  TableReader by_key(dir.file("aurora.csv"), keyed);
  ASSERT_EQ(by_key.tools(), (std::vector<std::string>{"StylusToTracker", "ReferenceToTracker"}));
  const std::vector<Frame> again = readAll(by_key);
  ASSERT_EQ(again.size(), 40u);
  expectPose(again[7].tools[1], log.rows[7][3], "d by key");
}

TEST(LabTables, HeaderRowIsFoundOrNamed) {
  TempDir dir;
  const std::string path = dir.file("h.csv");
  // A header naming the declared columns is skipped.
  writeFile(path, "X [mm], Y [mm], Z [mm], Qx, Qy, Qz, Qw\n1,2,3,0,0,0,1\n");
  TableOptions o;
  o.columns = "x,y,z,qx,qy,qz,qw";
  {
    TableReader r(path, o);
    EXPECT_EQ(readAll(r).size(), 1u);
    EXPECT_NE(r.describe().find("lines 1-1 skipped: 0 before the header row (line 1) and that row"), std::string::npos)
        << r.describe();
  }
  // A header with as many names as columns, none of them the declared ones.
  writeFile(path, "alpha,beta,gamma,delta,epsilon,zeta,eta\n1,2,3,0,0,0,1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ":1: ",
                             "the header row 'alpha,beta,gamma,delta,epsilon,zeta,eta' names none of the declared "
                             "columns");
  // A preamble without a header row: told to skip it, and then read.
  writeFile(path, "Logged by the lab's program\nsubject 7\n1,2,3,0,0,0,1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ":1: ", "give --skip-lines 2");
  o.skip_lines = 2;
  {
    TableReader r(path, o);
    EXPECT_EQ(readAll(r).size(), 1u);
    EXPECT_NE(r.describe().find("lines 1-2 skipped (--skip-lines)"), std::string::npos) << r.describe();
  }
  o.skip_lines = 9;
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ": ", "--skip-lines 9: the file has only 3 lines");
  // A header and nothing else.
  o.skip_lines = 0;
  writeFile(path, "x,y,z,qx,qy,qz,qw\n");
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ":1: ", "a header row and no data rows after it");
  // A bad line in the middle of the data is still an error, not a preamble.
  writeFile(path, "1,2,3,0,0,0,1\nsomething\n1,2,3,0,0,0,1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(*std::make_unique<TableReader>(path, o)), path + ":2: ", "'something'");
}

TEST(LabTables, HeaderNamesMapToTokens) {
  const std::vector<std::pair<std::string, std::string>> none;
  const std::vector<std::pair<std::string, std::string>> ad = {{"a", "Stylus"}, {"d", "Reference"}};
  EXPECT_EQ(tokenOfHeaderName("Sample:", none), "frame");
  EXPECT_EQ(tokenOfHeaderName("Minutes", none), "minute");
  EXPECT_EQ(tokenOfHeaderName("ms", ad), "ms");
  EXPECT_EQ(tokenOfHeaderName("Xa", ad), "Stylus:x");
  EXPECT_EQ(tokenOfHeaderName("qoa", ad), "Stylus:qw");
  EXPECT_EQ(tokenOfHeaderName("qzd", ad), "Reference:qz");
  EXPECT_EQ(tokenOfHeaderName("Xb", ad), "");
  EXPECT_EQ(tokenOfHeaderName("a.Y", ad), "Stylus:y");
  EXPECT_EQ(tokenOfHeaderName("az", ad), "");  // an azimuth, not tool a's z
  EXPECT_EQ(tokenOfHeaderName("Q0", none), "qw");
  EXPECT_EQ(tokenOfHeaderName("Tx", none), "x");
  EXPECT_EQ(tokenOfHeaderName("X [mm]", none), "x");
  EXPECT_EQ(tokenOfHeaderName(" Seconds ", none), "second");
  EXPECT_EQ(tokenOfHeaderName("banana", none), "");
}

TEST(LabTables, ClockColumnsAndClockText) {
  TempDir dir;
  const std::string path = dir.file("c.txt");
  // hour,minute,second,ms across midnight.
  writeFile(path,
            "23 59 59 900 1 2 3 1 0 0 0\n"
            "23 59 59 950 1 2 3 1 0 0 0\n"
            "0 0 0 0 1 2 3 1 0 0 0\n"
            "0 0 0 50 1 2 3 1 0 0 0\n");
  TableOptions o;
  o.columns = "hour,minute,second,ms,x,y,z,qw,qx,qy,qz";
  {
    TableReader r(path, o);
    const auto f = readAll(r);
    ASSERT_EQ(f.size(), 4u);
    EXPECT_NEAR(f[0].timestamp_s, 86399.9, 1e-9);
    EXPECT_NEAR(f[2].timestamp_s - f[1].timestamp_s, 0.05, 1e-9);
    EXPECT_NEAR(f[3].timestamp_s - f[0].timestamp_s, 0.15, 1e-9);
  }
  // HH:MM:SS.fff text in the time column, also across midnight.
  writeFile(path, "23:59:59.975,1,2,3,1,0,0,0\n00:00:00.025,1,2,3,1,0,0,0\n");
  o.columns = "time,x,y,z,qw,qx,qy,qz";
  {
    TableReader r(path, o);
    const auto f = readAll(r);
    ASSERT_EQ(f.size(), 2u);
    EXPECT_NEAR(f[1].timestamp_s - f[0].timestamp_s, 0.05, 1e-9);
  }
  // ISO-8601 with a date (and an offset) gives seconds since 1970.
  writeFile(path, "2026-12-22T13:45:01.250Z,1,2,3,1,0,0,0\n2026-12-22 14:45:01.500+01:00,1,2,3,1,0,0,0\n");
  {
    TableReader r(path, o);
    const auto f = readAll(r);
    ASSERT_EQ(f.size(), 2u);
    EXPECT_NEAR(f[0].timestamp_s, 1797947101.25, 1e-5);  // date -u -d 2026-12-22T13:45:01Z +%s
    EXPECT_NEAR(f[1].timestamp_s - f[0].timestamp_s, 0.25, 1e-5);
  }
  // A clock that runs backwards (not at midnight) is refused, naming the line.
  writeFile(path, "13:00:07.000,1,2,3,1,0,0,0\n13:00:08.000,1,2,3,1,0,0,0\n13:00:05.000,1,2,3,1,0,0,0\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(*std::make_unique<TableReader>(path, o)),
                             path + ":3: ", "the clock runs backwards (13:00:05.000 after 13:00:08.000)");
  writeFile(path, "13:00:07.000,1,2,3,1,0,0,0\n13:0:08,1,2,3,1,0,0,0\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(*std::make_unique<TableReader>(path, o)),
                             path + ":2: ", "'13:0:08' is not a time");
  // A minute of 75 is no clock.
  writeFile(path, "13 75 0 0 1 2 3 1 0 0 0\n");
  o.columns = "hour,minute,second,ms,x,y,z,qw,qx,qy,qz";
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(*std::make_unique<TableReader>(path, o)), path + ":1: ", "minute '75");
  // Time given two ways.
  o.columns = "time,second,x,y,z,qw,qx,qy,qz";
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ": ", "give the time one way");
}

TEST(LabTables, RateTimesAnUntimedTableAndItsAbsenceIsLoud) {
  TempDir dir;
  const std::string path = dir.file("r.txt");
  writeFile(path, "1 2 3 1 0 0 0\n1 2 3 1 0 0 0\n1 2 3 1 0 0 0\n");
  TableOptions o;
  o.columns = "x,y,z,qw,qx,qy,qz";
  {
    TableReader r(path, o);
    EXPECT_EQ(readAll(r)[2].timestamp_s, 2.0);
    ASSERT_EQ(r.warnings().size(), 1u);
    EXPECT_NE(r.warnings()[0].find("no time column and no --rate"), std::string::npos);
  }
  o.rate_hz = 20.0;
  {
    TableReader r(path, o);
    EXPECT_DOUBLE_EQ(readAll(r)[2].timestamp_s, 0.1);
    EXPECT_TRUE(r.warnings().empty());
    EXPECT_NE(r.describe().find("time = frame index / 20"), std::string::npos) << r.describe();
  }
  // With a frame column, frame / rate: a dropped frame keeps its place in time.
  writeFile(path, "1 1 2 3 1 0 0 0\n2 1 2 3 1 0 0 0\n4 1 2 3 1 0 0 0\n");
  o.columns = "frame,x,y,z,qw,qx,qy,qz";
  {
    TableReader r(path, o);
    EXPECT_DOUBLE_EQ(readAll(r)[2].timestamp_s, 0.2);
  }
  o.columns = "time,x,y,z,qw,qx,qy,qz";
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ": ", "--rate applies to tables without a time column");
  o.rate_hz = -3.0;
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ": ", "--rate must be a positive number");
}

TEST(LabTables, NotSeenMarkers) {
  TempDir dir;
  const std::string path = dir.file("m.csv");
  writeFile(path,
            "1,0,0,0,0,0,0,0\n"              // all zero: not seen
            "2,0,0,0,1,0,0,0\n"              // zero position, a valid rotation: not seen only with --missing 0
            "3,,,,,,,\n"                     // empty fields: not seen
            "4,-9999,-9999,-9999,1,0,0,0\n"  // a declared sentinel
            "5,nan,nan,nan,1,0,0,0\n"        // NaN: not finite, or not seen with --missing nan
            "6,1,2,3,1,0,0,0\n");
  TableOptions o;
  o.columns = "frame,x,y,z,qw,qx,qy,qz";
  o.rate_hz = 10.0;
  const auto statuses = [&](const std::string& missing) {
    o.missing = missing;
    TableReader r(path, o);
    std::vector<PoseStatus> s;
    for (const Frame& f : readAll(r)) s.push_back(f.tools[0].status);
    return s;
  };
  using S = PoseStatus;
  EXPECT_EQ(statuses(""), (std::vector<S>{S::kMissing, S::kOk, S::kMissing, S::kOk, S::kNonFinite, S::kOk}));
  EXPECT_EQ(statuses("0"), (std::vector<S>{S::kMissing, S::kMissing, S::kMissing, S::kOk, S::kNonFinite, S::kOk}));
  EXPECT_EQ(statuses("-9999"), (std::vector<S>{S::kMissing, S::kOk, S::kMissing, S::kMissing, S::kNonFinite, S::kOk}));
  EXPECT_EQ(statuses("NaN"), (std::vector<S>{S::kMissing, S::kOk, S::kMissing, S::kOk, S::kMissing, S::kOk}));
  o.missing = "none";
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ": ", "--missing 'none' is not a number");
  // An empty field outside a pose is an error.
  writeFile(path, ",1,2,3,1,0,0,0\n");
  o.missing.clear();
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(*std::make_unique<TableReader>(path, o)),
                             path + ":1: ", "column 1 (frame) is empty");
}

TEST(LabTables, GroupLayoutProblems) {
  TempDir dir;
  const std::string path = dir.file("g.txt");
  writeFile(path, "1 2 3\n");
  TableOptions o;
  const auto layoutError = [&](const std::string& columns, const std::string& what) {
    o.columns = columns;
    PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ": column layout '" + columns + "': ", what);
  };
  layoutError("A:x,A:y,A:z,A:qw,A:qx,A:qy,A:qz,B:x,B:y,B:qw,B:qx,B:qy,B:qz", "needs all of x,y,z (tool B)");
  layoutError("A:x,A:y,A:z,A:qw,A:qx,A:qy,A:qz,B:x,B:y,B:z,B:qx", "incomplete rotation (tool B)");
  layoutError("A:frame,A:x,A:y,A:z,A:qw,A:qx,A:qy,A:qz", "only pose columns");
  layoutError("station,A:x,A:y,A:z,A:qw,A:qx,A:qy,A:qz,B:x,B:y,B:z,B:qw,B:qx,B:qy,B:qz", "a station column");
  layoutError(":x,y,z,qw,qx,qy,qz", "empty tool name");
  o.columns = "x,y,z,qw,qx,qy,qz";
  o.tools = "a=Stylus";
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ": ", "--tools names 'a', which no column");
  o.tools = "a=Stylus,a=Other";
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ": ", "'a' given twice");
  o.columns.clear();
  o.tools = "a=Stylus";
  writeFile(path, "frame,x,y,z\n1,2,3,4\n");
  PIVOTAL_EXPECT_INPUT_ERROR(TableReader(path, o), path + ": ", "no line of the first 200 names x, y and z of a tool");
}

// The CLI: record the four-sensor log into a PLUS file with both tools, and
// the reference-relative pose; a header naming none of the columns is a clear
// error with exit 2.
TEST(LabTables, RecordReadsTheLabLog) {
  TempDir dir;
  const AuroraLog log = makeAuroraLog(30, 13);
  writeFile(dir.file("aurora.csv"), log.text);
  const test::CliRun r = test::runPivotal("record " + dir.file("aurora.csv") +
                                          " --format table --tools a=Stylus,d=Reference -o " + dir.file("out.igs.mha"));
  ASSERT_EQ(r.code, 0) << r.output;
  PlusSequenceReader plus(dir.file("out.igs.mha"));
  EXPECT_EQ(plus.tools(), (std::vector<std::string>{"StylusToTracker", "ReferenceToTracker"}));
  const auto frames = readAll(plus);
  ASSERT_EQ(frames.size(), 30u);
  EXPECT_NEAR(frames[29].timestamp_s - frames[0].timestamp_s, log.times[29], 1e-4);
  expectPose(frames[3].tools[0], log.rows[3][0], "recorded a");

  const test::CliRun no_rate = test::runPivotal(
      "record " + dir.file("aurora.csv") + " --format table --tools a=Stylus --rate 20 -o " + dir.file("r.igs.mha"));
  EXPECT_EQ(no_rate.code, 2) << no_rate.output;
  EXPECT_NE(no_rate.output.find("--rate applies to tables without a time column"), std::string::npos) << no_rate.output;
  const test::CliRun plus_rate =
      test::runPivotal("record " + dir.file("out.igs.mha") + " --rate 20 -o " + dir.file("p.igs.mha"));
  EXPECT_EQ(plus_rate.code, 2) << plus_rate.output;
  EXPECT_NE(plus_rate.output.find("--rate applies to pose tables only"), std::string::npos) << plus_rate.output;
}

// The demo pivot recording written as a lab's logger would (preamble, clock
// columns from 23:59:50 so that midnight falls inside, the pointer as sensor
// a, an absent sensor b, a still reference d): calibrating it gives the tip the
// PLUS recording gives, within the rounding of the log's 4 decimals, and
// `pivotal validate` accepts the same source in a run config.
std::string labLogOfDemoPivot(const std::string& plus_path) {
  PlusSequenceReader plus(plus_path);
  const std::vector<Frame> frames = readAll(plus);
  std::string text = "Test Date: 22/12/2026\r\n\r\nSample:,Hour,Minutes,Seconds,ms,";
  for (const char s : {'a', 'b', 'd'})
    for (const char* f : {"X", "Y", "Z", "qo", "qx", "qy", "qz"}) text += std::string(f) + s + ",";
  text += "\r\n";
  const double t0 = frames.front().timestamp_s;
  for (const Frame& f : frames) {
    const long ms = std::lround((23 * 3600 + 59 * 60 + 50 + f.timestamp_s - t0) * 1000.0) % (24L * 3600 * 1000);
    char head[80];
    std::snprintf(head, sizeof(head), "%ld, %ld, %ld, %ld, %ld,", f.index + 1, ms / 3600000, ms / 60000 % 60,
                  ms / 1000 % 60, ms % 1000);
    text += head;
    const Pose& pose = f.tools[0].tracker_from_tool;
    Eigen::Quaterniond q(pose.linear());
    char a[200];
    std::snprintf(a, sizeof(a), " %.4f, %.4f, %.4f, %.6f, %.6f, %.6f, %.6f,", pose.translation().x(),
                  pose.translation().y(), pose.translation().z(), q.w(), q.x(), q.y(), q.z());
    text += a;
    text += " 0, 0, 0, 0, 0, 0, 0, 100.0, 200.0, 300.0, 1, 0, 0, 0,\r\n";
  }
  return text;
}

TEST(LabTables, CalibratingTheLabLogGivesThePlusAnswer) {
  TempDir dir;
  const std::string demo = std::string(PIVOTAL_SOURCE_DIR) + "/testdata/pivot_demo.igs.mha";
  writeFile(dir.file("lab.csv"), labLogOfDemoPivot(demo));
  const test::CliRun ref = test::runPivotal("calibrate " + demo + " --tool Stylus -q -o " + dir.file("plus.json"));
  ASSERT_EQ(ref.code, 0) << ref.output;
  const test::CliRun lab = test::runPivotal("calibrate " + dir.file("lab.csv") +
                                            " --format table --tools a=Stylus,d=Reference --tool Stylus "
                                            "--reference Reference -o " +
                                            dir.file("lab.json"));
  ASSERT_EQ(lab.code, 0) << lab.output;
  EXPECT_NE(lab.output.find("columns from the header row (line 3), lines 1-3 skipped"), std::string::npos)
      << lab.output;
  const auto tip = [](const std::string& path) {
    const nlohmann::json j = nlohmann::json::parse(test::readFile(path));
    return Eigen::Vector3d(j["tip_offset_mm"][0], j["tip_offset_mm"][1], j["tip_offset_mm"][2]);
  };
  EXPECT_LT((tip(dir.file("lab.json")) - tip(dir.file("plus.json"))).norm(), 0.01);

  // The same source in a run config: validated, and a wrong header named at its pointer.
  nlohmann::json config = {
      {"study", "lab"},
      {"tool",
       {{"name", "Stylus"},
        {"calibration",
         {{"source", {{"path", dir.file("lab.csv")}, {"format", "table"}, {"tools", "a=Stylus,d=Reference"}}}}}}},
      {"reference", "Reference"},
      {"sessions",
       {{{"name", "s"},
         {"mode", "landmarks"},
         {"source", {{"path", dir.file("lab.csv")}, {"format", "table"}, {"tools", "a=Stylus,d=Reference"}}},
         {"landmarks", {{"labels", {"A"}}}}}}}};
  writeFile(dir.file("run.json"), config.dump());
  const test::CliRun ok = test::runPivotal("validate " + dir.file("run.json"));
  EXPECT_EQ(ok.code, 0) << ok.output;
  config["tool"]["calibration"]["source"] = {
      {"path", dir.file("lab.csv")}, {"format", "table"}, {"columns", "x,y,z,qw,qx,qy,qz"}, {"skip_lines", 1}};
  writeFile(dir.file("bad.json"), config.dump());
  const test::CliRun bad = test::runPivotal("validate " + dir.file("bad.json"));
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("/tool/calibration/source"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("expected 7 numbers"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace pivotal::io
