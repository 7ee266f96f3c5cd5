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
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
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

TEST(OutputOverInput, AnOutputGivenTwiceIsRefused) {
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  const CliRun r = runPivotal("calibrate " + rec + " --tool Stylus -o " + dir.file("t.json") + " --report " +
                              dir.path().string() + "/sub/../t.json");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("one output would overwrite the other"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir.file("t.json")));
}

// ---------------------------------------------------------------- links, FIFOs, devices, folders

TEST(OutputTargets, ASymlinkStaysALinkAndItsTargetGetsTheContent) {
  TempDir dir;
  fs::create_directories(dir.path() / "real");
  writeFile(dir.file("real/t.json"), "old");
  fs::create_symlink("real/t.json", dir.file("t.json"));  // relative, as `ln -s` makes them
  io::writeFileAtomic(dir.file("t.json"), "new");
  EXPECT_TRUE(isLink(dir.file("t.json")));
  EXPECT_EQ(readFile(dir.file("real/t.json")), "new");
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

TEST(OutputTargets, AnUnwritableFolderSaysPermissionDenied) {
  if (geteuid() == 0) GTEST_SKIP() << "running as root: permission bits do not stop root's writes";
  TempDir dir;
  const std::string rec = copyOf(dir, "pivot_demo.igs.mha");
  fs::create_directories(dir.path() / "locked");
  fs::permissions(dir.path() / "locked", fs::perms::owner_read | fs::perms::owner_exec);
  CliRun r = runPivotal("calibrate " + rec + " --tool Stylus -o " + dir.file("locked/sub/t.json"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("Permission denied"), std::string::npos) << r.output;
  r = runPivotal("calibrate " + rec + " --tool Stylus -o " + dir.file("locked/t.json"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("Permission denied"), std::string::npos) << r.output;
  fs::permissions(dir.path() / "locked", fs::perms::owner_all);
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

}  // namespace
}  // namespace pivotal::test
