// `pivotal digitize igtl://...` against the test server: the poses sent are
// the points on disk, outputs are rewritten as the capture goes (complete
// whenever they exist), and a lost server or a Ctrl-C keeps what was captured
// with the exit code DESIGN.md gives.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "cli_test_util.h"
#include "igtl_test_server.h"
#include "io_test_util.h"
#include "live_test_util.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/markups_io.h"
#include "pivotal/io/tool_file.h"
#include "test_util.h"

namespace pivotal::test {
namespace {

const Eigen::Vector3d& kTip = kLiveTip;
constexpr double kPointTol = 2e-3;  // float32 on the wire and in the PCD, coordinates ~1000 mm

std::string toolJson(const TempDir& dir) { return liveToolJson(dir); }

std::vector<IgtlStep> stroke(int n, std::int64_t period_us = 0) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < n; ++i) {
    IgtlStep s;
    s.device = "StylusToTracker";
    s.pose = strokePose(i);
    s.timestamp_s = 1000.0 + 0.01 * i;
    s.at_us = period_us * i;
    script.push_back(s);
  }
  return script;
}

void expectStroke(const std::vector<io::CloudPoint>& points, std::size_t n) {
  ASSERT_EQ(points.size(), n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d truth = strokePose(static_cast<int>(i)) * kTip;
    EXPECT_LT((points[i].position_mm - truth).norm(), kPointTol) << i;
    EXPECT_EQ(points[i].frame, static_cast<std::int64_t>(i));
  }
}

std::string live(const IgtlTestServer& server, const std::string& tool_file, const std::string& mode) {
  return "digitize " + server.address() + " --tool Stylus --tool-file " + tool_file + " --mode " + mode +
         " --connect-timeout 5 --idle-timeout 1 ";
}

