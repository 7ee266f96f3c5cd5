// The live OpenIGTLink source against a real server (tests/igtl_test_server.h)
// on 127.0.0.1: exact frames, reconnection, malformed messages, idle servers,
// late servers, pairing of two tools, TDATA and QTDATA.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

#include "igtl_test_server.h"
#include "io_test_util.h"
#include "pivotal/io/igtl_source.h"
#include "pivotal/io/open_source.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::test {
namespace {

using io::IgtlOptions;
using io::IgtlSource;

// float32 on the wire: rotations to ~1e-7, translations of ~1000 mm to ~6e-5 mm.
constexpr double kRotationTol = 1e-6;
constexpr double kTranslationTol = 2e-4;
constexpr double kTimeTol = 1e-6;  // the header's 32-bit fraction of a second

IgtlStep transform(int i, const std::string& device = "StylusToTracker", double t0 = 1000.0) {
  IgtlStep s;
  s.device = device;
  s.pose = testPose(i);
  s.timestamp_s = t0 + 0.01 * i;
  return s;
}

IgtlStep step(IgtlStep::Kind kind) {
  IgtlStep s;
  s.kind = kind;
  return s;
}

IgtlOptions options(const IgtlTestServer& server, std::vector<std::string> tools = {"Stylus"}) {
  IgtlOptions o;
  o.port = server.port();
  o.tools = std::move(tools);
  o.connect_timeout_s = 5.0;
  o.reconnect_timeout_s = 5.0;
  o.idle_timeout_s = 0.5;  // every test ends by itself once the script is done
  return o;
}

void expectPose(const io::ToolSample& s, const Pose& truth, const std::string& what) {
  ASSERT_EQ(s.status, PoseStatus::kOk) << what;
  EXPECT_LT((s.tracker_from_tool.linear() - truth.linear()).cwiseAbs().maxCoeff(), kRotationTol) << what;
  EXPECT_LT((s.tracker_from_tool.translation() - truth.translation()).cwiseAbs().maxCoeff(), kTranslationTol) << what;
}

// Frames 0..n-1 of the stream must be poses `first`.. of testPose, in order.
void expectSequence(const std::vector<io::Frame>& frames, const std::vector<int>& ids) {
  ASSERT_EQ(frames.size(), ids.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].index, static_cast<std::int64_t>(k));
    EXPECT_NEAR(frames[k].timestamp_s, 1000.0 + 0.01 * ids[k], kTimeTol);
    expectPose(frames[k].tools.at(0), testPose(ids[k]), "frame " + std::to_string(k));
  }
}

std::vector<int> range(int from, int to) {
  std::vector<int> ids;
  for (int i = from; i < to; ++i) ids.push_back(i);
  return ids;
}

TEST(IgtlSource, FramesEqualTheSequenceSent) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 60; ++i) script.push_back(transform(i));
  IgtlTestServer server(script);
  IgtlSource source(options(server));
  EXPECT_EQ(source.tools(), std::vector<std::string>{"StylusToTracker"});
  const auto frames = readAll(source);
  expectSequence(frames, range(0, 60));
  EXPECT_EQ(source.endReason(), "idle timeout");
  EXPECT_EQ(source.counts().messages, 60);
  server.join();
  const auto sent = server.received();
  ASSERT_EQ(sent.size(), 2u);
  EXPECT_EQ(sent[0], "STT_TDATA");
  EXPECT_EQ(sent[1], "STT_QTDATA");
}

// DESIGN.md, "Naming tools": `--tool Stylus` finds a device that only ever
// sends StylusToReference, and the pose is named after it.
TEST(IgtlSource, BareToolNameFindsADeviceSendingToolToReference) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 30; ++i) script.push_back(transform(i, i % 3 == 0 ? "ReferenceToTracker" : "StylusToReference"));
  IgtlTestServer server(script);
  IgtlSource source(options(server));
  EXPECT_EQ(source.tools(), std::vector<std::string>{"StylusToReference"});
  std::vector<int> ids;
  for (int i = 0; i < 30; ++i)
    if (i % 3 != 0) ids.push_back(i);
  expectSequence(readAll(source), ids);
  // Through the CLI's path: calibration and digitizing resolve `Stylus` to it.
  IgtlTestServer again(script);
  io::SourceSpec spec;
  spec.path = again.address();
  spec.live_tools = {"Stylus"};
  spec.idle_timeout_s = 0.5;
  io::ToolStream stream(io::openSource(spec), "Stylus");
  EXPECT_EQ(stream.toolPoseName(), "StylusToReference");
  io::TrackedPose p;
  int n = 0;
  while (stream.next(p)) ++n;
  EXPECT_EQ(n, 20);
}

