// Outputs that never destroy what they should not: an output that is also an
// input (by device and inode, through symbolic and hard links) is refused
// before any work; an output through a symbolic link updates the link's
// target and leaves the link a link; a FIFO, a device or a folder is never
// written; a folder that cannot be made names its cause; what a crashed
// capture left (`OUT.partial`) is never replaced; and the temporary files of
// a process killed mid-write are cleaned by the next write, never those of a
// live one. `pivotal run` copes with a stage that left no result.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "cli_test_util.h"
#include "igtl_test_server.h"
#include "io_test_util.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/plus_reader.h"
#include "test_util.h"

namespace pivotal::test {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string testdata(const std::string& name) { return std::string(PIVOTAL_SOURCE_DIR) + "/testdata/" + name; }

// A copy of a shipped recording in the scratch folder.
std::string copyOf(const TempDir& dir, const std::string& name, const std::string& as = "") {
  const std::string to = dir.file(as.empty() ? name : as);
  fs::copy_file(testdata(name), to, fs::copy_options::overwrite_existing);
  return to;
}

bool isLink(const std::string& p) {
  std::error_code ec;
  return fs::is_symlink(fs::symlink_status(p, ec));
}

// Names in `dir` that hold `part`.
std::vector<std::string> namesWith(const TempDir& dir, const std::string& part) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir.path()))
    if (e.path().filename().string().find(part) != std::string::npos) out.push_back(e.path().filename().string());
  return out;
}

// A process id that is certainly dead: a child that exited and was reaped.
pid_t deadPid() {
  const pid_t pid = fork();
  if (pid == 0) _exit(0);
  int status = 0;
  waitpid(pid, &status, 0);
  return pid;
}

const std::string kTool = R"({"tip_offset_mm": [0, 0, -100]})";

// Every refusal of an output that is an input: exit 2 before any work, the
// message names both options, and the input is byte for byte what it was.
void expectRefusedKeeping(const std::string& args, const std::string& input, const std::string& said) {
  const std::string before = readFile(input);
  const CliRun r = runPivotal(args);
  EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
  EXPECT_NE(r.output.find(said), std::string::npos) << r.output << "\nexpected: " << said;
  EXPECT_NE(r.output.find("is the same file as"), std::string::npos) << r.output;
  EXPECT_EQ(readFile(input), before) << "the input was changed: " << input;
  EXPECT_FALSE(isLink(input));
}

// ---------------------------------------------------------------- outputs that are inputs

TEST(OutputOverInput, CalibrateReportOverTheRecording) {
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  expectRefusedKeeping("calibrate " + rec + " --tool Stylus -o " + dir.file("t.json") + " --report " + rec, rec,
                       "--report " + rec + " is the same file as source " + rec);
  EXPECT_FALSE(fs::exists(dir.file("t.json"))) << "work was done before the refusal";
}

TEST(OutputOverInput, CalibrateOutputOverTheRecordingThroughASymlink) {
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  fs::create_symlink(rec, dir.file("link.json"));
  expectRefusedKeeping("calibrate " + rec + " --tool Stylus -o " + dir.file("link.json"), rec,
                       "-o " + dir.file("link.json"));
  EXPECT_TRUE(isLink(dir.file("link.json")));
}

TEST(OutputOverInput, DigitizeOutputOverTheToolFileThroughAHardLink) {
  TempDir dir;
  const std::string tool = dir.file("tool.json");
  writeFile(tool, kTool);
  fs::create_hard_link(tool, dir.file("hard.json"));
  expectRefusedKeeping("digitize " + testdata("landmarks_demo.igs.mha") + " --tool Stylus --tool-file " + tool +
                           " --mode landmarks -o " + dir.file("hard.json"),
                       tool, "--tool-file " + tool);
}

TEST(OutputOverInput, DigitizeReportOverTheToolFile) {
  TempDir dir;
  const std::string tool = dir.file("tool.json");
  writeFile(tool, kTool);
  expectRefusedKeeping("digitize " + testdata("sweep_demo.igs.mha") + " --tool Stylus --tool-file " + tool +
                           " --mode sweep -o " + dir.file("s.pcd") + " --report " + dir.path().string() +
                           "/./tool.json",
                       tool, "--report");
}

