// `--serve` on the command line: what it refuses before a capture starts, and
// the state a live landmark capture sends to a page (a Beast WebSocket client
// standing in for the browser: tests/browser/ drives the real page).
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "cli_test_util.h"
#include "igtl_test_server.h"
#include "io_test_util.h"
#include "live_test_util.h"
#include "pivotal/io/web_server.h"
#include "test_util.h"
#include "web_test_client.h"

namespace pivotal::test {
namespace {

std::string readAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ServeCli, IsALiveOptionAndChecksItsAddressBeforeCapturing) {
  TempDir dir;
  const std::string tool = liveToolJson(dir);
  const std::string rec = std::string(PIVOTAL_SOURCE_DIR) + "/testdata/sweep_demo.igs.mha";
  CliRun r = runPivotal("digitize " + rec + " --tool-file " + tool + " --tool Stylus --mode sweep -o " +
                        dir.file("s.pcd") + " --serve 0");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--serve applies to a live igtl:// source only"), std::string::npos) << r.output;
  r = runPivotal("digitize igtl://127.0.0.1:1 --tool-file " + tool + " --tool Stylus --mode sweep -o " +
                 dir.file("s.pcd") + " --mesh " + dir.file("m.stl"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--mesh is the surface of the guidance (with --init) or of the page (with --serve)"),
            std::string::npos)
      << r.output;
  r = runPivotal("calibrate igtl://127.0.0.1:1 --tool Stylus -o " + dir.file("t.json") + " --serve 1.2.3:80");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--serve: '1.2.3:80'"), std::string::npos) << r.output;
  io::WebServerOptions o;
  o.listen = io::parsePublishAddress("127.0.0.1:0");
  const io::WebServer taken(o);
  r = runPivotal("calibrate igtl://127.0.0.1:1 --tool Stylus -o " + dir.file("t.json") + " --serve " +
                 std::to_string(taken.port()));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--serve: cannot listen on"), std::string::npos) << r.output;
}

TEST(LiveServe, APageGetsThePhaseToolsTipAndLandmarksOfALiveCapture) {
  TempDir dir;
  const Eigen::Vector3d points[3] = {{990.0, 40.0, -30.0}, {1040.0, 45.0, -25.0}, {1010.0, 90.0, -28.0}};
  std::vector<IgtlStep> script;
  for (int i = 0; i < 240; ++i) {
    IgtlStep s;
    s.pose = i % 90 < 60 ? pivotPose(i, points[i / 90]) : strokePose(i);
    s.timestamp_s = 1000.0 + 0.01 * i;
    s.at_us = 500000 + 10000 * static_cast<std::int64_t>(i);  // 100 Hz after 0.5 s
    script.push_back(s);
  }
  IgtlTestServer server(script, 0, 2000);
  const std::string log = dir.file("log.txt");
  const pid_t pid = spawnPivotal({"digitize",
                                  server.address(),
                                  "--tool",
                                  "Stylus",
                                  "--tool-file",
                                  liveToolJson(dir),
                                  "--mode",
                                  "landmarks",
                                  "--frame-ranges",
                                  "0:59,90:149,180:239",
                                  "--labels",
                                  "A,B,C",
                                  "--connect-timeout",
                                  "5",
                                  "--idle-timeout",
                                  "1",
                                  "-o",
                                  dir.file("l.json"),
                                  "--serve",
                                  "0"},
                                 log);
  ASSERT_GT(pid, 0);
  int port = 0;
  for (int k = 0; k < 500 && port == 0; ++k) {
    std::smatch m;
    const std::string text = readAll(log);
    if (std::regex_search(text, m, std::regex("page at http://127\\.0\\.0\\.1:(\\d+)/"))) port = std::stoi(m[1]);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GT(port, 0) << readAll(log);
  const auto page = openWs(port, "/ws", "http://" + hostOf(port));
  ASSERT_TRUE(page->open);
  const auto started = std::chrono::steady_clock::now();
  nlohmann::json last;
  int states = 0;
  bool tracked = false;
  std::size_t largest = 0;
  for (; states < 2000; ++states) {
    const std::optional<std::string> m = readMessage(*page);
    if (!m) break;
    largest = std::max(largest, m->size());
    last = nlohmann::json::parse(*m);
    EXPECT_EQ(last["phase"], "landmarks");
    if (last["tools"].contains("Stylus") && last["tools"]["Stylus"]["tracked"] == true) tracked = true;
    if (last["finished"] == true) break;
  }
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  EXPECT_EQ(waitExit(pid, 20), 0) << readAll(log);
  ASSERT_EQ(last["finished"], true) << last.dump();
  EXPECT_TRUE(tracked);
  EXPECT_LE(states, 30.0 * elapsed_s + 3.0);  // at most about 30 a second
  EXPECT_LT(largest, 64U * 1024U);
  ASSERT_TRUE(last["tip_mm"].is_array());
  EXPECT_LT((Eigen::Vector3d(last["tip_mm"][0], last["tip_mm"][1], last["tip_mm"][2]) - points[2]).norm(), 0.01);
  EXPECT_EQ(last["frame"], "tracker");
  const nlohmann::json file = readJsonFile(dir.file("l.json"))["landmarks"];
  ASSERT_EQ(last["landmarks"].size(), 3U);
  ASSERT_EQ(file.size(), 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(last["landmarks"][i]["label"], file[i]["label"]);
    for (std::size_t k = 0; k < 3; ++k)
      EXPECT_NEAR(last["landmarks"][i]["position_mm"][k].get<double>(), file[i]["position_mm"][k].get<double>(), 6e-4);
  }
  EXPECT_NEAR(last["calibration"]["tip_offset_mm"][2].get<double>(), kLiveTip.z(), 1e-9);
  EXPECT_FALSE(last.contains("guidance"));
}

}  // namespace
}  // namespace pivotal::test
