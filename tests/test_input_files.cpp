// Every file pivotal reads goes through one check first (io::requireRegularFile):
// a pipe without a writer, a device, a folder, a symlink loop or a link to
// nothing each get their own message and exit 2 at once, never a read that
// hangs, "empty file" or "no such file". Files that are small by nature
// (tool files, landmarks, markups, configs) are refused above their cap
// before they are read: a 1 GiB sparse .fcsv costs neither time nor memory.

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/io/error.h"
#include "pivotal/io/input_file.h"
#include "pivotal/io/markups_io.h"
#include "pivotal/io/mesh_io.h"
#include "test_util.h"

namespace pivotal::test {
namespace {

namespace fs = std::filesystem;

const std::string kDemo = std::string(PIVOTAL_SOURCE_DIR) + "/testdata/";

// `pivotal ARGS` exits 2 within 60 s (a read that blocks is killed: -1), and says `said`.
void refused(const TempDir& dir, const std::vector<std::string>& args, const std::string& said) {
  const std::string log = dir.file("log.txt");
  const pid_t pid = spawnPivotal(args, log);
  ASSERT_GT(pid, 0);
  EXPECT_EQ(waitExit(pid, 60.0), 2) << "blocked or not refused: " << readFile(log);
  EXPECT_NE(readFile(log).find(said), std::string::npos) << readFile(log) << "\nexpected: " << said;
}

// Each kind of non-file, given as each kind of input.
TEST(InputFiles, NonFilesAreNamedAndNeverBlock) {
  TempDir dir;
  const std::string fifo = dir.file("fifo");
  ASSERT_EQ(mkfifo(fifo.c_str(), 0644), 0);
  fs::create_symlink(dir.file("loop_b"), dir.file("loop_a"));
  fs::create_symlink(dir.file("loop_a"), dir.file("loop_b"));
  fs::create_symlink(dir.file("nothing_here"), dir.file("dangling"));
  fs::create_directories(dir.path() / "folder");
  const std::string tool = dir.file("tool.json");
  ASSERT_EQ(runPivotal("calibrate " + kDemo + "pivot_demo.igs.mha --tool Stylus -q -o " + tool).code, 0);

  const std::vector<std::pair<std::string, std::string>> kinds = {
      {fifo, "is a FIFO (named pipe), which pivotal does not read"},
      {dir.file("loop_a"), "a loop of symbolic links"},
      {dir.file("dangling"), "a symbolic link to a file that does not exist"},
      {"/dev/zero", "is a character device"},
  };
  for (const auto& [path, said] : kinds) {
    SCOPED_TRACE(path);
    // A recording (any format: the table reader opens it).
    refused(dir, {"calibrate", path, "--format", "table", "--columns", "x,y,z,qw,qx,qy,qz", "-o", dir.file("t.json")},
            path + ": " + said);
    // A tool file.
    refused(dir,
            {"digitize", kDemo + "sweep_demo.igs.mha", "--tool", "Stylus", "--mode", "sweep", "--tool-file", path, "-o",
             dir.file("s.pcd")},
            path + ": " + said);
    // Landmarks, a mesh and a sweep cloud for registration.
    refused(dir,
            {"register", "--landmarks", path, "--model-landmarks", kDemo + "phantom_landmarks.mrk.json", "-o",
             dir.file("r.json")},
            path + ": " + said);
    refused(dir, {"simulate", "landmarks", "--mesh", path, "-o", dir.file("sim.igs.mha")}, path + ": " + said);
    // A config.
    refused(dir, {"validate", path}, said);
  }
  // The tool file of `pivotal check`, and a folder where a file is expected.
  refused(dir, {"check", dir.file("folder"), kDemo + "pivot_demo.igs.mha"}, dir.file("folder") + ": is a");
  struct stat st {};
  ASSERT_EQ(lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
}

// The peak memory of a child that runs `work`, or -1 when it failed.
long peakKb(const std::function<void()>& work) {
  const pid_t pid = fork();
  if (pid == 0) {
    try {
      work();
    } catch (...) {
      _exit(3);
    }
    _exit(0);
  }
  int status = 0;
  rusage usage{};
  if (pid < 0 || wait4(pid, &status, 0, &usage) != pid) return -1;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? usage.ru_maxrss : -1;
}

TEST(InputFiles, SmallFormatsAreCappedBeforeTheyAreRead) {
  TempDir dir;
  const std::string big = dir.file("big.fcsv");
  {
    std::ofstream f(big);
    f << "# Markups fiducial file version = 4.11\n# CoordinateSystem = LPS\n";
  }
  fs::resize_file(big, std::uintmax_t{1} << 30);  // 1 GiB, sparse
  const std::string small = dir.file("small.fcsv");
  writeFile(small,
            "# Markups fiducial file version = 4.11\n# CoordinateSystem = LPS\n"
            "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n"
            "1,1,2,3,0,0,0,1,1,1,0,A,,\n");
  const long base = peakKb([&] { io::readMarkups(small); });
  ASSERT_GT(base, 0);
  const long refused_kb = peakKb([&] {
    try {
      io::readMarkups(big);
    } catch (const io::InputError& e) {
      if (std::string(e.what()).find("larger than 64 MiB: not a markups or landmark file") != std::string::npos) return;
    }
    _exit(4);
  });
  ASSERT_GT(refused_kb, 0) << "not refused with the cap's message";
  EXPECT_LT(refused_kb, base + 16 * 1024) << "peak " << refused_kb << " kB against " << base << " kB";
  // The same cap on a tool file and a config.
  const std::string tool = dir.file("tool.json");
  fs::copy_file(big, tool);
  PIVOTAL_EXPECT_INPUT_ERROR(io::readSmallFile(tool, "a tool file", std::size_t{16} << 20), tool + ": ",
                             "larger than 16 MiB: not a tool file");
  const CliRun config = runPivotal("validate " + tool);
  EXPECT_EQ(config.code, 2) << config.output;
  EXPECT_NE(config.output.find("more than a config file can be"), std::string::npos) << config.output;
}

// Meshes are large by nature and have no cap, but a text mesh is streamed
// before it is parsed: a 1 GiB sparse .obj or ASCII .vtk is refused at its
// first NUL byte without holding the file, and a .vtk of another format at
// its first line.
TEST(InputFiles, SparseTextMeshesAreRefusedWithoutReadingThemWhole) {
  TempDir dir;
  const std::string obj = dir.file("big.obj");
  writeFile(obj, "# a mesh\nv 0 0 0\n");
  fs::resize_file(obj, std::uintmax_t{1} << 30);
  const std::string vtk = dir.file("big.vtk");
  writeFile(vtk, "# vtk DataFile Version 3.0\nmesh\nASCII\nDATASET POLYDATA\n");
  fs::resize_file(vtk, std::uintmax_t{1} << 30);
  const std::string other = dir.file("other.vtk");
  fs::copy_file(obj, other);
  const std::string small = dir.file("small.obj");
  writeFile(small, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const long base = peakKb([&] { io::readMesh(small); });
  ASSERT_GT(base, 0);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {obj, ":3: binary bytes (a NUL at byte 17) in an OBJ (text) file"},
      {vtk, ":5: binary bytes (a NUL at byte 55) in an ASCII VTK file"},
      {other, ":1: not a VTK legacy file"}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.first);
    const std::string path = c.first;
    const std::string said = c.second;
    const long kb = peakKb([&] {
      try {
        io::readMesh(path);
      } catch (const io::InputError& e) {
        if (std::string(e.what()).find(path + said) != std::string::npos) return;
        std::fprintf(stderr, "%s\n", e.what());
      }
      _exit(4);
    });
    ASSERT_GT(kb, 0) << "not refused with: " << said;
    EXPECT_LT(kb, base + 16 * 1024) << "peak " << kb << " kB against " << base << " kB";
  }
}

}  // namespace
}  // namespace pivotal::test