TEST(IgtlSource, BareToolNamePrefersToolToTrackerWhenThatComesFirst) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 10; ++i) script.push_back(transform(i, "StylusToTracker"));
  for (int i = 10; i < 20; ++i) script.push_back(transform(i, "StylusToReference"));  // a different frame: not mixed in
  IgtlTestServer server(script);
  IgtlSource source(options(server));
  EXPECT_EQ(source.tools(), std::vector<std::string>{"StylusToTracker"});
  expectSequence(readAll(source), range(0, 10));
}

TEST(IgtlSource, ReconnectsAfterTheServerDropsTheConnection) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 20; ++i) script.push_back(transform(i));
  script.push_back(step(IgtlStep::kReaccept));
  for (int i = 20; i < 40; ++i) script.push_back(transform(i));
  IgtlTestServer server(script);
  IgtlSource source(options(server));
  expectSequence(readAll(source), range(0, 40));
  EXPECT_EQ(source.counts().reconnects, 1);
  EXPECT_EQ(server.connections(), 2);
  bool reported = false;
  for (const auto& w : source.warnings()) reported = reported || w.find("reconnected after a gap") != std::string::npos;
  EXPECT_TRUE(reported);
}

TEST(IgtlSource, SkipsMalformedMessagesAndCountsThem) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 10; ++i) script.push_back(transform(i));
  script.push_back(step(IgtlStep::kBadCrc));
  script.push_back(transform(10));
  script.push_back(step(IgtlStep::kUnknownType));
  script.push_back(transform(11));
  script.push_back(step(IgtlStep::kBadSize));
  script.push_back(transform(12));
  script.push_back(step(IgtlStep::kHugeBody));  // the client must drop the connection to resync
  script.push_back(step(IgtlStep::kReaccept));
  for (int i = 13; i < 20; ++i) script.push_back(transform(i));
  IgtlTestServer server(script);
  IgtlSource source(options(server));
  expectSequence(readAll(source), range(0, 20));
  const io::IgtlCounts& c = source.counts();
  EXPECT_EQ(c.bad_crc, 1);
  EXPECT_EQ(c.unknown_type, 1);
  EXPECT_EQ(c.bad_size, 2);  // a 40-byte TRANSFORM, and the body near 2^63
  EXPECT_EQ(c.reconnects, 1);
  EXPECT_EQ(c.messages, 20 + 4);
}

// The source over `script` ends at an idle timeout of `idle_s` after the
// frames 0..frames-1; returns its counts.
io::IgtlCounts expectIdleEnd(const std::vector<IgtlStep>& script, double idle_s, int frames) {
  IgtlTestServer server(script, 0, 0);
  IgtlOptions o = options(server);
  o.idle_timeout_s = idle_s;
  IgtlSource source(o);
  expectSequence(readAll(source), range(0, frames));
  EXPECT_EQ(source.endReason(), "idle timeout");
  return source.counts();
}

TEST(IgtlSource, ServerThatStopsAnsweringEndsAtTheIdleTimeout) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 10; ++i) script.push_back(transform(i));
  IgtlStep pause = step(IgtlStep::kPause);
  pause.pause_ms = 3000;  // connection open, nothing sent
  script.push_back(pause);
  EXPECT_EQ(expectIdleEnd(script, 0.4, 10).reconnects, 0);
}

// Issue 18, class 6: a server that sends one byte every 150 ms never
// completes a message; each message is timed from its first byte, so the
// server is dropped with an error naming the address and what came.
TEST(IgtlSource, ServerThatTricklesBytesIsDroppedNamingWhatItSent) {
  IgtlStep trickle = step(IgtlStep::kTrickle);
  trickle.pause_ms = 150;
  IgtlTestServer server({trickle}, 0, 0);
  IgtlOptions o = options(server, {"StylusToTracker"});
  o.idle_timeout_s = 0.5;  // shorter than the deadline: the trickle must not reset it either
  IgtlSource source(o);
  const auto start = std::chrono::steady_clock::now();
  io::Frame frame;
  PIVOTAL_EXPECT_INPUT_ERROR(source.next(frame), server.address(), "bytes of a message header received");
  std::printf("trickling server dropped after %.2f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  server.join();  // the server saw the connection go (its next byte failed)
  EXPECT_EQ(server.sent(), 0u);
}

TEST(IgtlSource, ServerThatTricklesAfterFramesEndsTheStreamWithAFailure) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 10; ++i) script.push_back(transform(i));
  IgtlStep trickle = step(IgtlStep::kTrickle);
  trickle.pause_ms = 150;
  script.push_back(trickle);
  IgtlTestServer server(script, 0, 0);
  IgtlOptions o = options(server);
  o.idle_timeout_s = 0.0;  // no idle timeout at all: the deadline alone ends it
  IgtlSource source(o);
  expectSequence(readAll(source), range(0, 10));
  EXPECT_EQ(source.endReason(), "server too slow");
  EXPECT_EQ(source.failure().rfind(server.address(), 0), 0u) << source.failure();
  EXPECT_NE(source.failure().find("not complete"), std::string::npos) << source.failure();
  EXPECT_EQ(source.counts().reconnects, 0);
}

