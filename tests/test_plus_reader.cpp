// PLUS sequence metafile reader: real recordings, hand-made files with known
// content, and broken files (FORMATS.md, "PLUS sequence metafile").

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "io_test_util.h"
#include "pivotal/io/plus_reader.h"
#include "pivotal/io/plus_writer.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::countStatus;
using test::readAll;
using test::TempDir;
using test::writeFile;

const std::string kHeader =
    "ObjectType = Image\n"
    "NDims = 3\n"
    "DimSize = 0 0 2              \n"
    "ElementType = MET_OTHER\n";
const std::string kIdentity = "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1";

// One frame with a Stylus and a Reference pose.
std::string frame(int n, const std::string& stylus, const std::string& stylus_status, double t) {
  char p[32];
  std::snprintf(p, sizeof(p), "Seq_Frame%04d_", n);
  const std::string s(p);
  return s + "StylusToTrackerTransform = " + stylus + "\n" + s + "StylusToTrackerTransformStatus = " + stylus_status +
         "\n" + s + "ReferenceToTrackerTransform = " + kIdentity + "\n" + s +
         "ReferenceToTrackerTransformStatus = OK\n" + s + "Timestamp = " + std::to_string(t) + "\n" + s +
         "ImageStatus = INVALID\n";
}

// Reads a whole file (errors may come from opening or from any frame).
void readToEnd(const std::string& path) {
  PlusSequenceReader reader(path);
  Frame f;
  while (reader.next(f)) {
  }
}

TEST(PlusReader, RealReferenceToRASCalibration) {
  PIVOTAL_REQUIRE_SHARED("plus/ReferenceToRASCalibration.igs.mha");
  const std::string path = (test::sharedData() / "plus/ReferenceToRASCalibration.igs.mha").string();
  PlusSequenceReader reader(path);
  ASSERT_EQ(reader.tools(), (std::vector<std::string>{"ReferenceToTracker", "StylusToTracker"}));
  EXPECT_EQ(reader.declaredFrames(), 93);
  const auto frames = readAll(reader);
  // grep -c '^Seq_Frame[0-9]*_Timestamp' gives 93; grep of
  // '_<Tool>TransformStatus = ' | sort | uniq -c gives 93 OK for each tool.
  ASSERT_EQ(frames.size(), 93u);
  EXPECT_EQ(countStatus(frames, 0, PoseStatus::kOk), 93u);
  EXPECT_EQ(countStatus(frames, 1, PoseStatus::kOk), 93u);
  EXPECT_TRUE(reader.warnings().empty());
  // Seq_Frame0000: lines 17..22; Timestamp = 196.7208142857271.
  EXPECT_EQ(frames[0].line, 17);
  EXPECT_EQ(frames[0].timestamp_s, 196.7208142857271);
  const Pose& stylus0 = frames[0].tools[1].tracker_from_tool;
  EXPECT_EQ(stylus0.translation(), Eigen::Vector3d(19.58, 126.83, -380.09));
  EXPECT_NEAR(stylus0.linear()(0, 0), 0.3903989045413856, 1e-6);  // re-orthonormalized
  EXPECT_NEAR(stylus0.linear()(2, 2), 0.9683560804589189, 1e-6);
  // Seq_Frame0092 (line 571): translation 34.23 88.39 -368.62, Timestamp 202.8664000000073.
  EXPECT_EQ(frames[92].index, 92);
  EXPECT_EQ(frames[92].timestamp_s, 202.8664000000073);
  EXPECT_EQ(frames[92].tools[1].tracker_from_tool.translation(), Eigen::Vector3d(34.23, 88.39, -368.62));
}