TEST(OutputOverInput, RegisterOutputOverTheModelLandmarks) {
  TempDir dir;
  const std::string model = copyOf(dir, "phantom_landmarks.mrk.json");
  expectRefusedKeeping("register --landmarks " + testdata("phantom_landmarks.mrk.json") + " --model-landmarks " +
                           model + " -o " + dir.file("r.json") + " -o " + model,
                       model, "--model-landmarks " + model);
  EXPECT_FALSE(fs::exists(dir.file("r.json")));
}

TEST(OutputOverInput, RegisterOutputOverTheSweepOrTheMesh) {
  TempDir dir;
  const std::string mesh = copyOf(dir, "phantom.stl");
  writeFile(dir.file("sweep.pcd"), "not read");
  expectRefusedKeeping("register --sweep " + dir.file("sweep.pcd") + " --mesh " + mesh + " -o " + dir.file("sweep.pcd"),
                       dir.file("sweep.pcd"), "--sweep " + dir.file("sweep.pcd"));
  fs::create_symlink(mesh, dir.file("m.tfm"));
  expectRefusedKeeping("register --sweep " + dir.file("sweep.pcd") + " --mesh " + mesh + " -o " + dir.file("m.tfm"),
                       mesh, "--mesh " + mesh);
}

TEST(OutputOverInput, RecordOverItsSource) {
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  expectRefusedKeeping("record " + rec + " -o " + rec, rec, "-o " + rec + " is the same file as source " + rec);
}

TEST(OutputOverInput, SimulateOutputsOverTheMeshOrEachOther) {
  TempDir dir;
  const std::string mesh = copyOf(dir, "phantom.stl");
  expectRefusedKeeping(
      "simulate landmarks --mesh " + mesh + " -o " + dir.file("s.igs.mha") + " --model-landmarks " + mesh, mesh,
      "--model-landmarks " + mesh + " is the same file as --mesh " + mesh);
  const CliRun r = runPivotal("simulate pivot -o " + dir.file("p.igs.mha") + " --truth " + dir.file("p.igs.mha"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--truth " + dir.file("p.igs.mha") + " is the same file as -o"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir.file("p.igs.mha")));
}

// pivotal check rewrites its tool file in place (the history): through a
// link, the link's target; its --report never over the tool file or the recording.
TEST(OutputOverInput, CheckKeepsItsToolFileAndRecording) {
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  fs::create_directories(dir.path() / "real");
  const std::string tool = dir.file("real/tool.json");
  ASSERT_EQ(runPivotal("calibrate " + rec + " --tool Stylus -q -o " + tool).code, 0);
  fs::create_symlink(tool, dir.file("tool.json"));
  expectRefusedKeeping("check " + dir.file("tool.json") + " " + rec + " --report " + rec, rec,
                       "--report " + rec + " is the same file as source " + rec);
  expectRefusedKeeping("check " + dir.file("tool.json") + " " + rec + " --no-history --report " + tool, tool,
                       "--report " + tool + " is the same file as tool_file " + dir.file("tool.json"));
  const CliRun r = runPivotal("check " + dir.file("tool.json") + " " + rec + " -q");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(isLink(dir.file("tool.json")));
  EXPECT_EQ(json::parse(readFile(tool))["checks"].size(), 1u) << "the history did not reach the link's target";
}

TEST(OutputOverInput, AnOutputGivenTwiceIsRefused) {
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  const CliRun r = runPivotal("calibrate " + rec + " --tool Stylus -o " + dir.file("t.json") + " --report " +
                              dir.path().string() + "/sub/../t.json");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("one output would overwrite the other"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir.file("t.json")));
}

TEST(OutputOverInput, RunRefusesToWriteOverAnInput) {
  TempDir dir;
  // The model landmarks sit where the run writes the digitized landmarks.
  fs::create_directories(dir.path() / "out/s1/landmarks");
  const std::string model = dir.file("out/s1/landmarks/landmarks.mrk.json");
  fs::copy_file(testdata("phantom_landmarks.mrk.json"), model);
  json j;
  j["study"] = "s";
  j["output"] = "out";
  j["tool"] = {{"name", "Stylus"}, {"calibration", {{"source", testdata("pivot_demo.igs.mha")}}}};
  j["reference"] = "Reference";
  j["subjects"] = json::array({{{"name", "s1"},
                                {"sessions", json::array({{{"name", "landmarks"},
                                                           {"mode", "landmarks"},
                                                           {"source", testdata("landmarks_demo.igs.mha")},
                                                           {"model_landmarks", model}}})}}});
  const std::string cfg = dir.file("c.json");
  std::ofstream(cfg) << j.dump(2);
  const std::string before = readFile(model);
  const CliRun r = runPivotal("run " + cfg);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("is the same file as subject s1's input (landmarks model landmarks) " + model),
            std::string::npos)
      << r.output;
  EXPECT_EQ(readFile(model), before);
  EXPECT_FALSE(fs::exists(dir.path() / "out/s1/calibration")) << "a stage ran before the refusal";
  // The config itself as --out's study run.json.
  fs::create_directories(dir.path() / "o2");
  fs::copy_file(cfg, dir.file("o2/run.json"));
  const std::string cfg_text = readFile(dir.file("o2/run.json"));
  const CliRun r2 = runPivotal("run " + dir.file("o2/run.json") + " --out " + dir.file("o2"));
  EXPECT_EQ(r2.code, 2) << r2.output;
  EXPECT_NE(r2.output.find("is the same file as the config"), std::string::npos) << r2.output;
  EXPECT_EQ(readFile(dir.file("o2/run.json")), cfg_text);
}

