// NDI Track CSV exports (FORMATS.md): tool groups, scalar-first quaternions,
// missing tools and sentinels, both headers, and damaged files.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "io_test_util.h"
#include "pivotal/calibrate/tip_stream.h"
#include "pivotal/io/ndi_csv_reader.h"
#include "pivotal/io/open_source.h"
#include "pivotal/io/tool_stream.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::readAll;
using test::TempDir;
using test::writeFile;

const std::string kProbe = "Port 0x01: JJH Probe  s/n:3E4C880C";
const std::string kRef = "Port 0x02: Reference s/n:3E4C8811";
const std::string kHeader =
    "Tools,Port 0x01: JJH Probe  s/n:3E4C880C,Frame,Time [sec],Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,Markers,"
    "State,Tx,Ty,Tz,State,Tx,Ty,Tz";
const std::string kOldHeader = "Tools,Port 1,Frame,Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,Markers,State,Tx,Ty,Tz";
const std::string kSentinel = "-3.697314E28";

// A tool group as NDI Track writes it; the expected pose is what its printed
// digits mean.
struct Group {
  std::string text;
  Pose pose = Pose::Identity();
};

// The value NDI's printed digits stand for: 7 decimals (quaternions), 2 (mm).
double r7(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.7f", v);
  return std::strtod(buf, nullptr);
}
double r2(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return std::strtod(buf, nullptr);
}

Group okGroup(const std::string& label, long frame, const char* time, std::mt19937_64& rng, int markers,
              bool with_time = true) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Quaterniond q = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
  const double v[7] = {
      r7(q.w()), r7(q.x()), r7(q.y()), r7(q.z()), r2(300 * n(rng)), r2(300 * n(rng)), r2(-1500 + 50 * n(rng))};
  char buf[512];
  std::snprintf(buf, sizeof buf, "%s,%ld,%s%s1,OK,%.7f,%.7f,%.7f,%.7f,%.2f,%.2f,%.2f,0.1234,%d", label.c_str(), frame,
                with_time ? time : "", with_time ? "," : "", v[0], v[1], v[2], v[3], v[4], v[5], v[6], markers);
  Group g;
  g.text = buf;
  for (int m = 0; m < markers; ++m) g.text += m == 1 ? ",Off Angle,-39.58,10.20,-1480.03" : ",OK,-39.58,10.20,-1480.03";
  g.pose.linear() = Eigen::Quaterniond(v[0], v[1], v[2], v[3]).normalized().toRotationMatrix();
  g.pose.translation() = Eigen::Vector3d(v[4], v[5], v[6]);
  return g;
}

std::string missingGroup(const std::string& label, long frame, const char* time, const char* state = "Missing") {
  std::string s = label + "," + std::to_string(frame) + "," + time + ",0," + state;
  for (int k = 0; k < 7; ++k) s += "," + kSentinel;
  return s + ",0,3,Missing,,,,Missing,,,,Missing,,,";
}

void expectPoseNear(const Pose& a, const Pose& b, double tol) {
  EXPECT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), tol) << a.matrix() << "\nvs\n" << b.matrix();
}

TEST(NdiCsv, PoseNamesFromPortLabels) {
  EXPECT_EQ(ndiPoseName(kProbe), "JJHProbeToTracker");
  EXPECT_EQ(ndiPoseName("Port 1"), "Port01ToTracker");
  EXPECT_EQ(ndiPoseName("Port 0x0A"), "Port10ToTracker");
  EXPECT_EQ(ndiPoseName("Port 0x03: 8700339 s/n:34801403"), "8700339ToTracker");
  EXPECT_EQ(ndiPoseName("Port 12:  s/n:1"), "Port12ToTracker");
}