TEST(LiveDigitize, SweepWritesEveryPoseSent) {
  TempDir dir;
  IgtlTestServer server(stroke(50), 0, 3000);
  const CliRun r = runPivotal(live(server, toolJson(dir), "sweep") + "-o " + dir.file("s.pcd") + " -o " +
                              dir.file("s.ply") + " --report " + dir.file("report.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("stopped (idle timeout)"), std::string::npos) << r.output;
  expectStroke(io::readCloud(dir.file("s.pcd")), 50);
  expectStroke(io::readCloud(dir.file("s.ply")), 50);
  const nlohmann::json report = readJsonFile(dir.file("report.json"));
  EXPECT_EQ(report.dump().find("\"frames\":50") != std::string::npos, true) << report.dump();
}

TEST(LiveDigitize, LandmarksFromFrameRanges) {
  TempDir dir;
  const Eigen::Vector3d a(990.0, 40.0, -30.0), b(1010.0, 45.0, -25.0);
  std::vector<IgtlStep> script;
  for (int i = 0; i < 50; ++i) {
    IgtlStep s;
    s.pose = i < 20 ? pivotPose(i, a) : i < 30 ? strokePose(i) : pivotPose(i, b);
    s.timestamp_s = 1000.0 + 0.05 * i;
    script.push_back(s);
  }
  IgtlTestServer server(script, 0, 3000);
  const CliRun r = runPivotal(live(server, toolJson(dir), "landmarks") + "--frame-ranges 0:19,30:49 --labels A,B -o " +
                              dir.file("l.mrk.json") + " -o " + dir.file("l.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const io::MarkupSet set = io::readMarkups(dir.file("l.mrk.json"));
  ASSERT_EQ(set.points.size(), 2u);
  EXPECT_EQ(set.points[0].label, "A");
  EXPECT_EQ(set.points[1].label, "B");
  EXPECT_LT((set.points[0].position_mm - a).norm(), kPointTol);
  EXPECT_LT((set.points[1].position_mm - b).norm(), kPointTol);
  const nlohmann::json j = readJsonFile(dir.file("l.json"));
  ASSERT_EQ(j.at("landmarks").size(), 2u);
  EXPECT_EQ(j.at("landmarks").at(1).at("frame_count"), 20);
}

// A device nobody asked for whose name is not UTF-8 (a Latin-1 byte from an
// old tracker's configuration) never stops a capture: every pose of the
// pointer is kept, and the files and the report are still written.
TEST(LiveDigitize, ADeviceNamedInLatin1NobodyAskedForIsIgnored) {
  TempDir dir;
  std::vector<IgtlStep> script;
  for (const IgtlStep& s : stroke(30)) {
    script.push_back(s);
    IgtlStep other = s;
    other.device = "Cam\xe9ra\xffToTracker";
    script.push_back(other);
  }
  IgtlTestServer server(script, 0, 3000);
  const CliRun r = runPivotal(live(server, toolJson(dir), "sweep") + "-o " + dir.file("s.pcd") + " --report " +
                              dir.file("report.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  expectStroke(io::readCloud(dir.file("s.pcd")), 30);
  EXPECT_NO_THROW(readJsonFile(dir.file("report.json")));
  // Recorded: the pointer's frames, every one.
  IgtlTestServer again(script, 0, 3000);
  const CliRun rec = runPivotal("record " + again.address() +
                                " --tool Stylus --connect-timeout 5 --idle-timeout 1 -o " + dir.file("r.igs.mha"));
  ASSERT_EQ(rec.code, 0) << rec.output;
  const CliRun back = runPivotal("digitize " + dir.file("r.igs.mha") + " --tool Stylus --tool-file " + toolJson(dir) +
                                 " --mode sweep -q -o " + dir.file("r.pcd"));
  ASSERT_EQ(back.code, 0) << back.output;
  expectStroke(io::readCloud(dir.file("r.pcd")), 30);
  // Calibrated live: the pivoting pointer's calibration is not lost.
  std::vector<IgtlStep> pivot;
  for (int i = 0; i < 80; ++i) {
    IgtlStep st;
    st.pose = pivotPose(i, Eigen::Vector3d(990.0, 40.0, -30.0));
    st.timestamp_s = 1000.0 + 0.05 * i;
    pivot.push_back(st);
    st.device = "Cam\xe9ra\xffToTracker";
    pivot.push_back(st);
  }
  IgtlTestServer calib(pivot, 0, 3000);
  const CliRun c = runPivotal("calibrate " + calib.address() + " --tool Stylus --connect-timeout 5 --idle-timeout 1 " +
                              "--target-samples 20 -o " + dir.file("t.json") + " --record " + dir.file("c.igs.mha"));
  EXPECT_EQ(c.signal, 0) << c.output;
  ASSERT_NE(c.code, 2) << c.output;
  EXPECT_LT((io::readToolFile(dir.file("t.json")).tip_offset_mm - kTip).norm(), 0.1) << c.output;
}

TEST(LiveDigitize, LostServerKeepsThePointsAndExitsOne) {
  TempDir dir;
  std::unique_ptr<IgtlTestServer> server = std::make_unique<IgtlTestServer>(stroke(40), 0, 0);
  const std::string args = "digitize " + server->address() + " --tool Stylus --tool-file " + toolJson(dir) +
                           " --mode sweep --connect-timeout 5 --reconnect-timeout 0.5 -o " + dir.file("s.pcd");
  const CliRun r = runPivotal(args);  // the server closes after its script and stops listening
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("stopped (server lost)"), std::string::npos) << r.output;
  expectStroke(io::readCloud(dir.file("s.pcd")), 40);
}

TEST(LiveDigitize, OutputsAreCompleteWheneverTheyExistDuringTheCapture) {
  TempDir dir;
  const int n = 300;
  IgtlTestServer server(stroke(n, 10000), 0, 2000);  // 100 Hz for 3 s
  const std::string out = dir.file("s.pcd");
  const pid_t pid = spawnPivotal({"digitize", server.address(), "--tool", "Stylus", "--tool-file", toolJson(dir),
                                  "--mode", "sweep", "--connect-timeout", "5", "--idle-timeout", "1", "-o", out},
                                 dir.file("log.txt"));
  ASSERT_GT(pid, 0);
  std::size_t reads = 0, partial = 0;
  int code = -2;
  while (true) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      break;
    }
    if (std::filesystem::exists(out)) {
      const std::vector<io::CloudPoint> points = io::readCloud(out);  // throws if ever incomplete
      ++reads;
      if (!points.empty() && points.size() < static_cast<std::size_t>(n)) ++partial;
      for (std::size_t i = 0; i < points.size(); ++i)
        ASSERT_LT((points[i].position_mm - strokePose(static_cast<int>(i)) * kTip).norm(), kPointTol);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(code, 0) << readFile(dir.file("log.txt"));
  EXPECT_GT(reads, 0u);
  EXPECT_GT(partial, 0u) << "no partial cloud was ever on disk: not flushed while capturing";
  expectStroke(io::readCloud(out), static_cast<std::size_t>(n));
}

struct Interrupted {
  int code = -1;
  std::string log;
  std::vector<io::CloudPoint> points;
  nlohmann::json report;
};

// A paced stream of 400 poses (200 Hz); the test hook raises `signals` once 100 are in.
Interrupted interruptAt100(const std::string& signals) {
  TempDir dir;
  IgtlTestServer server(stroke(400, 5000), 0, 0);
  const pid_t pid =
      spawnPivotal({"digitize", server.address(), "--tool", "Stylus", "--tool-file", toolJson(dir), "--mode", "sweep",
                    "--connect-timeout", "5", "-o", dir.file("s.pcd"), "--report", dir.file("report.json")},
                   dir.file("log.txt"), {"PIVOTAL_TEST_RAISE_AFTER_FRAMES=100", "PIVOTAL_TEST_RAISE=" + signals});
  Interrupted r;
  if (pid <= 0) return r;
  r.code = waitExit(pid, 20.0);
  r.log = readFile(dir.file("log.txt"));
  if (std::filesystem::exists(dir.file("s.pcd"))) r.points = io::readCloud(dir.file("s.pcd"));
  if (std::filesystem::exists(dir.file("report.json"))) r.report = readJsonFile(dir.file("report.json"));
  return r;
}

TEST(LiveDigitize, FirstCtrlCFinishesWithCompleteOutputs) {
  const Interrupted r = interruptAt100("INT");
  EXPECT_EQ(r.code, 0) << r.log;
  EXPECT_NE(r.log.find("stopped (stopped)"), std::string::npos) << r.log;
  expectStroke(r.points, 100);
  EXPECT_TRUE(r.report.is_object()) << r.log;
}

TEST(LiveDigitize, SecondCtrlCAbortsWith130AfterWriting) {
  const Interrupted r = interruptAt100("INT,INT");
  EXPECT_EQ(r.code, 130) << r.log;
  expectStroke(r.points, 100);
  EXPECT_TRUE(r.report.is_object()) << r.log;
}

TEST(LiveDigitize, SigtermAbortsWith143AfterWriting) {
  const Interrupted r = interruptAt100("TERM");
  EXPECT_EQ(r.code, 143) << r.log;
  expectStroke(r.points, 100);
}

// Issue 18, class 6: a stream of nothing but bad CRCs is an error (exit 2,
// no outputs); a server that trickles after points keeps them (exit 1).
TEST(LiveDigitize, CorruptOrTricklingServerIsAnError) {
  TempDir dir;
  {
    IgtlStep bad;
    bad.kind = IgtlStep::kBadCrc;
    IgtlTestServer server(std::vector<IgtlStep>(30, bad), 0, 3000);
    const CliRun r = runPivotal(live(server, toolJson(dir), "sweep") + "-o " + dir.file("crc.pcd"));
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(server.address() + ": every message"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("crc.pcd")));
  }
  std::vector<IgtlStep> script = stroke(40);
  IgtlStep trickle;
  trickle.kind = IgtlStep::kTrickle;
  trickle.pause_ms = 150;
  script.push_back(trickle);
  IgtlTestServer server(script, 0, 0);
  const CliRun r = runPivotal(live(server, toolJson(dir), "sweep") + "-o " + dir.file("s.pcd"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("stopped (server too slow)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("error: " + server.address() + ": a message was not complete"), std::string::npos)
      << r.output;
  expectStroke(io::readCloud(dir.file("s.pcd")), 40);
}

TEST(LiveDigitize, LiveOptionsAreRefusedForFiles) {
  TempDir dir;
  const CliRun r = runPivotal("digitize " + std::string(PIVOTAL_SOURCE_DIR) +
                              "/testdata/pivot_demo.igs.mha --tool Stylus --tool-file " + toolJson(dir) +
                              " --mode sweep --reconnect-timeout 2 -o " + dir.file("s.pcd"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--reconnect-timeout applies to a live igtl:// source only"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace pivotal::test
