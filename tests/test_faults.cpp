// Write failures (a full disk, injected with PIVOTAL_TEST_FAIL_WRITES_AFTER):
// a clear error naming the file, and no partial file that looks complete,
// from the library and from the CLI.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "test_util.h"

namespace pivotal::test {
namespace {

// Sets the fault for this process while in scope.
class FullDisk {
 public:
  explicit FullDisk(long bytes) { ::setenv("PIVOTAL_TEST_FAIL_WRITES_AFTER", std::to_string(bytes).c_str(), 1); }
  ~FullDisk() { ::unsetenv("PIVOTAL_TEST_FAIL_WRITES_AFTER"); }
  FullDisk(const FullDisk&) = delete;
  FullDisk& operator=(const FullDisk&) = delete;
};

std::size_t filesIn(const TempDir& dir) {
  std::size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) n += e.is_regular_file() ? 1 : 0;
  return n;
}

TEST(WriteFaults, AFullDiskLeavesNoFileAndNamesIt) {
  TempDir dir;
  const std::string path = dir.file("out.json");
  {
    const FullDisk disk(100);
    const std::string error = inputErrorOf([&] { io::writeFileAtomic(path, std::string(10000, 'x')); });
    EXPECT_NE(error.find(path + ": cannot write: No space left on device"), std::string::npos) << error;
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_EQ(filesIn(dir), 0u) << "the temporary file was left behind";
}

TEST(WriteFaults, AFailedRewriteKeepsThePreviousCompleteFile) {
  TempDir dir;
  const std::string path = dir.file("out.json");
  io::writeFileAtomic(path, "{\"complete\": true}\n");
  {
    const FullDisk disk(3);
    EXPECT_THROW(io::writeFileAtomic(path, std::string(5000, 'y')), io::InputError);
  }
  EXPECT_EQ(readFile(path), "{\"complete\": true}\n");
  EXPECT_EQ(filesIn(dir), 1u);
}

TEST(WriteFaults, CalibrateOnAFullDiskExitsTwoWithoutOutput) {
  TempDir dir;
  const CliRun r = runPivotal("calibrate " + std::string(PIVOTAL_SOURCE_DIR) + "/testdata/pivot_demo.igs.mha -o " +
                                  dir.file("t.json") + " -o " + dir.file("t.xml"),
                              "PIVOTAL_TEST_FAIL_WRITES_AFTER=64");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(dir.file("t.json") + ": cannot write: No space left on device"), std::string::npos)
      << r.output;
  EXPECT_EQ(filesIn(dir), 0u) << r.output;
}

TEST(WriteFaults, DigitizeCloudOnAFullDiskExitsTwoWithoutOutput) {
  TempDir dir;
  const std::string tool = dir.file("tool.json");
  writeFile(tool, R"({"tip_offset_mm": [1, 2, -150]})");
  const CliRun r = runPivotal("digitize " + std::string(PIVOTAL_SOURCE_DIR) +
                                  "/testdata/sweep_demo.igs.mha --tool Stylus --mode sweep --tool-file " + tool +
                                  " -o " + dir.file("s.pcd") + " -o " + dir.file("s.ply"),
                              "PIVOTAL_TEST_FAIL_WRITES_AFTER=1000");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("s.pcd: cannot write: No space left on device"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir.file("s.pcd")));
  EXPECT_FALSE(std::filesystem::exists(dir.file("s.ply")));
  EXPECT_EQ(filesIn(dir), 1u) << r.output;  // the tool file only: no temporary files left
}

}  // namespace
}  // namespace pivotal::test