// ---------------------------------------------------------------- links, FIFOs, devices, folders

TEST(OutputTargets, ASymlinkStaysALinkAndItsTargetGetsTheContent) {
  TempDir dir;
  fs::create_directories(dir.path() / "real");
  writeFile(dir.file("real/t.json"), "old");
  fs::permissions(dir.file("real/t.json"), fs::perms::owner_read | fs::perms::owner_write);
  fs::create_symlink("real/t.json", dir.file("t.json"));  // relative, as `ln -s` makes them
  io::writeFileAtomic(dir.file("t.json"), "new");
  EXPECT_TRUE(isLink(dir.file("t.json")));
  EXPECT_EQ(readFile(dir.file("real/t.json")), "new");
  EXPECT_EQ(fs::status(dir.file("real/t.json")).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write)
      << "the rewritten file lost its permissions";
  // A chain of links, and a dangling one (its target is made).
  fs::create_symlink("t.json", dir.file("chain.json"));
  io::writeFileAtomic(dir.file("chain.json"), "newer");
  EXPECT_TRUE(isLink(dir.file("chain.json")));
  EXPECT_EQ(readFile(dir.file("real/t.json")), "newer");
  fs::create_symlink("real/later.json", dir.file("dangling.json"));
  io::writeFileAtomic(dir.file("dangling.json"), "made");
  EXPECT_TRUE(isLink(dir.file("dangling.json")));
  EXPECT_EQ(readFile(dir.file("real/later.json")), "made");
  // No temporary file left, beside the link or the target.
  EXPECT_TRUE(namesWith(dir, ".tmp.").empty());
  for (const auto& e : fs::directory_iterator(dir.path() / "real"))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
}

TEST(OutputTargets, SymlinkLoopIsRefused) {
  TempDir dir;
  fs::create_symlink("b.json", dir.file("a.json"));
  fs::create_symlink("a.json", dir.file("b.json"));
  const std::string error = inputErrorOf([&] { io::writeFileAtomic(dir.file("a.json"), "x"); });
  EXPECT_NE(error.find("symbolic links loop"), std::string::npos) << error;
  EXPECT_TRUE(isLink(dir.file("a.json")));
}

