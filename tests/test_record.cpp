// `pivotal record`: any source into a PLUS sequence metafile that reads back
// as the same frames, its stopping rules, its signals and its crash safety.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <thread>

#include "cli_test_util.h"
#include "igtl_test_server.h"
#include "io_test_util.h"
#include "pivotal/io/open_source.h"
#include "pivotal/io/plus_reader.h"
#include "pivotal/io/plus_writer.h"
#include "pivotal/io/record.h"
#include "pivotal/io/tool_stream.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::readAll;
using test::TempDir;
using test::writeFile;

using pivotal::test::CliRun;
CliRun pivotal(const std::string& args, const std::string& env = {}) { return pivotal::test::runPivotal(args, env); }

std::vector<Frame> readSource(const std::string& path, const std::string& columns = {}, const std::string& units = {}) {
  SourceSpec spec;
  spec.path = path;
  spec.columns = columns;
  if (!units.empty()) spec.units = parseLengthUnit(units, path);
  return readAll(*openSource(spec));
}

// The same frames to the last bit: times, OK-ness, and every OK pose. PLUS
// files know OK and INVALID only, so every other status reads back INVALID.
void expectSameFrames(const std::vector<Frame>& recorded, const std::vector<Frame>& original) {
  ASSERT_EQ(recorded.size(), original.size());
  for (std::size_t i = 0; i < original.size(); ++i) {
    EXPECT_EQ(recorded[i].timestamp_s, original[i].timestamp_s) << "frame " << i;
    ASSERT_EQ(recorded[i].tools.size(), original[i].tools.size());
    for (std::size_t t = 0; t < original[i].tools.size(); ++t) {
      const ToolSample& a = recorded[i].tools[t];
      const ToolSample& b = original[i].tools[t];
      ASSERT_EQ(a.status == PoseStatus::kOk, b.status == PoseStatus::kOk) << "frame " << i << " tool " << t;
      if (b.status != PoseStatus::kOk) {
        EXPECT_EQ(a.status, PoseStatus::kInvalid);
        continue;
      }
      EXPECT_EQ((a.tracker_from_tool.matrix() - b.tracker_from_tool.matrix()).cwiseAbs().maxCoeff(), 0.0)
          << "frame " << i << " tool " << t;
    }
  }
}

class Record : public ::testing::Test {
 protected:
  TempDir dir;
  std::string simulate(const std::string& extra = "") {
    const std::string rec = dir.file("sim.igs.mha");
    const CliRun r = pivotal("simulate pivot -o " + rec + " --samples 300 --invalid-fraction 0.05 --seed 5 " + extra);
    EXPECT_EQ(r.code, 0) << r.output;
    return rec;
  }
  // Two tools, as PLUS writes them.
  std::string twoTools(int frames) {
    std::mt19937_64 rng(21);
    std::normal_distribution<double> n(0.0, 1.0);
    const std::string path = dir.file("two.igs.mha");
    PlusSequenceWriter w(path, {"ReferenceToTracker", "StylusToTracker"});
    Frame f;
    f.tools.resize(2);
    for (int i = 0; i < frames; ++i) {
      f.timestamp_s = 100.0 + 0.02 * i;
      for (ToolSample& s : f.tools) {
        s.tracker_from_tool.setIdentity();
        s.tracker_from_tool.linear() =
            Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
        s.tracker_from_tool.translation() = Eigen::Vector3d(n(rng), n(rng), n(rng)) * 100.0;
        s.status = i % 9 == 4 ? PoseStatus::kInvalid : PoseStatus::kOk;
      }
      w.write(f);
    }
    w.close();
    return path;
  }
};

TEST_F(Record, PlusInputRoundTripsExactly) {
  const std::string in = simulate();
  const std::string out = dir.file("out.igs.mha");
  const CliRun r = pivotal("record " + in + " -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("wrote 300 frames"), std::string::npos) << r.output;
  PlusSequenceReader back(out);
  EXPECT_EQ(back.tools(), std::vector<std::string>{"StylusToTracker"});
  expectSameFrames(readAll(back), readSource(in));
  EXPECT_TRUE(back.warnings().empty());  // closed properly: DimSize true, ElementDataFile present
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));
}

