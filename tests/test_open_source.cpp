// Opening sources by format or by looking at them, and picking one tool's
// poses (optionally relative to a reference) out of a source.

#include <gtest/gtest.h>

#include <filesystem>

#include "io_test_util.h"
#include "pivotal/io/open_source.h"
#include "pivotal/io/plus_writer.h"
#include "pivotal/io/tool_stream.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::readAll;
using test::TempDir;
using test::writeFile;

const std::string kMatrix = "1 0 0 1\n0 1 0 2\n0 0 1 3\n0 0 0 1\n";
const std::string kPlus =
    "ObjectType = Image\nNDims = 3\nDimSize = 0 0 1\n"
    "Seq_Frame0000_StylusToTrackerTransform = 1 0 0 1 0 1 0 2 0 0 1 3 0 0 0 1\n"
    "Seq_Frame0000_Timestamp = 4\nElementDataFile = LOCAL\n";

std::unique_ptr<FrameSource> open(const std::string& path, std::string* picked = nullptr,
                                  const std::string& format = "auto", const std::string& columns = {}) {
  SourceSpec spec;
  spec.path = path;
  spec.format = parseSourceFormat(format, path);
  spec.columns = columns;
  return openSource(spec, picked);
}

TEST(OpenSource, PlusByExtensionAnyCase) {
  TempDir dir;
  for (const char* name : {"a.igs.mha", "b.SEQ.MHA", "c.mhd"}) {
    writeFile(dir.file(name), kPlus);
    std::string picked;
    auto source = open(dir.file(name), &picked);
    EXPECT_EQ(picked.rfind("PLUS sequence metafile (extension .", 0), 0u) << picked;
    EXPECT_EQ(source->tools(), std::vector<std::string>{"StylusToTracker"});
  }
}

TEST(OpenSource, PlusByContent) {
  TempDir dir;
  writeFile(dir.file("recording.txt"), kPlus);
  std::string picked;
  auto source = open(dir.file("recording.txt"), &picked);
  EXPECT_EQ(picked, "PLUS sequence metafile (first line ObjectType = ...)");
  EXPECT_EQ(readAll(*source).size(), 1u);
}

TEST(OpenSource, FolderAndFourNumbersPerLineAreMatrices) {
  TempDir dir;
  writeFile(dir.file("m.txt"), kMatrix + kMatrix);
  std::string picked;
  auto file = open(dir.file("m.txt"), &picked);
  EXPECT_EQ(picked, "4x4 matrix text (lines of 4 numbers)");
  EXPECT_EQ(readAll(*file).size(), 2u);
  const std::filesystem::path folder = dir.path() / "poses";
  std::filesystem::create_directories(folder);
  writeFile((folder / "1.txt").string(), kMatrix);
  auto many = open(folder.string(), &picked);
  EXPECT_EQ(picked, "folder of 4x4 matrix files (a folder: one matrix per file)");
  EXPECT_EQ(readAll(*many).size(), 1u);
}

TEST(OpenSource, SevenNumbersNeedColumns) {
  TempDir dir;
  const std::string path = dir.file("poses.csv");
  writeFile(path, "1,2,3,0,0,0,1\n4,5,6,0,0,0,1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(
      open(path), path + ": ",
      "cannot tell the column layout: 7 numbers per line; give --columns, e.g. x,y,z,qx,qy,qz,qw");
  std::string picked;
  auto source = open(path, &picked, "auto", "x,y,z,qx,qy,qz,qw");
  EXPECT_EQ(picked, "pose table with columns x,y,z,qx,qy,qz,qw (--columns given)");
  EXPECT_EQ(source->tools(), std::vector<std::string>{"ToolToTracker"});
  EXPECT_EQ(readAll(*source).size(), 2u);
}

TEST(OpenSource, SniffingProblemsNameTheLine) {
  TempDir dir;
  const std::string path = dir.file("mixed.txt");
  writeFile(path, "1 2 3 4\n# c\n1 2 3 4 5\n");
  PIVOTAL_EXPECT_INPUT_ERROR(open(path), path + ":3: ", "5 numbers here, 4 at line 1");
  writeFile(path, "hello world\n");
  PIVOTAL_EXPECT_INPUT_ERROR(open(path), path + ":1: ", "cannot tell the format");
  writeFile(path, "# only comments\n\n");
  PIVOTAL_EXPECT_INPUT_ERROR(open(path), path + ": ", "holds no data lines");
}