// Every writer of the CLI through a link: the JSON writer, PCL's (ASCII PCD),
// the recorder (its .partial beside the target) and the simulator.
TEST(OutputTargets, EveryCommandWritesThroughASymlink) {
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  fs::create_directories(dir.path() / "real");
  const auto linked = [&](const std::string& name) {
    writeFile(dir.file("real/" + name), "stale");
    fs::create_symlink(dir.file("real/" + name), dir.file(name));
    return dir.file(name);
  };
  const std::string tool = linked("tool.json");
  const std::string report = linked("report.json");
  CliRun r = runPivotal("calibrate " + rec + " --tool Stylus -q -o " + tool + " --report " + report);
  EXPECT_EQ(r.code, 0) << r.output;
  const std::string sweep = linked("s.pcd");
  r = runPivotal("digitize " + testdata("sweep_demo.igs.mha") + " --tool Stylus --reference Reference --tool-file " +
                 tool + " --mode sweep --ascii -q -o " + sweep);
  EXPECT_EQ(r.code, 0) << r.output;
  const std::string recorded = linked("r.igs.mha");
  r = runPivotal("record " + rec + " -q -o " + recorded);
  EXPECT_EQ(r.code, 0) << r.output;
  const std::string simulated = linked("p.igs.mha");
  r = runPivotal("simulate pivot --samples 50 -o " + simulated);
  EXPECT_EQ(r.code, 0) << r.output;
  for (const std::string name : {"tool.json", "report.json", "s.pcd", "r.igs.mha", "p.igs.mha"}) {
    EXPECT_TRUE(isLink(dir.file(name))) << name << " was replaced by a regular file";
    const std::string content = readFile(dir.file("real/" + name));
    EXPECT_NE(content, "stale") << name << ": the link's target was not written";
    EXPECT_GT(content.size(), 40u) << name;
  }
  EXPECT_EQ(json::parse(readFile(dir.file("real/tool.json"))).count("tip_offset_mm"), 1u);
  EXPECT_NE(readFile(dir.file("real/r.igs.mha")).find("ElementDataFile = LOCAL"), std::string::npos)
      << "the recording was not closed";
  EXPECT_TRUE(namesWith(dir, ".partial").empty());
  EXPECT_TRUE(namesWith(dir, ".tmp.").empty());
}