TEST(NdiCsv, TwoToolsWithMarkersAndEpochTimes) {
  TempDir dir;
  std::mt19937_64 rng(11);
  std::string text = kHeader + "\n";
  std::vector<Group> probe, ref;
  std::vector<double> times;
  for (long i = 0; i < 40; ++i) {
    char t[64];
    std::snprintf(t, sizeof t, "1778067471.%09ld", 318767388L + i * 16666667L);
    times.push_back(std::strtod(t, nullptr));
    probe.push_back(okGroup(kProbe, 650512279 + i, t, rng, 4));
    ref.push_back(okGroup(kRef, 650512279 + i, t, rng, i % 2 == 0 ? 3 : 0));
    text += "2," + probe.back().text + "," + ref.back().text + "\n";
  }
  writeFile(dir.file("track.csv"), text);
  NdiCsvReader reader(dir.file("track.csv"));
  ASSERT_EQ(reader.tools(), (std::vector<std::string>{"JJHProbeToTracker", "ReferenceToTracker"}));
  EXPECT_NE(reader.describe().find("Time [sec]"), std::string::npos) << reader.describe();
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 40u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].index, static_cast<std::int64_t>(i));
    EXPECT_EQ(frames[i].line, static_cast<std::int64_t>(i) + 2);
    EXPECT_EQ(frames[i].timestamp_s, times[i]);  // epoch seconds kept in double
    ASSERT_EQ(frames[i].tools[0].status, PoseStatus::kOk);
    ASSERT_EQ(frames[i].tools[1].status, PoseStatus::kOk);
    expectPoseNear(frames[i].tools[0].tracker_from_tool, probe[i].pose, 1e-12);
    expectPoseNear(frames[i].tools[1].tracker_from_tool, ref[i].pose, 1e-12);
  }
  EXPECT_TRUE(reader.warnings().empty());
}

TEST(NdiCsv, QuaternionIsScalarFirst) {
  // Q0 = cos 45°, Qz = sin 45°: 90° about z, so the sensor x axis lies along tracker y.
  TempDir dir;
  writeFile(dir.file("q.csv"),
            kHeader + "\n1," + kProbe + ",1,10.5,1,OK,0.7071068,0,0,0.7071068,1.5,-2.25,-1000,0.1,0\n");
  NdiCsvReader reader(dir.file("q.csv"));
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 1u);
  ASSERT_EQ(frames[0].tools[0].status, PoseStatus::kOk);
  const Pose& p = frames[0].tools[0].tracker_from_tool;
  EXPECT_LT((p.linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-7);
  EXPECT_EQ(p.translation(), Eigen::Vector3d(1.5, -2.25, -1000));
  EXPECT_EQ(frames[0].timestamp_s, 10.5);
}

TEST(NdiCsv, MissingToolsAndSentinelsAreInvalidFramesKept) {
  TempDir dir;
  std::mt19937_64 rng(12);
  std::string text = kHeader + "\n";
  text += "2," + okGroup(kProbe, 1, "1.0", rng, 3).text + "," + okGroup(kRef, 1, "1.0", rng, 3).text + "\n";
  text += "2," + missingGroup(kProbe, 2, "2.0") + "," + okGroup(kRef, 2, "2.0", rng, 3).text + "\n";
  text += "2," + okGroup(kProbe, 3, "3.0", rng, 3).text + "," + missingGroup(kRef, 3, "3.0", "Too Few Markers") + "\n";
  // The reference left out of the row altogether: missing, not an error.
  text += "1," + okGroup(kProbe, 4, "4.0", rng, 3).text + "\n";
  // Groups in another order, and a port the first row did not have.
  text += "3," + okGroup(kRef, 5, "5.0", rng, 3).text + "," + okGroup("Port 0x07: Extra", 5, "5.0", rng, 0).text + "," +
          okGroup(kProbe, 5, "5.0", rng, 1).text + "\n";
  text += "0\n";
  writeFile(dir.file("m.csv"), text);
  NdiCsvReader reader(dir.file("m.csv"));
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 6u);
  const auto status = [&](std::size_t f, std::size_t t) { return frames[f].tools[t].status; };
  EXPECT_EQ(status(0, 0), PoseStatus::kOk);
  EXPECT_EQ(status(1, 0), PoseStatus::kInvalid);
  EXPECT_EQ(status(1, 1), PoseStatus::kOk);
  EXPECT_EQ(status(2, 1), PoseStatus::kInvalid);
  EXPECT_EQ(status(3, 0), PoseStatus::kOk);
  EXPECT_EQ(status(3, 1), PoseStatus::kMissing);
  EXPECT_EQ(status(4, 0), PoseStatus::kOk);
  EXPECT_EQ(status(4, 1), PoseStatus::kOk);
  EXPECT_EQ(status(5, 0), PoseStatus::kMissing);
  EXPECT_EQ(frames[5].timestamp_s, 5.0);  // a row without tools keeps the time before it
  EXPECT_EQ(test::countStatus(frames, 0, PoseStatus::kInvalid), 1u);
  // Invalid poses never carry the sentinel numbers.
  EXPECT_TRUE(frames[1].tools[0].tracker_from_tool.matrix().isIdentity());
  const auto warnings = reader.warnings();
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("m.csv:6: port 'Port 0x07: Extra'"), std::string::npos) << warnings[0];
}