TEST(PlusReader, RealWaterTankTrackerBuffer) {
  PIVOTAL_REQUIRE_SHARED("plus/WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha");
  const std::string path =
      (test::sharedData() / "plus/WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha").string();
  PlusSequenceReader reader(path);
  ASSERT_EQ(reader.tools(), (std::vector<std::string>{"ProbeToTracker", "ReferenceToTracker", "StylusToTracker"}));
  const auto frames = readAll(reader);
  // grep -c '^Seq_Frame[0-9]*_Timestamp' gives 801; each of the three
  // '<Tool>TransformStatus = OK' lines occurs 801 times (no INVALID).
  ASSERT_EQ(frames.size(), 801u);
  for (std::size_t t = 0; t < 3; ++t) EXPECT_EQ(countStatus(frames, t, PoseStatus::kOk), 801u) << t;
  EXPECT_TRUE(reader.warnings().empty());
  // Frame 0 starts with FrameNumber at line 16 (ignored), Timestamp 7415.679586
  // (UnfilteredTimestamp 7415.680000 ignored); Probe translation 194.556 -32.4817 5.69268.
  EXPECT_EQ(frames[0].line, 16);
  EXPECT_EQ(frames[0].timestamp_s, 7415.679586);
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(194.556, -32.4817, 5.69268));
  EXPECT_EQ(frames[800].timestamp_s, 7436.385229);
}

TEST(PlusReader, HandMadeFileExactValues) {
  TempDir dir;
  const std::string path = dir.file("a.igs.mha");
  writeFile(path, kHeader + frame(0, "1 0 0 10 0 1 0 20 0 0 1 -30 -0 0 -0 1", "OK", 1.5) +
                      frame(1, "0 -1 0 1e2 1 0 0 2.5E-1 0 0 1 +7 0 0 0 1", "INVALID", 2.25) +
                      "ElementDataFile = LOCAL\n");
  PlusSequenceReader reader(path);
  ASSERT_EQ(reader.tools(), (std::vector<std::string>{"StylusToTracker", "ReferenceToTracker"}));
  EXPECT_EQ(reader.declaredFrames(), 2);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].index, 0);
  EXPECT_EQ(frames[0].line, 5);
  EXPECT_EQ(frames[1].line, 11);
  EXPECT_EQ(frames[0].timestamp_s, 1.5);
  EXPECT_EQ(frames[1].timestamp_s, 2.25);
  EXPECT_EQ(frames[0].tools[0].status, PoseStatus::kOk);
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(10, 20, -30));
  EXPECT_EQ(frames[1].tools[0].status, PoseStatus::kInvalid);
  EXPECT_EQ(frames[1].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(100, 0.25, 7));
  EXPECT_EQ(frames[1].tools[1].status, PoseStatus::kOk);
  EXPECT_TRUE(reader.warnings().empty());
  EXPECT_NE(reader.describe().find(path), std::string::npos);
}

TEST(PlusReader, StatusRules) {
  // Trailing spaces after OK (old files), a missing status field (OK), and
  // any other word (not OK).
  TempDir dir;
  const std::string path = dir.file("s.mha");
  writeFile(path, kHeader + "Seq_Frame0000_ToolToTrackerTransform = " + kIdentity +
                      "\n"
                      "Seq_Frame0000_ToolToTrackerTransformStatus = OK   \n"
                      "Seq_Frame0000_NoStatusToTrackerTransform = " +
                      kIdentity +
                      "\n"
                      "Seq_Frame0001_ToolToTrackerTransform = " +
                      kIdentity +
                      "\n"
                      "Seq_Frame0001_ToolToTrackerTransformStatus = MISSING\n"
                      "Seq_Frame0001_NoStatusToTrackerTransform = " +
                      kIdentity +
                      "\n"
                      "ElementDataFile = LOCAL\n");
  PlusSequenceReader reader(path);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].tools[0].status, PoseStatus::kOk);
  EXPECT_EQ(frames[0].tools[1].status, PoseStatus::kOk);
  EXPECT_EQ(frames[1].tools[0].status, PoseStatus::kInvalid);
  EXPECT_EQ(frames[1].tools[1].status, PoseStatus::kOk);
  // No Timestamp field: frames are timed by index, and describe() says so.
  EXPECT_EQ(frames[1].timestamp_s, 1.0);
  EXPECT_NE(reader.describe().find("frame index"), std::string::npos);
}