// A FIFO without a reader would block an open for writing for ever; a device
// replaced by a regular file (root renaming over /dev/null) is worse.
TEST(OutputTargets, FifoDeviceAndFolderAreRefusedWithoutBlocking) {
  TempDir dir;
  const std::string fifo = dir.file("out.json");
  ASSERT_EQ(mkfifo(fifo.c_str(), 0644), 0);
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  const auto refused = [&](const std::vector<std::string>& args, const std::string& said) {
    const std::string log = dir.file("log.txt");
    const pid_t pid = spawnPivotal(args, log);
    ASSERT_GT(pid, 0);
    EXPECT_EQ(waitExit(pid, 60.0), 2) << "blocked or not refused: " << readFile(log);
    EXPECT_NE(readFile(log).find(said), std::string::npos) << readFile(log) << "\nexpected: " << said;
  };
  refused({"calibrate", rec, "--tool", "Stylus", "-o", fifo}, fifo + ": is a FIFO (named pipe)");
  fs::create_symlink(fifo, dir.file("to_fifo.igs.mha"));
  refused({"record", rec, "-o", dir.file("to_fifo.igs.mha")}, "is a FIFO (named pipe) (the target of the link");
  refused({"simulate", "pivot", "-o", dir.file("to_fifo.igs.mha")}, "is a FIFO");
  fs::create_symlink("/dev/null", dir.file("null.json"));
  refused({"calibrate", rec, "--tool", "Stylus", "-o", dir.file("null.json")},
          "null.json: is a character device (the target of the link, /dev/null)");
  fs::create_directories(dir.path() / "folder.json");
  refused({"calibrate", rec, "--tool", "Stylus", "-o", dir.file("folder.json")}, "is a directory");
  struct stat st {};
  ASSERT_EQ(lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the FIFO was replaced";
  ASSERT_EQ(stat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
}

// As root, permission bits stop no write: a folder under a regular file is
// the case that fails for everyone, and must name its cause.
TEST(OutputTargets, AFolderThatCannotBeMadeNamesItsCause) {
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  writeFile(dir.file("plain"), "a file");
  const CliRun r = runPivotal("calibrate " + rec + " --tool Stylus -o " + dir.file("plain/sub/t.json"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("cannot create folder " + dir.file("plain/sub") + ": " + dir.file("plain") +
                          " is a file, not a folder"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("No such file or directory"), std::string::npos) << r.output;
}

// Permission bits do not stop root's writes: as root the command runs as
// nobody (setpriv) when it can. Empty: run as is; nullopt: not possible.
std::optional<std::string> unprivileged() {
  if (geteuid() != 0) return std::string();
  const std::string as = "setpriv --reuid=65534 --regid=65534 --clear-groups";
  if (std::system((as + " true >/dev/null 2>&1").c_str()) == 0) return as;
  return std::nullopt;
}

// A folder anyone may read but nobody but root may write.
fs::path lockedFolder(const TempDir& dir) {
  const fs::path locked = dir.path() / "locked";
  fs::create_directories(locked);
  using p = fs::perms;
  fs::permissions(locked,
                  p::owner_read | p::owner_exec | p::group_read | p::group_exec | p::others_read | p::others_exec);
  return locked;
}

TEST(OutputTargets, AnUnwritableFolderSaysPermissionDenied) {
  const std::optional<std::string> as = unprivileged();
  if (!as) GTEST_SKIP() << "running as root without setpriv: permission bits do not stop root's writes";
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  const fs::path locked = lockedFolder(dir);
  CliRun r = runPivotal("calibrate " + rec + " --tool Stylus -o " + (locked / "sub/t.json").string(), *as);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("cannot create folder " + (locked / "sub").string() + ": Permission denied"),
            std::string::npos)
      << r.output;
  r = runPivotal("calibrate " + rec + " --tool Stylus -o " + (locked / "t.json").string(), *as);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("cannot write: Permission denied"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("No such file or directory"), std::string::npos) << r.output;
  fs::permissions(locked, fs::perms::owner_all);
}

// ---------------------------------------------------------------- what a crash left

TEST(CrashLeftovers, RecordNeverReplacesAnUnfinishedCapture) {
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  const std::string out = dir.file("o.igs.mha");
  const std::string partial = out + ".partial";
  const std::string kept = readFile(rec).substr(0, 5000);  // a capture cut short
  writeFile(partial, kept);
  const CliRun r = runPivotal("record " + rec + " -o " + out);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(partial + " is there, left by a capture that did not finish"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("pivotal record " + partial + " -o NEW.igs.mha"), std::string::npos) << r.output;
  EXPECT_EQ(readFile(partial), kept);
  EXPECT_FALSE(fs::exists(out));
  // Recording the partial file itself into the same output: refused too.
  const CliRun again = runPivotal("record " + partial + " -o " + out);
  EXPECT_EQ(again.code, 2) << again.output;
  EXPECT_EQ(readFile(partial), kept);
  // Recovering it as the message says works, and leaves it in place.
  const CliRun recover = runPivotal("record " + partial + " -o " + dir.file("recovered.igs.mha"));
  EXPECT_EQ(recover.code, 0) << recover.output;
  EXPECT_EQ(readFile(partial), kept);
  // Moved aside, the output records.
  fs::rename(partial, dir.file("aside.igs.mha"));
  EXPECT_EQ(runPivotal("record " + rec + " -q -o " + out).code, 0);
  EXPECT_TRUE(fs::exists(out));
}

// The real thing: a live capture killed with SIGKILL while the server is
// silent. Its .partial holds the frames flushed so far; recording again into
// the same output refuses and leaves it byte for byte; it is recovered as
// the message says.
TEST(CrashLeftovers, AKilledLiveCaptureKeepsItsPartialFile) {
  TempDir dir;
  std::vector<IgtlStep> script;
  for (int i = 0; i < 10; ++i) {
    IgtlStep step;
    step.pose = testPose(i);
    step.timestamp_s = 1000.0 + 0.01 * i;
    script.push_back(step);
  }
  IgtlStep pause;
  pause.kind = IgtlStep::kPause;
  pause.pause_ms = 4000;  // killed long before: the first flush comes within 1 s
  script.push_back(pause);
  IgtlTestServer server(script, 0, 100);
  const std::string out = dir.file("live.igs.mha");
  const std::string partial = out + ".partial";
  const pid_t pid = spawnPivotal({"record", server.address(), "--tool", "Stylus", "--connect-timeout", "5", "-o", out},
                                 dir.file("log.txt"));
  ASSERT_GT(pid, 0);
  std::size_t flushed = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (flushed < 10 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::exists(partial)) continue;
    try {  // the capture may have created the file and not yet written its header
      io::PlusSequenceReader reader(partial);
      flushed = readAll(reader).size();
    } catch (const io::InputError&) {
      continue;
    }
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_EQ(flushed, 10u) << readFile(dir.file("log.txt"));
  const std::string kept = readFile(partial);
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  const CliRun again = runPivotal("record " + rec + " -o " + out);
  EXPECT_EQ(again.code, 2) << again.output;
  EXPECT_NE(again.output.find("left by a capture that did not finish"), std::string::npos) << again.output;
  EXPECT_EQ(readFile(partial), kept);
  EXPECT_FALSE(fs::exists(out));
  const CliRun recover = runPivotal("record " + partial + " -o " + dir.file("recovered.igs.mha"));
  EXPECT_EQ(recover.code, 0) << recover.output;
  io::PlusSequenceReader recovered(dir.file("recovered.igs.mha"));
  EXPECT_EQ(readAll(recovered).size(), 10u);
}

// Live calibration's --record keeps the same promise, before it connects.
TEST(CrashLeftovers, LiveCalibrationNeverReplacesAnUnfinishedRecording) {
  TempDir dir;
  const std::string rec = dir.file("rec.igs.mha");
  writeFile(rec + ".partial", "frames of a capture cut short");
  const std::string address = "igtl://127.0.0.1:" + std::to_string(unusedPort());
  const auto start = std::chrono::steady_clock::now();
  const CliRun r = runPivotal("calibrate " + address + " --tool Stylus --connect-timeout 20 -o " + dir.file("t.json") +
                              " --record " + rec);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10)) << "it tried to connect first";
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(rec + ".partial is there, left by a capture that did not finish"), std::string::npos)
      << r.output;
  EXPECT_EQ(readFile(rec + ".partial"), "frames of a capture cut short");
  EXPECT_FALSE(fs::exists(rec));
}