TEST(NdiCsv, OlderHeaderWithoutTimeUsesTheFrameNumber) {
  TempDir dir;
  std::mt19937_64 rng(13);
  const Group a = okGroup("Port 1", 700, "", rng, 1, false);
  const Group b = okGroup("Port 1", 702, "", rng, 1, false);
  writeFile(dir.file("old.csv"), kOldHeader + "\n1," + a.text + "\n1," + b.text + "\n");
  NdiCsvReader reader(dir.file("old.csv"));
  EXPECT_EQ(reader.tools(), std::vector<std::string>{"Port01ToTracker"});
  EXPECT_NE(reader.describe().find("no time column: time = NDI frame number"), std::string::npos);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].timestamp_s, 700.0);
  EXPECT_EQ(frames[1].timestamp_s, 702.0);
  expectPoseNear(frames[1].tools[0].tracker_from_tool, b.pose, 1e-12);
}

TEST(NdiCsv, CrlfBomAndATruncatedLastLine) {
  TempDir dir;
  std::mt19937_64 rng(14);
  std::string text = "\xEF\xBB\xBF" + kHeader + "\r\n";
  std::vector<Group> g;
  for (long i = 0; i < 3; ++i) {
    g.push_back(okGroup(kProbe, i, "7.25", rng, 2));
    text += "1," + g.back().text + "\r\n";
  }
  const std::string cut = "1," + okGroup(kProbe, 9, "8.0", rng, 2).text;
  writeFile(dir.file("cut.csv"), text + cut.substr(0, cut.size() / 2));
  NdiCsvReader reader(dir.file("cut.csv"));
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 3u);
  expectPoseNear(frames[2].tools[0].tracker_from_tool, g[2].pose, 1e-12);
  const auto warnings = reader.warnings();
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("cut.csv:5: the last line was cut off"), std::string::npos) << warnings[0];

  // A complete last line without a newline is an ordinary last row.
  writeFile(dir.file("whole.csv"), text + cut);
  NdiCsvReader whole(dir.file("whole.csv"));
  EXPECT_EQ(readAll(whole).size(), 4u);
  EXPECT_TRUE(whole.warnings().empty());
}

TEST(NdiCsv, BadInputNamesFileAndLine) {
  TempDir dir;
  std::mt19937_64 rng(15);
  const std::string row = "1," + okGroup(kProbe, 1, "1.0", rng, 1).text + "\n";
  const auto fails = [&](const std::string& name, const std::string& content, const std::string& where,
                         const std::string& what) {
    writeFile(dir.file(name), content);
    PIVOTAL_EXPECT_INPUT_ERROR(
        {
          NdiCsvReader r(dir.file(name));
          readAll(r);
        },
        dir.file(name) + where, what);
  };
  std::string bad_q = row;
  bad_q.replace(bad_q.find(",OK,") + 4, 9, "0.5x");
  fails("q.csv", kHeader + "\n" + row + bad_q, ":3: ", "column 7: '0.5x");
  fails("count.csv", kHeader + "\n" + row + "x," + row.substr(2), ":3: ", "tool count 'x'");
  fails("huge.csv", kHeader + "\n99999999999," + row.substr(2), ":2: ", "tool count");
  fails("short.csv", kHeader + "\n2," + row.substr(2), ":2: ", "row ends inside a tool group");
  fails("markers.csv", kHeader + "\n" + row.substr(0, row.size() - 1) + ",9\n", ":2: ", "after the last of 1");
  fails("label.csv", kHeader + "\n1,Probe" + row.substr(row.find(',', 2)), ":2: ", "expected a port label");
  fails("euler.csv", "Tools,Port 1,Frame,Face,State,Rx,Ry,Rz,Tx,Ty,Tz,Error,Markers\n", ":1: ", "Euler");
  fails("header.csv", "Tool,Port 1,Frame\n", ":1: ", "header line");
  fails("twice.csv", kHeader + "\n2," + row.substr(2, row.size() - 3) + "," + row.substr(2), ":2: ", "appears twice");
  fails("empty.csv", "", ": ", "empty file");
}