TEST(PlusReader, ToolAbsentInLaterFrameIsMissing) {
  TempDir dir;
  const std::string path = dir.file("m.mha");
  writeFile(path, kHeader + frame(0, kIdentity, "OK", 0.0) +
                      "Seq_Frame0001_ReferenceToTrackerTransform = " + kIdentity +
                      "\n"
                      "Seq_Frame0001_Timestamp = 0.1\n" +
                      frame(2, kIdentity, "OK", 0.2) + "ElementDataFile = LOCAL\n");
  PlusSequenceReader reader(path);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[1].tools[0].status, PoseStatus::kMissing);
  EXPECT_EQ(frames[1].tools[1].status, PoseStatus::kOk);
  EXPECT_EQ(frames[2].tools[0].status, PoseStatus::kOk);
}

TEST(PlusReader, OldStyleFieldsWithoutTransformSuffix) {
  TempDir dir;
  const std::string path = dir.file("old.mha");
  writeFile(path,
            "ObjectType = Image\nNDims = 3\nDimSize = 1 1 2\n"
            "CustomFrameFieldNames = Stylus\nDefaultFrameTransformName = StylusToTracker\n"
            "Seq_Frame0000_Stylus = 1 0 0 5 0 1 0 6 0 0 1 7 0 0 0 1\n"
            "Seq_Frame0000_StylusStatus = OK\n"
            "Seq_Frame0000_Label = hello\n"
            "Seq_Frame0000_Timestamp = 3\n"
            "Seq_Frame0001_Stylus = 1 0 0 8 0 1 0 9 0 0 1 10 0 0 0 1\n"
            "Seq_Frame0001_StylusStatus = INVALID\n"
            "Seq_Frame0001_Label = world\n"
            "Seq_Frame0001_Timestamp = 4\n"
            "ElementDataFile = LOCAL\n");
  PlusSequenceReader reader(path);
  ASSERT_EQ(reader.tools(), std::vector<std::string>{"Stylus"});
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].tools[0].status, PoseStatus::kOk);
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(5, 6, 7));
  EXPECT_EQ(frames[1].tools[0].status, PoseStatus::kInvalid);
  EXPECT_EQ(frames[1].timestamp_s, 4.0);
}

TEST(PlusReader, NonFiniteAndNonRigidPosesAreFlaggedNotThrown) {
  TempDir dir;
  const std::string path = dir.file("bad.mha");
  writeFile(path, kHeader +
                      "Seq_Frame0000_AToTrackerTransform = 1 0 0 nan 0 1 0 0 0 0 1 0 0 0 0 1\n"
                      "Seq_Frame0000_BToTrackerTransform = 1 0 0 0 0 1 0 0 0 0 1 inf 0 0 0 1\n"
                      "Seq_Frame0000_CToTrackerTransform = 2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"
                      "Seq_Frame0000_DToTrackerTransform = 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 2\n"
                      "Seq_Frame0000_EToTrackerTransform = -1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"
                      "Seq_Frame0000_FToTrackerTransform = 1.0004 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"
                      "ElementDataFile = LOCAL\n");
  PlusSequenceReader reader(path);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].tools[0].status, PoseStatus::kNonFinite);
  EXPECT_EQ(frames[0].tools[1].status, PoseStatus::kNonFinite);
  EXPECT_EQ(frames[0].tools[2].status, PoseStatus::kNotOrthonormal);  // scaled axis
  EXPECT_EQ(frames[0].tools[3].status, PoseStatus::kNotOrthonormal);  // last row not 0 0 0 1
  EXPECT_EQ(frames[0].tools[4].status, PoseStatus::kNotOrthonormal);  // a reflection
  // Within tolerance (files print few digits): re-orthonormalized, usable.
  EXPECT_EQ(frames[0].tools[5].status, PoseStatus::kOk);
  EXPECT_NEAR(frames[0].tools[5].tracker_from_tool.linear()(0, 0), 1.0, 1e-12);
}