TEST(CrashLeftovers, TemporaryFilesOfDeadProcessesAreCleanedNotThoseOfLiveOnes) {
  TempDir dir;
  const std::string out = dir.file("t.json");
  const std::string dead = out + ".tmp." + std::to_string(deadPid()) + ".17";
  const std::string live = out + ".tmp." + std::to_string(getpid()) + ".18";
  const std::string other = out + ".tmp.notapid.19";
  for (const std::string& f : {dead, live, other}) writeFile(f, "left");
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  const CliRun r = runPivotal("calibrate " + rec + " --tool Stylus -q -o " + out);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(dead)) << "a dead process's temporary file stayed";
  EXPECT_TRUE(fs::exists(live)) << "a live process's temporary file was removed";
  EXPECT_TRUE(fs::exists(other)) << "a file that is not a temporary of ours was removed";
  // The library call says how many it removed, and only the dead one's.
  writeFile(dead, "left again");
  EXPECT_EQ(io::removeStaleTemporaries(out), 1);
  EXPECT_TRUE(fs::exists(live));
}

// A binary PLY is written by PCL under one temporary name and copied with its
// metadata under another, both asked for while the first exists: names of
// random digits alone met once in 65 536 writes ("cannot write: File
// exists"). A process's names never repeat, and each is one that
// removeStaleTemporaries recognises as this process's (so it is never
// removed while the process lives).
TEST(CrashLeftovers, TemporaryNamesNeverRepeatInAProcess) {
  TempDir dir;
  const std::string out = dir.file("t.ply");
  std::set<std::string> names;
  for (int i = 0; i < 200000; ++i) ASSERT_TRUE(names.insert(io::temporaryPathFor(out)).second) << i;
  const std::string name = *names.begin();
  const std::string prefix = out + ".tmp." + std::to_string(getpid()) + ".";
  ASSERT_EQ(name.compare(0, prefix.size(), prefix), 0) << name;
  EXPECT_EQ(name.find_first_not_of("0123456789", prefix.size()), std::string::npos) << name;
  writeFile(name, "ours");
  EXPECT_EQ(io::removeStaleTemporaries(out), 0);
  EXPECT_TRUE(fs::exists(name));
}