// A stream whose every message fails its CRC is an error, not an empty
// capture: when it goes quiet, and after a run of them while it goes on.
TEST(IgtlSource, StreamWhoseEveryMessageFailsItsCrcIsAnError) {
  {
    IgtlTestServer server(std::vector<IgtlStep>(20, step(IgtlStep::kBadCrc)));
    IgtlSource source(options(server, {"StylusToTracker"}));
    io::Frame frame;
    PIVOTAL_EXPECT_INPUT_ERROR(source.next(frame), server.address(), "failed its CRC check (20 of 20 messages");
  }
  {
    IgtlTestServer server(std::vector<IgtlStep>(200, step(IgtlStep::kBadCrc)), 0, 3000);
    IgtlOptions o = options(server);  // bare name: the constructor waits for the first message
    o.idle_timeout_s = 0.0;           // never idle: the run of bad messages ends it
    PIVOTAL_EXPECT_INPUT_ERROR(IgtlSource source(o), server.address(), "failed its CRC check (50 of 50 messages");
  }
}

TEST(IgtlSource, SomeBadCrcsKeepTheGoodMessagesAndCountTheBad) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 30; ++i) {
    script.push_back(transform(i));
    if (i % 3 == 0) script.push_back(step(IgtlStep::kBadCrc));
  }
  IgtlTestServer server(script);
  IgtlSource source(options(server));
  expectSequence(readAll(source), range(0, 30));
  EXPECT_EQ(source.counts().bad_crc, 10);
  EXPECT_TRUE(source.failure().empty()) << source.failure();
  bool counted = false;
  for (const auto& w : source.warnings()) counted = counted || w.find("bad CRC 10") != std::string::npos;
  EXPECT_TRUE(counted);
}

// Idle means no complete message for a carried tool: a server that only
// sends other message types keeps no capture alive.
TEST(IgtlSource, MessagesOfOtherTypesDoNotHoldOffTheIdleTimeout) {
  std::vector<IgtlStep> script = {transform(0)};
  for (int i = 0; i < 100; ++i) {
    IgtlStep s = step(IgtlStep::kUnknownType);
    s.at_us = 30000 * (i + 1);  // every 30 ms for 3 s
    script.push_back(s);
  }
  EXPECT_LT(expectIdleEnd(script, 0.5, 1).unknown_type, 100);  // ended before the server did
}

TEST(IgtlSource, RetriesAServerThatIsNotUpYet) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 5; ++i) script.push_back(transform(i));
  IgtlTestServer server(script, 400);
  IgtlSource source(options(server));
  expectSequence(readAll(source), range(0, 5));
}

// The idle timeout and the duration count from the connection: a tracker
// that starts after both have passed is waited for (up to the connect
// timeout), not given up on at once.
TEST(IgtlSource, ATrackerThatStartsLateIsNotIdle) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 5; ++i) script.push_back(transform(i));
  IgtlTestServer server(script, 900);
  IgtlOptions o = options(server);
  o.idle_timeout_s = 0.3;
  o.duration_s = 0.6;
  IgtlSource source(o);
  expectSequence(readAll(source), range(0, 5));
}

TEST(IgtlSource, NoServerIsAnInputErrorNamingTheAddress) {
  IgtlOptions o;
  o.port = unusedPort();
  o.tools = {"Stylus"};
  o.connect_timeout_s = 0.3;
  const std::string address = "igtl://127.0.0.1:" + std::to_string(o.port);
  PIVOTAL_EXPECT_INPUT_ERROR(IgtlSource source(o), address, "no OpenIGTLink server answers");
  o.tools.clear();
  PIVOTAL_EXPECT_INPUT_ERROR(IgtlSource source(o), address, "name the tool");
}

TEST(IgtlSource, PairsTwoToolsByTimestampAndMarksStaleOnes) {
  std::vector<IgtlStep> script;
  script.push_back(transform(0));                        // no reference seen yet: missing
  script.push_back(transform(1, "ReferenceToTracker"));  // t = 1000.01
  script.push_back(transform(2));                        // 10 ms after the reference: paired
  script.push_back(transform(30));                       // 290 ms after: stale
  IgtlTestServer server(script);
  IgtlOptions o = options(server, {"Stylus", "Reference"});
  o.max_skew_ms = 50.0;
  IgtlSource source(o);
  EXPECT_EQ(source.tools(), (std::vector<std::string>{"StylusToTracker", "ReferenceToTracker"}));
  const auto frames = readAll(source);
  ASSERT_EQ(frames.size(), 3u);  // one per primary message
  EXPECT_EQ(frames[0].tools[1].status, PoseStatus::kMissing);
  expectPose(frames[1].tools[1], testPose(1), "paired reference");
  EXPECT_EQ(frames[2].tools[1].status, PoseStatus::kStale);
  expectPose(frames[2].tools[0], testPose(30), "primary");
}