TEST(PlusReader, EmptyFileIsAnError) {
  TempDir dir;
  const std::string path = dir.file("empty.mha");
  writeFile(path, "");
  PIVOTAL_EXPECT_INPUT_ERROR(PlusSequenceReader{path}, path + ": ", "empty file");
}

TEST(PlusReader, MissingFileIsAnError) {
  TempDir dir;
  const std::string path = dir.file("nothere.mha");
  PIVOTAL_EXPECT_INPUT_ERROR(PlusSequenceReader{path}, path + ": ", "no such file");
}

TEST(PlusReader, HeaderOnly) {
  TempDir dir;
  const std::string path = dir.file("h.mha");
  writeFile(path, "ObjectType = Image\nNDims = 3\nDimSize = 0 0 0\nElementDataFile = LOCAL\n");
  PlusSequenceReader reader(path);
  EXPECT_TRUE(reader.tools().empty());
  EXPECT_TRUE(readAll(reader).empty());
  EXPECT_TRUE(reader.warnings().empty());

  const std::string declared = dir.file("h5.mha");
  writeFile(declared, "ObjectType = Image\nNDims = 3\nDimSize = 0 0 5\nElementDataFile = LOCAL\n");
  PlusSequenceReader five(declared);
  EXPECT_TRUE(readAll(five).empty());
  ASSERT_EQ(five.warnings().size(), 1u);
  EXPECT_EQ(five.warnings()[0], declared + ": holds 0 frames but its DimSize declares 5");
}

TEST(PlusReader, CrashLeftFileYieldsCompleteFramesAndSaysSo) {
  // Stale DimSize, no ElementDataFile, the last frame cut after two fields.
  TempDir dir;
  const std::string path = dir.file("crash.igs.mha");
  std::string text = "ObjectType = Image\nNDims = 3\nDimSize = 0 0 1000            \n";
  for (int i = 0; i < 3; ++i) text += frame(i, kIdentity, "OK", i);
  text +=
      "Seq_Frame0003_StylusToTrackerTransform = " + kIdentity + "\nSeq_Frame0003_StylusToTrackerTransformStatus = OK\n";
  writeFile(path, text);
  PlusSequenceReader reader(path);
  EXPECT_EQ(readAll(reader).size(), 3u);
  ASSERT_EQ(reader.warnings().size(), 1u);
  EXPECT_EQ(reader.warnings()[0],
            path +
                ": ends after 3 of 1000 declared frames (no ElementDataFile line: the recording "
                "was cut short); recovered 3; the incomplete last frame (from line 22) was dropped");
}

TEST(PlusReader, TruncatedLastLineIsNotUsed) {
  // The last line stops mid-number: "...0 0 1 -30.5" might have been -30.57.
  TempDir dir;
  const std::string path = dir.file("cut.mha");
  std::string text = kHeader + frame(0, kIdentity, "OK", 0) + frame(1, kIdentity, "OK", 1);
  text += "Seq_Frame0002_StylusToTrackerTransform = 1 0 0 0 0 1 0 0 0 0 1 -30.5";
  writeFile(path, text);
  PlusSequenceReader reader(path);
  EXPECT_EQ(readAll(reader).size(), 2u);
  ASSERT_EQ(reader.warnings().size(), 1u);
  EXPECT_NE(reader.warnings()[0].find("ends after 2 of 2 declared frames"), std::string::npos);
  EXPECT_NE(reader.warnings()[0].find("its last line (17) was cut off and ignored"), std::string::npos)
      << reader.warnings()[0];
}

TEST(PlusReader, CompleteFramesWithoutElementDataFile) {
  TempDir dir;
  const std::string path = dir.file("noend.mha");
  writeFile(path, "ObjectType = Image\n" + frame(0, kIdentity, "OK", 0) + frame(1, kIdentity, "OK", 1));
  PlusSequenceReader reader(path);
  EXPECT_EQ(readAll(reader).size(), 2u);
  ASSERT_EQ(reader.warnings().size(), 1u);
  EXPECT_EQ(reader.warnings()[0],
            path + ": ends after 2 frames (no ElementDataFile line: the recording was cut short); recovered 2");
}