// The real thing: a simulation killed with SIGKILL while its temporary file
// is being written; the next write of the same output removes it.
TEST(CrashLeftovers, AKilledWriterLeavesATemporaryFileTheNextRunRemoves) {
  TempDir dir;
  const std::string out = dir.file("p.igs.mha");
  // A million frames: about 2 s of writing (400 MB), killed as soon as the
  // temporary file appears.
  const pid_t pid = spawnPivotal({"simulate", "pivot", "--samples", "1000000", "-o", out}, dir.file("log.txt"));
  ASSERT_GT(pid, 0);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (namesWith(dir, ".tmp.").empty() && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << readFile(dir.file("log.txt"));
  const std::vector<std::string> left = namesWith(dir, ".tmp.");
  ASSERT_EQ(left.size(), 1u) << "no temporary file seen before the kill";
  EXPECT_NE(left[0].find(".tmp." + std::to_string(pid) + "."), std::string::npos) << left[0];
  const CliRun r = runPivotal("simulate pivot --samples 50 -o " + out);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(namesWith(dir, ".tmp.").empty()) << "the dead run's temporary file stayed";
  EXPECT_TRUE(fs::exists(out));
}

// ---------------------------------------------------------------- pivotal run when a stage leaves nothing

std::string writeStudy(const TempDir& dir, const json& calibration) {
  json j;
  j["study"] = "s";
  j["output"] = "out";
  j["tool"] = {{"name", "Stylus"}, {"calibration", calibration}};
  j["reference"] = "Reference";
  j["subjects"] =
      json::array({{{"name", "s1"},
                    {"sessions", json::array({{{"name", "landmarks"},
                                               {"mode", "landmarks"},
                                               {"source", testdata("landmarks_demo.igs.mha")},
                                               {"landmarks", {{"labels", {"P1", "P2", "P3", "P4", "P5", "P6"}}}},
                                               {"model_landmarks", testdata("phantom_landmarks.mrk.json")},
                                               {"truth", testdata("landmarks_demo.truth.json")}},
                                              {{"name", "sweep"},
                                               {"mode", "sweep"},
                                               {"source", testdata("sweep_demo.igs.mha")},
                                               {"mesh", testdata("phantom.stl")},
                                               {"initialise_from", "landmarks"},
                                               {"truth", testdata("sweep_demo.truth.json")}}})}}});
  const std::string cfg = dir.file("c.json");
  std::ofstream(cfg) << j.dump(2);
  return cfg;
}

TEST(RunWithoutUpstream, ARefusedCalibrationIsReportedAndExitsOne) {
  TempDir dir;
  // A pointer that never rotates: the calibration is refused, no tool.json.
  const std::string still = dir.file("still.igs.mha");
  ASSERT_EQ(
      runPivotal("simulate pivot --motion still --samples 100 -o " + still + " --truth " + dir.file("still.truth.json"))
          .code,
      0);
  const std::string cfg = writeStudy(dir, {{"source", still}, {"truth", dir.file("still.truth.json")}});
  const CliRun r = runPivotal("run " + cfg);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_EQ(r.output.find("json.exception"), std::string::npos) << r.output;
  const fs::path out = dir.path() / "out/s1";
  EXPECT_FALSE(fs::exists(out / "calibration/tool.json"));
  ASSERT_TRUE(fs::exists(out / "report.html")) << r.output;
  const std::string html = readFile((out / "report.html").string());
  EXPECT_NE(html.find("calibration refused"), std::string::npos);
  EXPECT_NE(html.find("no tool calibration (the calibration was refused)"), std::string::npos);
  EXPECT_NE(html.find("— (refused)"), std::string::npos) << "a refused calibration's zeros shown as estimates";
  // Nothing was digitized: no "true error 0 mm" for the sessions.
  const json truth = readJsonFile((out / "truth.json").string());
  EXPECT_EQ(truth["sessions"]["landmarks"]["available"], false) << truth.dump();
  EXPECT_EQ(truth["sessions"]["landmarks"].count("rms_error_mm"), 0u) << truth.dump();
  EXPECT_EQ(truth["calibration"]["available"], false) << truth.dump();
  const json run = readJsonFile((out / "run.json").string());
  EXPECT_EQ(run["status"], "failed");
  for (const auto& st : run["stages"]) {
    if (st["name"] == "report") {
      EXPECT_EQ(st["status"], "ok") << st.dump();
    }
    if (st["name"] == "landmarks" || st["name"] == "sweep" || st["name"] == "landmarks:registration") {
      EXPECT_EQ(st["status"], "not_run") << st.dump();
      EXPECT_FALSE(st["message"].get<std::string>().empty()) << st.dump();
    }
  }
}

// A truth file is an input like any other: of any shape, it never throws out
// of the comparison, and the report is written.
TEST(RunWithoutUpstream, ATruthFileOfAnyShapeLeavesTheReport) {
  TempDir dir;
  const std::string odd = dir.file("odd.truth.json");
  writeFile(odd, R"({"landmarks": [null, 3, {"label": 7}], "sweep_contacts": null, "model_from_reference": "x",
                     "tip_offset_mm": [1, "a", null], "outlier_frames": [null, "x"]})");
  const std::string cfg = writeStudy(dir, {{"source", testdata("pivot_demo.igs.mha")}, {"truth", odd}});
  json j = json::parse(readFile(cfg));
  for (auto& session : j["subjects"][0]["sessions"]) session["truth"] = odd;
  std::ofstream(cfg) << j.dump(2);
  const CliRun r = runPivotal("run " + cfg);
  EXPECT_EQ(r.output.find("json.exception"), std::string::npos) << r.output;
  EXPECT_NE(r.code, 2) << r.output;
  EXPECT_TRUE(fs::exists(dir.path() / "out/s1/report.html")) << r.output;
  EXPECT_TRUE(fs::exists(dir.path() / "out/s1/truth.json")) << r.output;
}

