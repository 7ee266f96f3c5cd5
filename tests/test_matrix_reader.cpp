// 4x4 matrix text: one file of consecutive matrices, or a folder of files with
// one matrix each (FORMATS.md, "4×4 matrix text").

#include <gtest/gtest.h>

#include <filesystem>

#include "io_test_util.h"
#include "pivotal/io/matrix_reader.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::readAll;
using test::TempDir;
using test::writeFile;

const std::string kRotZ90 = "0 -1 0 10\n1 0 0 20\n0 0 1 30\n0 0 0 1\n";

TEST(MatrixReader, FileOfConsecutiveMatrices) {
  TempDir dir;
  const std::string path = dir.file("m.txt");
  writeFile(path, "# pivot recording\n" + kRotZ90 + "\n\n1,0,0,-1\n0,1,0,-2\n0,0,1,-3\n-0,0,0,1\n# next\n" +
                      "1 0 0 0\r\n0 1 0 0\t\r\n0 0 1 0\r\n0 0 0 1");
  MatrixReader reader(path, "Pointer");
  EXPECT_EQ(reader.tools(), std::vector<std::string>{"PointerToTracker"});
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 3u);
  Eigen::Matrix4d expected;
  expected << 0, -1, 0, 10, 1, 0, 0, 20, 0, 0, 1, 30, 0, 0, 0, 1;
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.matrix(), expected);
  EXPECT_EQ(frames[0].tools[0].status, PoseStatus::kOk);
  EXPECT_EQ(frames[1].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(-1, -2, -3));
  EXPECT_EQ(frames[0].line, 2);
  EXPECT_EQ(frames[1].line, 8);
  EXPECT_EQ(frames[2].line, 13);
  EXPECT_EQ(frames[2].timestamp_s, 2.0);  // frame index, in seconds
  EXPECT_NE(reader.describe().find("frame index"), std::string::npos);
}

TEST(MatrixReader, NonRigidRotationIsFlagged) {
  TempDir dir;
  const std::string path = dir.file("s.txt");
  writeFile(path, "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\nnan 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  MatrixReader reader(path);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].tools[0].status, PoseStatus::kNotOrthonormal);
  EXPECT_EQ(frames[1].tools[0].status, PoseStatus::kNonFinite);
}

TEST(MatrixReader, BadLastRowNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("r.txt");
  writeFile(path, kRotZ90 + "\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n");
  MatrixReader reader(path);
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(reader), path + ":9: ", "last row of a 4x4 pose must be 0 0 0 1");
}

TEST(MatrixReader, WrongCountOfNumbersNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("c.txt");
  writeFile(path, "1 0 0 0\n0 1 0\n");
  MatrixReader reader(path);
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(reader), path + ":2: ", "expected 4 numbers");
  writeFile(path, "1 0 0 0\n0 1 0 zero\n");
  MatrixReader garbage(path);
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(garbage), path + ":2: ", "'zero' is not a number");
}

TEST(MatrixReader, FileEndingInsideAMatrixNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("e.txt");
  writeFile(path, kRotZ90 + "1 0 0 0\n0 1 0 0\n");
  MatrixReader reader(path);
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(reader), path + ":6: ", "ends inside a 4x4 matrix (2 of its 4 rows)");
}

TEST(MatrixReader, EmptyFileIsAnError) {
  TempDir dir;
  const std::string path = dir.file("empty.txt");
  writeFile(path, "");
  PIVOTAL_EXPECT_INPUT_ERROR(MatrixReader{path}, path + ": ", "empty file");
}

TEST(MatrixReader, NaturalOrder) {
  EXPECT_TRUE(naturalLess("2.txt", "10.txt"));
  EXPECT_FALSE(naturalLess("10.txt", "2.txt"));
  EXPECT_TRUE(naturalLess("pose_9", "pose_10"));
  EXPECT_TRUE(naturalLess("a", "b"));
  EXPECT_TRUE(naturalLess("007", "8"));
  EXPECT_TRUE(naturalLess("07", "7"));  // same value: plain comparison decides
  EXPECT_FALSE(naturalLess("x1", "x1"));
}

TEST(MatrixReader, FolderInNaturalOrder) {
  TempDir dir;
  const std::filesystem::path folder = dir.path() / "poses";
  std::filesystem::create_directories(folder);
  for (int i : {10, 2, 1}) {
    writeFile((folder / (std::to_string(i) + ".txt")).string(),
              "1 0 0 " + std::to_string(i) + "\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  }
  writeFile((folder / ".hidden").string(), "not a matrix");
  MatrixReader reader(folder.string());
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation().x(), 1.0);
  EXPECT_EQ(frames[1].tools[0].tracker_from_tool.translation().x(), 2.0);
  EXPECT_EQ(frames[2].tools[0].tracker_from_tool.translation().x(), 10.0);
  EXPECT_EQ(frames[2].timestamp_s, 2.0);
  EXPECT_NE(reader.describe().find("3 files"), std::string::npos);
}

TEST(MatrixReader, FolderNamedByNanosecondTimestamps) {
  // As scikit-surgery records pivot data.
  TempDir dir;
  for (const char* name : {"1700000000123456789.txt", "1700000000223456789.txt", "999999999999999999.txt"})
    writeFile(dir.file(name), kRotZ90);
  MatrixReader reader(dir.path().string());
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_DOUBLE_EQ(frames[0].timestamp_s, 999999999.999999999);
  EXPECT_DOUBLE_EQ(frames[1].timestamp_s, 1700000000.123456789);
  EXPECT_NEAR(frames[2].timestamp_s - frames[1].timestamp_s, 0.1, 1e-6);
  EXPECT_NE(reader.describe().find("file names"), std::string::npos);
}

TEST(MatrixReader, FolderFileWithTwoMatricesIsAnError) {
  TempDir dir;
  const std::string file = dir.file("1.txt");
  writeFile(file, kRotZ90 + kRotZ90);
  MatrixReader reader(dir.path().string());
  PIVOTAL_EXPECT_INPUT_ERROR(readAll(reader), file + ":5: ", "one 4x4 matrix per file");
}

TEST(MatrixReader, EmptyFolderIsAnError) {
  TempDir dir;
  PIVOTAL_EXPECT_INPUT_ERROR(MatrixReader{dir.path().string()}, dir.path().string() + ": ", "holds no matrix files");
}

}  // namespace
}  // namespace pivotal::io