TEST(OpenSource, PathProblems) {
  TempDir dir;
  const std::string missing = dir.file("missing.mha");
  PIVOTAL_EXPECT_INPUT_ERROR(open(missing), missing + ": ", "no such file or folder");
  const std::string empty = dir.file("empty.txt");
  writeFile(empty, "");
  PIVOTAL_EXPECT_INPUT_ERROR(open(empty), empty + ": ", "empty file");
  const std::string folder = dir.path().string();
  PIVOTAL_EXPECT_INPUT_ERROR(open(folder, nullptr, "plus"), folder + ": ", "is a folder, expected a PLUS");
  PIVOTAL_EXPECT_INPUT_ERROR(open(folder, nullptr, "table", "x,y,z,qx,qy,qz,qw"), folder + ": ", "is a folder");
  writeFile(dir.file("a.mha"), kPlus);
  PIVOTAL_EXPECT_INPUT_ERROR(open(dir.file("a.mha"), nullptr, "hdf5"), dir.file("a.mha") + ": ",
                             "unknown format 'hdf5'");
  PIVOTAL_EXPECT_INPUT_ERROR(open(dir.file("a.mha"), nullptr, "table"), dir.file("a.mha") + ": ", "give --columns");
  writeFile(dir.file("b.seq.nrrd"), "NRRD?\n");
  PIVOTAL_EXPECT_INPUT_ERROR(open(dir.file("b.seq.nrrd")), dir.file("b.seq.nrrd") + ":1: ", "NRRD magic line");
  SourceSpec spec;
  spec.path = dir.file("a.mha");
  spec.units = LengthUnit::kInch;
  PIVOTAL_EXPECT_INPUT_ERROR(openSource(spec), dir.file("a.mha") + ": ", "apply to tables only");
}

TEST(OpenSource, ExplicitFormats) {
  TempDir dir;
  writeFile(dir.file("m.dat"), kMatrix);
  std::string picked;
  EXPECT_EQ(readAll(*open(dir.file("m.dat"), &picked, "matrix")).size(), 1u);
  EXPECT_EQ(picked, "4x4 matrix text (--format matrix)");
  writeFile(dir.file("p.log"), kPlus);
  EXPECT_EQ(readAll(*open(dir.file("p.log"), &picked, "plus")).size(), 1u);
  EXPECT_EQ(picked, "PLUS sequence metafile (--format plus)");
}

// The format table: its names are what --format and the config accept, in
// the order messages list them; each reads back as itself.
TEST(SourceFormats, OneTableNamesEveryFormat) {
  EXPECT_EQ(sourceFormatNames(), (std::vector<std::string>{"auto", "plus", "nrrd", "ndi", "table", "matrix"}));
  for (const SourceFormatName& f : sourceFormats()) {
    EXPECT_EQ(findSourceFormat(f.name), f.value) << f.name;
    EXPECT_STREQ(toString(f.value), f.name);
    EXPECT_NE(std::string(f.description), "") << f.name;
  }
  EXPECT_FALSE(findSourceFormat("PLUS").has_value());
  EXPECT_EQ(parseSourceFormat("PLUS", "x.mha"), SourceFormat::kPlus);  // as typed: any case
  EXPECT_EQ(parseSourceFormat("", "x.mha"), SourceFormat::kAuto);
  EXPECT_EQ(parseSourceFormat("igtl", "igtl://localhost:18944"), SourceFormat::kAuto);
  PIVOTAL_EXPECT_INPUT_ERROR(parseSourceFormat("igtl", "x.mha"),
                             "x.mha: ", "unknown format 'igtl' (auto, plus, nrrd, ndi, table or matrix)");
  EXPECT_TRUE(readsFolders(SourceFormat::kAuto));
  EXPECT_TRUE(readsFolders(SourceFormat::kMatrix));
  EXPECT_FALSE(readsFolders(SourceFormat::kPlus));
  EXPECT_FALSE(readsFolders(SourceFormat::kTable));
}

TEST(LengthUnits, OneTableOfNamesAndFactors) {
  EXPECT_EQ(lengthUnitNames(), (std::vector<std::string>{"mm", "cm", "m", "in"}));
  EXPECT_DOUBLE_EQ(millimetresPer(LengthUnit::kInch), 25.4);
  EXPECT_DOUBLE_EQ(millimetresPer(LengthUnit::kMetre), 1000.0);
  EXPECT_EQ(parseLengthUnit(std::string_view("cm")), LengthUnit::kCentimetre);
  EXPECT_FALSE(parseLengthUnit(std::string_view("CM")).has_value());
  EXPECT_EQ(parseLengthUnit(std::string("CM"), "t.txt"), LengthUnit::kCentimetre);
  PIVOTAL_EXPECT_INPUT_ERROR(parseLengthUnit(std::string("inch"), "t.txt"),
                             "t.txt: ", "unknown units 'inch' (mm, cm, m or in)");
  for (const LengthUnitRow& u : kLengthUnits) EXPECT_EQ(parseLengthUnit(std::string_view(toString(u.value))), u.value);
}

TEST(ResolveTool, ExactThenTrackerThenReference) {
  const std::vector<std::string> names{"StylusToReference", "StylusToTracker", "Probe", "ReferenceToTracker"};
  EXPECT_EQ(resolveTool(names, "StylusToReference", "src"), 0u);
  EXPECT_EQ(resolveTool(names, "Stylus", "src"), 1u);
  EXPECT_EQ(resolveTool(names, "Probe", "src"), 2u);
  EXPECT_EQ(resolveTool({"PointerToReference"}, "Pointer", "src"), 0u);
  PIVOTAL_EXPECT_INPUT_ERROR(resolveTool(names, "Needle", "rec.mha"), "rec.mha: ",
                             "no tool 'Needle' (the source has: StylusToReference, StylusToTracker, Probe, "
                             "ReferenceToTracker)");
}

