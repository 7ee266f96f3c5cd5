// Write failures (a full disk, injected with PIVOTAL_TEST_FAIL_WRITES_AFTER):
// a clear error naming the file, and no partial file that looks complete,
// from the library and from the CLI.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/open_source.h"
#include "test_util.h"

namespace pivotal::test {
namespace {

// Sets the fault for this process while in scope.
class FullDisk {
 public:
  explicit FullDisk(long bytes) { io::setWriteFaultForTesting(bytes); }
  ~FullDisk() { io::setWriteFaultForTesting(-1); }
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

TEST(WriteFaults, RegisterOnAFullDiskExitsTwoWithoutOutput) {
  TempDir dir;
  const std::string landmarks = dir.file("l.csv");
  writeFile(landmarks, "A,0,0,0\nB,80,5,3\nC,10,60,-4\nD,-30,20,40\n");
  const CliRun r = runPivotal("register --landmarks " + landmarks + " --model-landmarks " + landmarks + " -o " +
                                  dir.file("r.json") + " -o " + dir.file("r.tfm"),
                              "PIVOTAL_TEST_FAIL_WRITES_AFTER=10");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("r.json: cannot write: No space left on device"), std::string::npos) << r.output;
  EXPECT_EQ(filesIn(dir), 1u) << r.output;  // the landmarks only
}

// The DimSize count is rewritten at each flush; the rest of a partial file is
// a byte prefix of the complete one.
std::string withoutDimSize(std::string text) {
  const std::string key = "DimSize = 0 0 ";
  const auto at = text.find(key);
  if (at != std::string::npos)
    text.replace(at + key.size(), std::min<std::size_t>(20, text.size() - at - key.size()), "");
  return text;
}

std::vector<io::Frame> framesOf(const std::string& path, std::vector<std::string>* warnings = nullptr) {
  io::SourceSpec spec;
  spec.path = path;
  spec.format = io::SourceFormat::kPlus;
  auto source = io::openSource(spec);
  std::vector<io::Frame> frames = readAll(*source);
  if (warnings != nullptr) *warnings = source->warnings();
  return frames;
}

// `pivotal record` on a full disk: exit 2 naming the output, nothing under
// the output name (it would look complete), and the frames that reached the
// disk kept in OUTPUT.partial: without its closing line (the reader's mark of
// a recording cut short), a byte prefix of the complete recording, read back
// as its first frames exactly. A disk full before any frame leaves nothing.
TEST(WriteFaults, RecordOnAFullDiskKeepsWhatReachedTheDiskAsAPartialFile) {
  TempDir dir;
  const std::string source = std::string(PIVOTAL_SOURCE_DIR) + "/testdata/pivot_demo.igs.mha";
  const std::string full_path = dir.file("full.igs.mha");
  ASSERT_EQ(runPivotal("record " + source + " -q -o " + full_path).code, 0);
  const std::string full = readFile(full_path);
  const std::vector<io::Frame> all = framesOf(full_path);
  ASSERT_GT(all.size(), 100u);
  for (const long limit : {200L, 5000L, 33333L}) {
    SCOPED_TRACE(limit);
    const std::string out = dir.file("r" + std::to_string(limit) + ".igs.mha");
    const CliRun r =
        runPivotal("record " + source + " -q -o " + out, "PIVOTAL_TEST_FAIL_WRITES_AFTER=" + std::to_string(limit));
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("No space left on device"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << r.output;
    const std::string partial = out + ".partial";
    if (limit == 200) {  // inside the header: no frame was captured
      EXPECT_FALSE(std::filesystem::exists(partial));
      continue;
    }
    EXPECT_NE(r.output.find(out + ": not written: "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("kept in " + partial), std::string::npos) << r.output;
    ASSERT_TRUE(std::filesystem::exists(partial)) << r.output;
    const std::string cut = readFile(partial);
    EXPECT_EQ(cut.size(), static_cast<std::size_t>(limit));
    EXPECT_EQ(cut.find("ElementDataFile"), std::string::npos);
    EXPECT_EQ(withoutDimSize(cut), withoutDimSize(full).substr(0, withoutDimSize(cut).size()));
    std::vector<std::string> warnings;
    const std::vector<io::Frame> back = framesOf(partial, &warnings);
    ASSERT_FALSE(back.empty());
    ASSERT_LT(back.size(), all.size());
    for (std::size_t i = 0; i < back.size(); ++i) {
      EXPECT_EQ(back[i].timestamp_s, all[i].timestamp_s) << i;
      EXPECT_TRUE(back[i].tools[0].tracker_from_tool.isApprox(all[i].tools[0].tracker_from_tool, 0.0)) << i;
    }
    ASSERT_FALSE(warnings.empty());
    EXPECT_NE(warnings.back().find("cut short"), std::string::npos) << warnings.back();
  }
}

}  // namespace
}  // namespace pivotal::test