long residentKiB() {
  std::ifstream status("/proc/self/status");
  std::string key;
  long value = -1;
  while (status >> key) {
    if (key == "VmRSS:") {
      status >> value;
      return value;
    }
  }
  return -1;
}

TEST(PlusReader, HugeDimSizeDoesNotGrowMemory) {
  TempDir dir;
  const std::string path = dir.file("huge.mha");
  writeFile(path, "ObjectType = Image\nNDims = 3\nDimSize = 0 0 1000000000000\n" + frame(0, kIdentity, "OK", 0) +
                      frame(1, kIdentity, "OK", 1) + "ElementDataFile = LOCAL\n");
  const long before = residentKiB();
  PlusSequenceReader reader(path);
  EXPECT_EQ(reader.declaredFrames(), std::int64_t{1000000000000});
  EXPECT_EQ(readAll(reader).size(), 2u);
  const long after = residentKiB();
  if (before > 0 && after > 0) {
    EXPECT_LT(after - before, 64 * 1024) << "RSS grew by " << (after - before) << " KiB";
  }
  ASSERT_EQ(reader.warnings().size(), 1u);
  EXPECT_EQ(reader.warnings()[0], path + ": holds 2 frames but its DimSize declares 1000000000000");
}

TEST(PlusReader, ImageBytesAfterElementDataFileAreNotRead) {
  TempDir dir;
  const std::string path = dir.file("image.mha");
  std::string text = "ObjectType = Image\nNDims = 3\nDimSize = 4 4 1\nElementType = MET_UCHAR\n" +
                     frame(0, kIdentity, "OK", 0) + "ElementDataFile = LOCAL\n";
  text += std::string("\0\1\2\3\n\xff\0\0\0\0\0\0\0\0\0\0", 16);
  writeFile(path, text);
  PlusSequenceReader reader(path);
  EXPECT_EQ(readAll(reader).size(), 1u);
  EXPECT_TRUE(reader.warnings().empty());
}

TEST(PlusReader, BinaryFileGivenAsText) {
  TempDir dir;
  const std::string path = dir.file("binary.mha");
  const char bytes[] = "ObjectType = Image\nNDims\0\0\x01\x02 = 3\n";
  writeFile(path, std::string(bytes, sizeof(bytes) - 1));
  PIVOTAL_EXPECT_INPUT_ERROR(PlusSequenceReader{path}, path + ":2: ", "NUL byte");
}

TEST(PlusReader, WrongNumberOfNumbersNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("count.mha");
  writeFile(path, kHeader + frame(0, kIdentity, "OK", 0) + frame(1, "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0", "OK", 1));
  PIVOTAL_EXPECT_INPUT_ERROR(readToEnd(path), path + ":11: ", "expected 16 numbers");
}

TEST(PlusReader, GarbageValueNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("garbage.mha");
  writeFile(path, kHeader + frame(0, "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 x1", "OK", 0));
  PIVOTAL_EXPECT_INPUT_ERROR(PlusSequenceReader{path}, path + ":5: ", "'x1' is not a number");
  const std::string stamp = dir.file("stamp.mha");
  writeFile(stamp, kHeader + "Seq_Frame0000_Timestamp = 12:30\n");
  PIVOTAL_EXPECT_INPUT_ERROR(PlusSequenceReader{stamp}, stamp + ":5: ", "Timestamp");
}

TEST(PlusReader, FramesGoingBackwardsNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("back.mha");
  writeFile(path, kHeader + frame(0, kIdentity, "OK", 0) + frame(2, kIdentity, "OK", 2) + frame(1, kIdentity, "OK", 1));
  PIVOTAL_EXPECT_INPUT_ERROR(readToEnd(path), path + ":17: ", "frame numbers go backwards (frame 1 after frame 2)");
}