// A recording with known poses: reference_from_stylus must be
// inverse(tracker_from_reference) * tracker_from_stylus.
class ToolStreamTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.file("two.igs.mha");
    PlusSequenceWriter writer(path_, {"StylusToTracker", "ReferenceToTracker"});
    for (int i = 0; i < 3; ++i) {
      Frame f;
      f.timestamp_s = 10.0 + i;
      f.tools.resize(2);
      f.tools[0].tracker_from_tool =
          Eigen::Translation3d(1.0 + i, 2, 3) * Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d::UnitX());
      f.tools[0].status = PoseStatus::kOk;
      f.tools[1].tracker_from_tool =
          Eigen::Translation3d(-5, 0, 100) * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ());
      f.tools[1].status = i == 2 ? PoseStatus::kInvalid : PoseStatus::kOk;
      frames_.push_back(f);
      writer.write(f);
    }
    writer.close();
  }
  std::unique_ptr<FrameSource> source() const { return open(path_); }

  TempDir dir_;
  std::string path_;
  std::vector<Frame> frames_;
};

TEST_F(ToolStreamTest, TrackerPoses) {
  ToolStream stream(source(), "Stylus");
  EXPECT_EQ(stream.toolPoseName(), "StylusToTracker");
  EXPECT_EQ(stream.frameName(), "tracker");
  TrackedPose p;
  int n = 0;
  while (stream.next(p)) {
    EXPECT_EQ(p.index, n);
    EXPECT_EQ(p.timestamp_s, 10.0 + n);
    EXPECT_EQ(p.status, PoseStatus::kOk);
    EXPECT_LT((p.pose.matrix() - frames_[static_cast<std::size_t>(n)].tools[0].tracker_from_tool.matrix()).norm(),
              1e-12);
    ++n;
  }
  EXPECT_EQ(n, 3);
}

TEST_F(ToolStreamTest, RelativeToReference) {
  ToolStream stream(source(), "Stylus", "Reference");
  EXPECT_EQ(stream.toolPoseName(), "StylusToReference");
  EXPECT_EQ(stream.frameName(), "Reference");
  TrackedPose p;
  for (std::size_t i = 0; i < 3; ++i) {
    ASSERT_TRUE(stream.next(p));
    if (i == 2) {
      EXPECT_EQ(p.status, PoseStatus::kInvalid);  // the reference was not OK
      continue;
    }
    EXPECT_EQ(p.status, PoseStatus::kOk);
    const Pose expected = frames_[i].tools[1].tracker_from_tool.inverse() * frames_[i].tools[0].tracker_from_tool;
    EXPECT_LT((p.pose.matrix() - expected.matrix()).norm(), 1e-12);
  }
  EXPECT_FALSE(stream.next(p));
}

TEST_F(ToolStreamTest, ToolNameRequiredWithSeveralTools) {
  PIVOTAL_EXPECT_INPUT_ERROR(ToolStream(source(), ""), "PLUS sequence metafile " + path_,
                             "name the tool (--tool): the source has StylusToTracker, ReferenceToTracker");
  PIVOTAL_EXPECT_INPUT_ERROR(ToolStream(source(), "Needle"), "PLUS sequence metafile " + path_, "no tool 'Needle'");
  PIVOTAL_EXPECT_INPUT_ERROR(ToolStream(source(), "Stylus", "Stylus"), "PLUS sequence metafile " + path_, "same pose");
}

TEST(ToolStream, SingleToolNeedsNoName) {
  TempDir dir;
  writeFile(dir.file("m.txt"), kMatrix);
  ToolStream stream(open(dir.file("m.txt")), "");
  EXPECT_EQ(stream.toolPoseName(), "ToolToTracker");
  TrackedPose p;
  ASSERT_TRUE(stream.next(p));
  EXPECT_EQ(p.pose.translation(), Eigen::Vector3d(1, 2, 3));
}

TEST(ToolStream, SourceCarryingToolToReferenceIsUsedDirectly) {
  TempDir dir;
  const std::string path = dir.file("rel.mha");
  writeFile(path,
            "ObjectType = Image\n"
            "Seq_Frame0000_StylusToReferenceTransform = 1 0 0 7 0 1 0 8 0 0 1 9 0 0 0 1\n"
            "Seq_Frame0000_ReferenceToTrackerTransform = 1 0 0 100 0 1 0 0 0 0 1 0 0 0 0 1\n"
            "ElementDataFile = LOCAL\n");
  ToolStream stream(open(path), "Stylus", "Reference");
  EXPECT_EQ(stream.toolPoseName(), "StylusToReference");
  TrackedPose p;
  ASSERT_TRUE(stream.next(p));
  EXPECT_EQ(p.pose.translation(), Eigen::Vector3d(7, 8, 9));
}

}  // namespace
}  // namespace pivotal::io