TEST(NdiCsv, OpenSourcePicksNdiByTheFirstLine) {
  TempDir dir;
  std::mt19937_64 rng(16);
  writeFile(dir.file("export.csv"), kHeader + "\n1," + okGroup(kProbe, 1, "1.0", rng, 0).text + "\n");
  SourceSpec spec;
  spec.path = dir.file("export.csv");
  std::string picked;
  auto source = openSource(spec, &picked);
  EXPECT_EQ(picked, "NDI Track CSV export (first line Tools,...)");
  EXPECT_EQ(source->tools(), std::vector<std::string>{"JJHProbeToTracker"});
  spec.format = io::SourceFormat::kNdi;
  EXPECT_EQ(readAll(*openSource(spec)).size(), 1u);
  spec.units = io::LengthUnit::kInch;
  PIVOTAL_EXPECT_INPUT_ERROR(openSource(spec), dir.file("export.csv") + ": ", "tables only");
}

TEST(NdiCsv, SameToolNameOnTwoPortsIsToldApartByPort) {
  TempDir dir;
  std::mt19937_64 rng(17);
  writeFile(dir.file("two.csv"), kHeader + "\n2," + okGroup("Port 0x01: Probe", 1, "1.0", rng, 0).text + "," +
                                     okGroup("Port 0x02: Probe", 1, "1.0", rng, 0).text + "\n");
  NdiCsvReader reader(dir.file("two.csv"));
  EXPECT_EQ(reader.tools(), (std::vector<std::string>{"ProbeToTracker", "ProbePort02ToTracker"}));
}

}  // namespace
}  // namespace pivotal::io

namespace pivotal::io {
namespace {

// `frames` rows of the probe and the reference into `path`.
void writeTwoTools(const std::string& path, long frames, std::uint64_t seed, std::vector<Group>& probe,
                   std::vector<Group>& ref) {
  std::mt19937_64 rng(seed);
  std::string text = kHeader + "\n";
  for (long i = 0; i < frames; ++i) {
    probe.push_back(okGroup(kProbe, 100 + i, "1778067471.5", rng, 0));
    ref.push_back(okGroup(kRef, 100 + i, "1778067471.5", rng, 0));
    text += "2," + probe.back().text + "," + ref.back().text + "\n";
  }
  writeFile(path, text);
}

TEST(NdiCsv, ToolsArePickedByPortOrByName) {
  test::TempDir dir;
  std::vector<Group> probe, ref;
  writeTwoTools(dir.file("track.csv"), 5, 3, probe, ref);
  for (const std::string name : {"Port02", "0x02", "Port 0x02", "2", "Reference", "ReferenceToTracker"}) {
    ToolStream stream(std::make_unique<NdiCsvReader>(dir.file("track.csv")), name);
    EXPECT_EQ(stream.toolPoseName(), "ReferenceToTracker") << name;
    TrackedPose pose;
    ASSERT_TRUE(stream.next(pose)) << name;
    expectPoseNear(pose.pose, ref[0].pose, 1e-12);
  }
  ToolStream first(std::make_unique<NdiCsvReader>(dir.file("track.csv")), "Port01");
  EXPECT_EQ(first.toolPoseName(), "JJHProbeToTracker");
  EXPECT_THROW(ToolStream(std::make_unique<NdiCsvReader>(dir.file("track.csv")), "Port03"), InputError);
}

// Digitizing resolves tools as calibration does: NDI ports name the pointer
// and the reference too.
TEST(NdiCsv, DigitizingPicksToolAndReferenceByPort) {
  test::TempDir dir;
  std::vector<Group> probe, ref;
  writeTwoTools(dir.file("track.csv"), 3, 4, probe, ref);
  for (const std::string tool : {"Port01", "0x01", "JJHProbe"}) {
    pipeline::TipStream stream(std::make_unique<NdiCsvReader>(dir.file("track.csv")), tool, "Port02", {});
    EXPECT_EQ(stream.toolPoseName(), "JJHProbeToReference") << tool;
    EXPECT_EQ(stream.frameName(), "Reference") << tool;
    pipeline::PairedPose p;
    for (std::size_t i = 0; i < 3; ++i) {
      ASSERT_TRUE(stream.next(p)) << tool;
      ASSERT_EQ(p.status, PoseStatus::kOk);
      expectPoseNear(p.frame_from_tool, Pose(ref[i].pose.inverse() * probe[i].pose), 1e-9);
    }
  }
  pipeline::TipStream alone(std::make_unique<NdiCsvReader>(dir.file("track.csv")), "2", "", {});
  EXPECT_EQ(alone.toolPoseName(), "ReferenceToTracker");
  EXPECT_THROW(pipeline::TipStream(std::make_unique<NdiCsvReader>(dir.file("track.csv")), "Port03", "", {}),
               InputError);
}

}  // namespace
}  // namespace pivotal::io