// --out naming a file is bad usage; a folder that cannot be made (under a
// regular file: that fails for root too), from --out or the config, is
// refused with its cause. Each before any work.
TEST(RunWithoutUpstream, AnOutputFolderThatCannotBeIsRefusedBeforeAnyWork) {
  TempDir dir;
  const std::string cfg = writeStudy(dir, {{"source", testdata("pivot_demo.igs.mha")}});
  writeFile(dir.file("afile"), "mine");
  const CliRun r0 = runPivotal("run " + cfg + " --out " + dir.file("afile"));
  EXPECT_EQ(r0.code, 2) << r0.output;
  EXPECT_NE(r0.output.find("--out " + dir.file("afile") + ": is a file, not a folder"), std::string::npos) << r0.output;
  EXPECT_NE(r0.output.find("see 'pivotal run --help'"), std::string::npos) << r0.output;
  EXPECT_FALSE(fs::exists(dir.path() / "out"));
  const CliRun r = runPivotal("run " + cfg + " --out " + dir.file("afile/out"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(dir.file("afile") + " is a file, not a folder"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("No such file or directory"), std::string::npos) << r.output;
  json j = json::parse(readFile(cfg));
  j["output"] = dir.file("afile");
  std::ofstream(cfg) << j.dump(2);
  const CliRun r2 = runPivotal("run " + cfg);
  EXPECT_EQ(r2.code, 2) << r2.output;
  EXPECT_NE(r2.output.find(cfg + ": /output: is a file, not a folder: " + dir.file("afile")), std::string::npos)
      << r2.output;
  EXPECT_EQ(runPivotal("validate " + cfg).code, 2);
  // A file the run would write that is a FIFO: refused before any work.
  fs::create_directories(dir.path() / "o3/s1");
  ASSERT_EQ(mkfifo(dir.file("o3/s1/report.html").c_str(), 0644), 0);
  const CliRun fifo = runPivotal("run " + cfg + " --out " + dir.file("o3"));
  EXPECT_EQ(fifo.code, 2) << fifo.output;
  EXPECT_NE(fifo.output.find(dir.file("o3/s1/report.html") + ": is a FIFO (named pipe)"), std::string::npos)
      << fifo.output;
  EXPECT_FALSE(fs::exists(dir.path() / "o3/s1/calibration")) << "a stage ran before the refusal";
  // --out overrides the config's output: only its own folder counts.
  const CliRun overridden = runPivotal("run " + cfg + " --out " + dir.file("afile/x"));
  EXPECT_EQ(overridden.output.find("/output: is a file"), std::string::npos) << overridden.output;
  EXPECT_EQ(readFile(dir.file("afile")), "mine");
  const std::optional<std::string> as = unprivileged();
  if (!as) return;  // root without setpriv: permission bits do not stop root
  const fs::path locked = lockedFolder(dir);
  const CliRun r3 = runPivotal("run " + cfg + " --out " + (locked / "out").string(), *as);
  EXPECT_EQ(r3.code, 2) << r3.output;
  EXPECT_NE(r3.output.find("cannot create the output folder " + (locked / "out").string() + ": Permission denied"),
            std::string::npos)
      << r3.output;
  const CliRun r4 = runPivotal("run " + cfg + " --out " + locked.string(), *as);
  EXPECT_EQ(r4.code, 2) << r4.output;
  EXPECT_NE(r4.output.find("cannot write in the output folder " + locked.string() + ": Permission denied"),
            std::string::npos)
      << r4.output;
  fs::permissions(locked, fs::perms::owner_all);
}

}  // namespace
}  // namespace pivotal::test