TEST(IgtlSource, NoSkewLimitKeepsAStillToolsLastPose) {
  std::vector<IgtlStep> script = {transform(1, "ReferenceToTracker"), transform(200)};
  IgtlTestServer server(script);
  IgtlOptions o = options(server, {"Stylus", "Reference"});
  o.max_skew_ms = 0.0;  // 3D Slicer sends a transform only when it changes
  IgtlSource source(o);
  const auto frames = readAll(source);
  ASSERT_EQ(frames.size(), 1u);
  expectPose(frames[0].tools[1], testPose(1), "still reference");
}

TEST(IgtlSource, ReadsQtdataWithTheScalarLastAndToolsLeftOut) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 6; ++i) {
    IgtlStep s = step(IgtlStep::kQtdata);
    s.device = "Tracker";
    s.timestamp_s = 1000.0 + 0.01 * i;
    s.elements.emplace_back("StylusToTracker", testPose(i));
    if (i != 3) s.elements.emplace_back("Reference", testPose(100 + i));  // not visible in snapshot 3
    script.push_back(s);
  }
  IgtlTestServer server(script);
  IgtlSource source(options(server, {"Stylus", "Reference"}));
  const auto frames = readAll(source);
  expectSequence(frames, range(0, 6));
  for (int i = 0; i < 6; ++i) {
    if (i == 3)
      EXPECT_EQ(frames[3].tools[1].status, PoseStatus::kInvalid);
    else
      expectPose(frames[static_cast<std::size_t>(i)].tools[1], testPose(100 + i), "reference");
  }
}

TEST(IgtlSource, ReadsTdataAndReportsDevicesNotAskedFor) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 4; ++i) {
    IgtlStep s = step(IgtlStep::kTdata);
    s.device = "Tracker";
    s.timestamp_s = 1000.0 + 0.01 * i;
    s.elements = {{"Stylus", testPose(i)}, {"Probe", testPose(50)}};
    script.push_back(s);
  }
  IgtlTestServer server(script);
  IgtlSource source(options(server));
  expectSequence(readAll(source), range(0, 4));
  const auto w = source.warnings();
  ASSERT_FALSE(w.empty());
  EXPECT_NE(w.back().find("Probe (4)"), std::string::npos) << w.back();
}

TEST(IgtlSource, StopsOnMaxFramesAndOnTheStopFlag) {
  std::vector<IgtlStep> script;
  for (int i = 0; i < 30; ++i) script.push_back(transform(i));
  {
    IgtlTestServer server(script, 0, 500);
    IgtlOptions o = options(server);
    o.max_frames = 7;
    IgtlSource source(o);
    expectSequence(readAll(source), range(0, 7));
    EXPECT_EQ(source.endReason(), "max frames");
  }
  IgtlTestServer server({transform(0)}, 0, 2000);
  std::atomic<bool> stop{false};
  IgtlOptions o = options(server);
  o.idle_timeout_s = 0.0;
  o.stop = &stop;
  IgtlSource source(o);
  io::Frame frame;
  ASSERT_TRUE(source.next(frame));
  std::thread setter([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    stop = true;
  });
  EXPECT_FALSE(source.next(frame));  // returns within one poll interval of the flag
  setter.join();
  EXPECT_EQ(source.endReason(), "stopped");
}

TEST(IgtlSource, OpensThroughOpenSourceAndParsesAddresses) {
  IgtlTestServer server({transform(0), transform(1)});
  io::SourceSpec spec;
  spec.path = server.address();
  spec.live_tools = {"StylusToTracker"};
  spec.idle_timeout_s = 0.5;
  auto source = io::openSource(spec);
  EXPECT_EQ(source->describe(), server.address());
  expectSequence(readAll(*source), range(0, 2));

  IgtlOptions o;
  io::parseIgtlAddress("igtl://tracker.local", o);
  EXPECT_EQ(o.host, "tracker.local");
  EXPECT_EQ(o.port, 18944);
  PIVOTAL_EXPECT_INPUT_ERROR(io::parseIgtlAddress("igtl://host:99999", o), "igtl://host:99999", "port");
  PIVOTAL_EXPECT_INPUT_ERROR(io::parseIgtlAddress("igtl://:5", o), "igtl://:5", "HOST:PORT");
}

}  // namespace
}  // namespace pivotal::test