TEST_F(Record, NdiCsvRoundTripsToTheDigitsOfTheFile) {
  const std::string csv = dir.file("track.csv");
  writeFile(csv,
            "Tools,Port 0x01: JJH Probe  s/n:3E4C880C,Frame,Time [sec],Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,Markers\n"
            "2,Port 0x01: JJH Probe  s/n:3E4C880C,1,1778067471.318767388,1,OK,0.5973400,0.4357213,-0.5,0.4552,"
            "10.25,-20.5,-1500.75,0.1,0,Port 0x02: Ref,1,1778067471.318767388,1,OK,1,0,0,0,1,2,3,0.2,0\n"
            "2,Port 0x01: JJH Probe  s/n:3E4C880C,2,1778067471.335434055,1,Missing,-3.697314E28,-3.697314E28,"
            "-3.697314E28,-3.697314E28,-3.697314E28,-3.697314E28,-3.697314E28,0,0,Port 0x02: Ref,2,"
            "1778067471.335434055,1,OK,0.7071068,0,0.7071068,0,4,5,6,0.2,0\r\n"
            "1,Port 0x02: Ref,3,1778067471.352100722,1,OK,1,0,0,0,7,8,9,0.2,0\n");
  const std::string out = dir.file("ndi.igs.mha");
  const CliRun r = pivotal("record " + csv + " -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  PlusSequenceReader back(out);
  EXPECT_EQ(back.tools(), (std::vector<std::string>{"JJHProbeToTracker", "RefToTracker"}));
  expectSameFrames(readAll(back), readSource(csv));
}

TEST_F(Record, PolhemusStationsRoundTripInMillimetres) {
  const std::string txt = dir.file("fastrak.txt");
  writeFile(txt, "1 1.25 2 -3 90 12.5 0\n2 0.5 0 10 0 90 0\n1 1.3 2 -3 91 12 1\n1 1 1 1 0 0 0\n2 1 1 1 5 5 5\n");
  const std::string columns = "station,x,y,z,azimuth,elevation,roll";
  const std::string out = dir.file("polhemus.igs.mha");
  const CliRun r = pivotal("record " + txt + " --columns " + columns + " -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  PlusSequenceReader back(out);
  EXPECT_EQ(back.tools(), (std::vector<std::string>{"Station1ToTracker", "Station2ToTracker"}));
  expectSameFrames(readAll(back), readSource(txt, columns));
}

TEST_F(Record, SeqNrrdRoundTripsExactly) {
  const std::string nrrd = dir.file("s.seq.nrrd");
  std::string text =
      "NRRD0004\ntype: unsigned char\ndimension: 3\nsizes: 1 1 4\nkinds: domain domain list\n"
      "encoding: gzip\n";
  for (int i = 0; i < 4; ++i) {
    const std::string n = "Seq_Frame000" + std::to_string(i) + "_";
    text += n + "StylusToTrackerTransform:=0.36 0.48 -0.8 1.125 -0.8 0.6 0 -2.5e-3 0.48 0.64 0.6 -1000." +
            std::to_string(i) + " 0 0 0 1\n" + n + "StylusToTrackerTransformStatus:=" + (i == 2 ? "INVALID" : "OK") +
            "\n" + n + "Timestamp:=" + std::to_string(1700000000 + i) + ".125\n";
  }
  writeFile(nrrd, text + "\n" + std::string("\x1f\x8b\x08\x00\x00\n", 6));
  const std::string out = dir.file("nrrd.igs.mha");
  const CliRun r = pivotal("record " + nrrd + " -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  expectSameFrames(readSource(out), readSource(nrrd));
  EXPECT_EQ(readSource(out).size(), 4u);
}

TEST_F(Record, LiveOpenIgtLinkStreamRecordsEveryMessage) {
  // N TRANSFORM messages sent are N frames recorded; TRANSFORM carries
  // float32, so the poses come back to float precision.
  std::vector<test::IgtlStep> script;
  for (int i = 0; i < 20; ++i) {
    test::IgtlStep step;
    step.pose = test::testPose(i);
    step.timestamp_s = 1000.0 + 0.01 * i;
    script.push_back(step);
  }
  test::IgtlTestServer server(script);
  const std::string out = dir.file("live.igs.mha");
  const CliRun r =
      pivotal("record " + server.address() + " --tool Stylus --max-frames 20 --connect-timeout 5 -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  PlusSequenceReader back(out);
  ASSERT_EQ(back.tools(), std::vector<std::string>{"StylusToTracker"});
  const auto frames = readAll(back);
  ASSERT_EQ(frames.size(), 20u);
  for (int i = 0; i < 20; ++i) {
    const Pose expected = test::testPose(i);
    const Pose& got = frames[static_cast<std::size_t>(i)].tools[0].tracker_from_tool;
    ASSERT_EQ(frames[static_cast<std::size_t>(i)].tools[0].status, PoseStatus::kOk);
    EXPECT_LT((got.linear() - expected.linear()).cwiseAbs().maxCoeff(), 1e-6) << i;
    EXPECT_LT((got.translation() - expected.translation()).cwiseAbs().maxCoeff(), 1e-3) << i;
    EXPECT_NEAR(frames[static_cast<std::size_t>(i)].timestamp_s, 1000.0 + 0.01 * i, 1e-6) << i;
  }
  // A first Ctrl-C during a live capture finishes it: complete file, exit 0.
  test::IgtlTestServer again(script);
  const CliRun c = pivotal("record " + again.address() + " --tool Stylus --connect-timeout 5 -o " + out,
                           "PIVOTAL_TEST_RAISE_AFTER_FRAMES=5");
  ASSERT_EQ(c.code, 0) << c.output;
  PlusSequenceReader stopped(out);
  EXPECT_EQ(readAll(stopped).size(), 5u);
  EXPECT_TRUE(stopped.warnings().empty());
}

TEST_F(Record, OneToolInTheReferenceFrame) {
  const std::string in = twoTools(30);
  const std::string out = dir.file("rel.igs.mha");
  const CliRun r = pivotal("record " + in + " --tool Stylus --reference Reference -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  PlusSequenceReader back(out);
  ASSERT_EQ(back.tools(), std::vector<std::string>{"StylusToReference"});
  const auto frames = readAll(back);
  SourceSpec spec;
  spec.path = in;
  ToolStream stream(openSource(spec), "Stylus", "Reference");
  TrackedPose p;
  std::size_t i = 0;
  for (; stream.next(p); ++i) {
    ASSERT_LT(i, frames.size());
    ASSERT_EQ(frames[i].tools[0].status == PoseStatus::kOk, p.status == PoseStatus::kOk);
    // The file holds the composed pose's exact digits; reading it back
    // re-orthonormalizes the product's rotation, which moves it by ulps.
    if (p.status == PoseStatus::kOk) {
      EXPECT_LT((frames[i].tools[0].tracker_from_tool.matrix() - p.pose.matrix()).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
  EXPECT_EQ(i, frames.size());
}

TEST_F(Record, MaxFramesAndDuration) {
  const std::string in = twoTools(200);  // 20 ms apart
  ASSERT_EQ(pivotal("record " + in + " --max-frames 10 -o " + dir.file("a.igs.mha")).code, 0);
  EXPECT_EQ(readSource(dir.file("a.igs.mha")).size(), 10u);
  const CliRun r = pivotal("record " + in + " --duration 1 -o " + dir.file("b.igs.mha"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("stopped by --duration"), std::string::npos) << r.output;
  // Source time 0 .. 0.98 s: 50 frames (0.02 * 50 is not below 1 s).
  EXPECT_EQ(readSource(dir.file("b.igs.mha")).size(), 50u);
}

TEST_F(Record, SignalsStopAndKeepWhatWasWritten) {
  const std::string in = twoTools(100);
  struct Case {
    const char* raise;
    int code;
  };
  for (const Case c : {Case{"INT", 0}, Case{"INT,INT", 130}, Case{"TERM", 143}}) {
    const std::string out = dir.file(std::string("sig_") + c.raise[0] + std::to_string(c.code) + ".igs.mha");
    const CliRun r = pivotal("record " + in + " -o " + out,
                             std::string("PIVOTAL_TEST_RAISE_AFTER_FRAMES=7 PIVOTAL_TEST_RAISE=") + c.raise);
    EXPECT_EQ(r.code, c.code) << c.raise << ": " << r.output;
    PlusSequenceReader back(out);
    const auto frames = readAll(back);
    EXPECT_EQ(frames.size(), 7u) << c.raise;
    EXPECT_TRUE(back.warnings().empty()) << c.raise;  // a complete file in every case
  }
}

// A source that hands out a few frames, then goes silent, as a live stream can.
class SilentAfter final : public FrameSource {
 public:
  SilentAfter(int frames, std::chrono::milliseconds silence) : frames_(frames), silence_(silence) {}
  const std::vector<std::string>& tools() const override { return tools_; }
  bool next(Frame& f) override {
    if (n_ == frames_) std::this_thread::sleep_for(silence_);
    if (n_ > frames_) return false;
    f.index = n_;
    f.timestamp_s = n_;
    f.tools.assign(1, ToolSample{});
    f.tools[0].status = PoseStatus::kOk;
    f.tools[0].tracker_from_tool.translation() = Eigen::Vector3d(n_, 0, 0);
    ++n_;
    return true;
  }
  std::string describe() const override { return "silent test source"; }

 private:
  std::vector<std::string> tools_{"StylusToTracker"};
  int frames_;
  int n_ = 0;
  std::chrono::milliseconds silence_;
};

TEST(RecordCrash, FramesBeforeASilenceReachTheDiskOnTheWallClock) {
  TempDir dir;
  io::RecordOptions o;
  o.output = dir.file("live.igs.mha");
  o.flush_interval_s = 0.05;
  std::thread recorder(
      [&] { io::recordSource(std::make_unique<SilentAfter>(5, std::chrono::milliseconds(3000)), o, {}); });
  // While the source is silent the partial file is what a crash would leave:
  // the PLUS reader recovers the 5 frames from it.
  std::size_t seen = 0;
  for (int i = 0; i < 200 && seen < 5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (!std::filesystem::exists(o.output + ".partial")) continue;
    PlusSequenceReader partial(o.output + ".partial");
    seen = readAll(partial).size();
    if (seen == 5) {
      const auto w = partial.warnings();
      ASSERT_EQ(w.size(), 1u);
      EXPECT_NE(w[0].find("ends after 5 of 5 declared frames"), std::string::npos) << w[0];
    }
  }
  recorder.join();
  EXPECT_EQ(seen, 5u);
  EXPECT_EQ(readSource(o.output).size(), 6u);
}

// Issue 18, class 6: signals and time in a live capture.
std::vector<test::IgtlStep> liveFrames(int n, std::int64_t period_us) {
  std::vector<test::IgtlStep> script;
  for (int i = 0; i < n; ++i) {
    test::IgtlStep step;
    step.pose = test::testPose(i);
    step.timestamp_s = 1000.0 + 0.01 * i;
    step.at_us = period_us * i;
    script.push_back(step);
  }
  return script;
}

// Frames in `path` once they are there (the .partial of a running capture,
// flushed every second), polling; false after `limit_s`.
bool waitForFrames(const std::string& path, std::size_t frames, double limit_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit_s);
  while (std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!std::filesystem::exists(path)) continue;
    try {
      PlusSequenceReader partial(path);
      if (readAll(partial).size() >= frames) return true;
    } catch (const InputError&) {
      // created but its header not yet written: look again
    }
  }
  return false;
}

// A SIGTERM while a live source waits for its next message ends the stream
// the way the end of a file does; the signal still decides: exit 143, the
// file complete with every frame received.
TEST_F(Record, LiveSigtermWhileWaitingExits143KeepingEveryFrame) {
  test::IgtlTestServer server(liveFrames(20, 0), 0, 60000);
  const std::string out = dir.file("term.igs.mha");
  const pid_t pid = test::spawnPivotal(
      {"record", server.address(), "--tool", "Stylus", "--connect-timeout", "5", "-o", out}, dir.file("term.log"));
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(waitForFrames(out + ".partial", 20, 60.0));
  kill(pid, SIGTERM);
  EXPECT_EQ(test::waitExit(pid, 60.0), 143) << test::readFile(dir.file("term.log"));
  EXPECT_EQ(readSource(out).size(), 20u);
  EXPECT_NE(test::readFile(dir.file("term.log")).find("stopped by abort"), std::string::npos)
      << test::readFile(dir.file("term.log"));
}

// A capture stopped (SIGSTOP) for longer than its idle timeout and then
// continued reads what the server sent meanwhile before it looks at the
// clock: every frame sent is kept.
TEST_F(Record, LiveCaptureStoppedAndContinuedKeepsEveryFrame) {
  const int n = 1500;
  test::IgtlTestServer server(liveFrames(n, 2000), 0, 120000);  // 2 ms apart; open until the client leaves
  const std::string out = dir.file("stopped.igs.mha");
  const std::string log = dir.file("stopped.log");
  const double idle_s = 1.0;
  const pid_t pid = test::spawnPivotal(
      {"record", server.address(), "--tool", "Stylus", "--connect-timeout", "10", "--idle-timeout", "1", "-o", out},
      log);
  ASSERT_GT(pid, 0);
  const auto until = [](double s) { return std::chrono::steady_clock::now() + std::chrono::duration<double>(s); };
  for (auto end = until(60.0); server.sent() < 200 && std::chrono::steady_clock::now() < end;)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  kill(pid, SIGSTOP);
  // Stopped until the server sent everything (or can send no more into the
  // full socket), and for at least three idle timeouts.
  const auto stopped = std::chrono::steady_clock::now();
  std::size_t last = 0;
  auto moved = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() < stopped + std::chrono::duration<double>(3 * idle_s) ||
         (server.sent() < static_cast<std::size_t>(n) &&
          std::chrono::steady_clock::now() < moved + std::chrono::seconds(2))) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (server.sent() != last) {
      last = server.sent();
      moved = std::chrono::steady_clock::now();
    }
  }
  const std::size_t sent_while_stopped = server.sent();
  kill(pid, SIGCONT);
  const int code = test::waitExit(pid, 120.0);
  const std::string text = test::readFile(log);
  ASSERT_EQ(code, 0) << text;
  EXPECT_EQ(server.sent(), static_cast<std::size_t>(n));
  const std::size_t kept = readSource(out).size();
  std::printf("SIGSTOP/SIGCONT: %zu of %d frames kept (%zu sent when continued)\n", kept, n, sent_while_stopped);
  EXPECT_EQ(kept, static_cast<std::size_t>(n)) << text;
  EXPECT_NE(text.find("stopped by idle timeout"), std::string::npos) << text;
}

// A server that trickles one byte every 150 ms: dropped, with an error
// naming the address; before any frame there is nothing to keep (exit 2, no
// file), after frames the file keeps them (exit 1).
TEST_F(Record, LiveServerThatTricklesIsDropped) {
  test::IgtlStep trickle;
  trickle.kind = test::IgtlStep::kTrickle;
  trickle.pause_ms = 150;
  {
    test::IgtlTestServer server({trickle}, 0, 0);
    const std::string out = dir.file("trickle.igs.mha");
    const CliRun r = pivotal("record " + server.address() +
                             " --tool StylusToTracker --connect-timeout 5 "
                             "--idle-timeout 0.5 -o " +
                             out);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(server.address() + ": a message was not complete"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(out));
    EXPECT_FALSE(std::filesystem::exists(out + ".partial"));
  }
  std::vector<test::IgtlStep> script = liveFrames(10, 0);
  script.push_back(trickle);
  test::IgtlTestServer server(script, 0, 0);
  const std::string out = dir.file("trickle10.igs.mha");
  const CliRun r = pivotal("record " + server.address() + " --tool Stylus --connect-timeout 5 -o " + out);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("error: " + server.address() + ": a message was not complete"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("stopped by server too slow"), std::string::npos) << r.output;
  EXPECT_EQ(readSource(out).size(), 10u);
}

TEST_F(Record, LiveStreamWhoseEveryMessageFailsItsCrcIsAnError) {
  test::IgtlStep bad;
  bad.kind = test::IgtlStep::kBadCrc;
  test::IgtlTestServer server(std::vector<test::IgtlStep>(30, bad));
  const std::string out = dir.file("crc.igs.mha");
  const CliRun r =
      pivotal("record " + server.address() + " --tool StylusToTracker --connect-timeout 5 --idle-timeout 1 -o " + out);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("failed its CRC check (30 of 30 messages"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));
}

TEST_F(Record, BadInputExitsTwoNamingFileAndLineAndLeavesNoFile) {
  const std::string csv = dir.file("bad.csv");
  writeFile(csv,
            "Tools,Port 1,Frame,Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,Markers\n"
            "1,Port 1,1,1,OK,1,0,0,0,1,2,3,0.1,0\n"
            "1,Port 1,2,1,OK,1,zero,0,0,1,2,3,0.1,0\n");
  const std::string out = dir.file("bad.igs.mha");
  const CliRun r = pivotal("record " + csv + " -o " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find(csv + ":3: column 7: 'zero' is not a number"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));

  EXPECT_EQ(pivotal("record --help").code, 0);
  EXPECT_EQ(pivotal("record " + csv).code, 2);  // no -o
  const CliRun ext = pivotal("record " + csv + " -o " + dir.file("x.txt"));
  EXPECT_EQ(ext.code, 2);
  EXPECT_NE(ext.output.find(".igs.mha"), std::string::npos) << ext.output;
  const CliRun ref = pivotal("record " + twoTools(3) + " --reference Reference -o " + out);
  EXPECT_EQ(ref.code, 2);
  EXPECT_NE(ref.output.find("--reference needs --tool"), std::string::npos) << ref.output;
  const CliRun tool = pivotal("record " + twoTools(3) + " --tool Probe -o " + out);
  EXPECT_EQ(tool.code, 2);
  EXPECT_NE(tool.output.find("StylusToTracker"), std::string::npos) << tool.output;
}

}  // namespace
}  // namespace pivotal::io