TEST(PlusReader, FieldTwiceInAFrameNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("twice.mha");
  writeFile(path,
            kHeader + frame(0, kIdentity, "OK", 0) + frame(1, kIdentity, "OK", 1) + "Seq_Frame0001_Timestamp = 3\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readToEnd(path), path + ":17: ", "appears twice in frame 1");
}

TEST(PlusReader, MalformedLinesNameTheLine) {
  TempDir dir;
  const std::string path = dir.file("malformed.mha");
  writeFile(path, kHeader + "this is not a header line\n");
  PIVOTAL_EXPECT_INPUT_ERROR(PlusSequenceReader{path}, path + ":5: ", "Key = Value");
  writeFile(path, kHeader + "Seq_FrameX_Timestamp = 1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(PlusSequenceReader{path}, path + ":5: ", "malformed frame field");
}

TEST(PlusReader, CrlfAndByteOrderMark) {
  TempDir dir;
  std::string text = kHeader + frame(0, "1 0 0 1 0 1 0 2 0 0 1 3 0 0 0 1", "OK", 0.5) + frame(1, kIdentity, "OK", 1) +
                     "ElementDataFile = LOCAL\n";
  std::string crlf = "\xEF\xBB\xBF";
  for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const std::string path = dir.file("crlf.mha");
  writeFile(path, crlf);
  PlusSequenceReader reader(path);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].tools[0].status, PoseStatus::kOk);
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(frames[0].timestamp_s, 0.5);
  EXPECT_EQ(frames[1].line, 11);
  EXPECT_TRUE(reader.warnings().empty());
}

TEST(PlusReader, AbsurdlyLongLineNamesTheLine) {
  TempDir dir;
  const std::string path = dir.file("long.mha");
  writeFile(path, kHeader + "Comment = " + std::string(3 << 20, 'x') + "\n");
  PIVOTAL_EXPECT_INPUT_ERROR(PlusSequenceReader{path}, path + ":5: ", "longer than 1 MiB");
}

// A file of many megabytes crosses the reader's chunks (and its read-ahead);
// frames and line numbers stay exact across them.
TEST(PlusReader, LargeFileAcrossChunks) {
  TempDir dir;
  const std::string path = dir.file("large.igs.mha");
  const int n = 30000;  // about 17 MB
  {
    PlusSequenceWriter writer(path, {"StylusToTracker", "ReferenceToTracker"});
    Frame f;
    f.tools.resize(2);
    for (int i = 0; i < n; ++i) {
      f.timestamp_s = 1e9 + 0.01 * i;
      f.tools[0].tracker_from_tool.translation() = Eigen::Vector3d(i, -i, 0.125 * i);
      f.tools[0].status = i % 7 == 0 ? PoseStatus::kInvalid : PoseStatus::kOk;
      f.tools[1].status = PoseStatus::kOk;
      writer.write(f);
    }
    writer.close();
  }
  PlusSequenceReader reader(path);
  Frame f;
  std::int64_t count = 0;
  std::int64_t invalid = 0;
  while (reader.next(f)) {
    ASSERT_EQ(f.index, count);
    ASSERT_EQ(f.line, 17 + 6 * count);  // 16 header lines, 6 lines per frame
    ASSERT_EQ(f.timestamp_s, 1e9 + 0.01 * static_cast<double>(count));
    ASSERT_EQ(f.tools[0].tracker_from_tool.translation().x(), static_cast<double>(count));
    if (f.tools[0].status == PoseStatus::kInvalid) ++invalid;
    ++count;
  }
  EXPECT_EQ(count, n);
  EXPECT_EQ(invalid, (n + 6) / 7);
  EXPECT_TRUE(reader.warnings().empty());

  // A broken line far into the file is reported with its own line number.
  std::string text = test::readFile(path);
  const std::string target = "Seq_Frame25000_Timestamp = ";
  const std::size_t at = text.find(target);
  ASSERT_NE(at, std::string::npos);
  text.replace(at + target.size(), 1, "?");
  writeFile(path, text);
  PIVOTAL_EXPECT_INPUT_ERROR(readToEnd(path), path + ":" + std::to_string(17 + 6 * 25000 + 4) + ": ", "Timestamp");
}

}  // namespace
}  // namespace pivotal::io
