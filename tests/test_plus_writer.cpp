// PLUS sequence metafile writer: the header PLUS and 3D Slicer expect, exact
// round trips through the reader, and files cut short.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>

#include "io_test_util.h"
#include "pivotal/io/plus_reader.h"
#include "pivotal/io/plus_writer.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::readAll;
using test::readFile;
using test::TempDir;

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

Frame randomFrame(std::mt19937_64& rng, std::size_t tools, std::int64_t i) {
  std::normal_distribution<double> n(0.0, 1.0);
  Frame f;
  f.timestamp_s = 1778067471.318767388 + 0.0166 * static_cast<double>(i);
  for (std::size_t t = 0; t < tools; ++t) {
    ToolSample s;
    if ((i + static_cast<std::int64_t>(t)) % 5 == 0) {
      // Invalid poses keep whatever numbers they hold: any double must survive.
      for (int k = 0; k < 16; ++k) s.tracker_from_tool.matrix()(k / 4, k % 4) = n(rng) * std::pow(10.0, n(rng) * 20);
      s.tracker_from_tool.matrix()(0, 1) = -0.0;
      s.tracker_from_tool.matrix()(0, 2) = 5e-324;
      s.status = PoseStatus::kInvalid;
    } else {
      s.tracker_from_tool.setIdentity();
      s.tracker_from_tool.linear() = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
      s.tracker_from_tool.translation() = Eigen::Vector3d(n(rng), n(rng), n(rng)) * 500.0;
      s.status = PoseStatus::kOk;
    }
    f.tools.push_back(s);
  }
  return f;
}

TEST(PlusWriter, FieldNames) {
  EXPECT_EQ(plusTransformField("StylusToTracker"), "StylusToTrackerTransform");
  EXPECT_EQ(plusTransformField("StylusToReference"), "StylusToReferenceTransform");
  EXPECT_EQ(plusTransformField("Stylus"), "StylusToTrackerTransform");
  EXPECT_EQ(plusTransformField("Tool"), "ToolToTrackerTransform");  // "To" of "Tool" is not a separator
  EXPECT_EQ(plusTransformField("Tomato"), "TomatoToTrackerTransform");
}

TEST(PlusWriter, HeaderAsPlusAndSlicerExpect) {
  TempDir dir;
  const std::string path = dir.file("h.igs.mha");
  PlusSequenceWriter writer(path, {"StylusToTracker", "Reference"});
  Frame f;
  f.tools.resize(2);
  f.tools[0].status = PoseStatus::kOk;
  f.tools[1].status = PoseStatus::kMissing;
  f.timestamp_s = 12.5;
  writer.write(f);
  writer.write(f);
  writer.close();
  EXPECT_EQ(writer.framesWritten(), 2);
  const std::string text = readFile(path);
  for (const char* line :
       {"ObjectType = Image\n", "NDims = 3\n", "AnatomicalOrientation = RAI\n", "BinaryData = True\n",
        "BinaryDataByteOrderMSB = False\n", "CompressedData = False\n", "ElementSpacing = 1 1 1\n", "Offset = 0 0 0\n",
        "TransformMatrix = 1 0 0 0 1 0 0 0 1\n", "ElementType = MET_UCHAR\n", "Kinds = domain domain list\n",
        "Seq_Frame0000_StylusToTrackerTransform = 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n",
        "Seq_Frame0000_StylusToTrackerTransformStatus = OK\n",
        "Seq_Frame0000_ReferenceToTrackerTransformStatus = INVALID\n", "Seq_Frame0001_Timestamp = 12.5\n",
        "Seq_Frame0001_ImageStatus = INVALID\n"})
    EXPECT_NE(text.find(line), std::string::npos) << line;
  EXPECT_EQ(text.rfind("ObjectType = Image\n", 0), 0u);
  // DimSize is padded so that it can be rewritten in place.
  EXPECT_NE(text.find("DimSize = 0 0 2" + std::string(19, ' ') + "\n"), std::string::npos);
  const std::string closing = "ElementDataFile = LOCAL\n";
  EXPECT_EQ(text.substr(text.size() - closing.size()), closing);
  EXPECT_EQ(text.find(closing), text.size() - closing.size());
}

TEST(PlusWriter, RoundTripIsExact) {
  TempDir dir;
  const std::string path = dir.file("rt.igs.mha");
  std::mt19937_64 rng(42);
  std::vector<Frame> written;
  {
    PlusSequenceWriter writer(path, {"StylusToTracker", "ReferenceToTracker", "Probe"});
    for (int i = 0; i < 200; ++i) {
      written.push_back(randomFrame(rng, 3, i));
      writer.write(written.back());
    }
    writer.close();
  }
  PlusSequenceReader reader(path);
  EXPECT_EQ(reader.tools(), (std::vector<std::string>{"StylusToTracker", "ReferenceToTracker", "ProbeToTracker"}));
  EXPECT_EQ(reader.declaredFrames(), 200);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), written.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_TRUE(sameBits(frames[i].timestamp_s, written[i].timestamp_s))
        << i << ": " << frames[i].timestamp_s << " vs " << written[i].timestamp_s;
    for (std::size_t t = 0; t < 3; ++t) {
      const ToolSample& a = frames[i].tools[t];
      const ToolSample& b = written[i].tools[t];
      ASSERT_EQ(a.status, b.status) << i << " " << t;
      // OK rotations are polished to orthonormal on reading (pivotal::sanitizePose),
      // which may move their last bit; every other number comes back exactly.
      const bool polished = a.status == PoseStatus::kOk;
      for (int k = 0; k < 16; ++k) {
        const double got = a.tracker_from_tool.matrix()(k / 4, k % 4);
        const double put = b.tracker_from_tool.matrix()(k / 4, k % 4);
        if (polished && k % 4 != 3 && k < 12) {
          ASSERT_NEAR(got, put, 1e-15) << "frame " << i << " tool " << t << " entry " << k;
        } else {
          ASSERT_TRUE(sameBits(got, put))
              << "frame " << i << " tool " << t << " entry " << k << ": " << got << " vs " << put;
        }
      }
    }
  }
  EXPECT_TRUE(reader.warnings().empty());
}

TEST(PlusWriter, NonFiniteNumbersRoundTrip) {
  TempDir dir;
  const std::string path = dir.file("nan.mha");
  Frame f;
  f.tools.resize(1);
  f.tools[0].tracker_from_tool.matrix()(0, 3) = std::numeric_limits<double>::quiet_NaN();
  f.tools[0].tracker_from_tool.matrix()(1, 3) = -std::numeric_limits<double>::infinity();
  f.tools[0].status = PoseStatus::kOk;  // written OK, found non-finite on reading
  {
    PlusSequenceWriter writer(path, {"Stylus"});
    writer.write(f);
    writer.close();
  }
  PlusSequenceReader reader(path);
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].tools[0].status, PoseStatus::kNonFinite);
}

TEST(PlusWriter, FileCutShortAfterFlushIsRecovered) {
  TempDir dir;
  const std::string path = dir.file("live.igs.mha");
  std::mt19937_64 rng(3);
  PlusSequenceWriter writer(path, {"StylusToTracker"});
  for (int i = 0; i < 5; ++i) writer.write(randomFrame(rng, 1, i + 1));
  writer.flush();
  // As a crash would leave it: flushed frames, no ElementDataFile.
  const std::string flushed = readFile(path);
  writer.write(randomFrame(rng, 1, 6));
  writer.close();
  const std::string copy = dir.file("crashed.igs.mha");
  test::writeFile(copy, flushed);
  PlusSequenceReader reader(copy);
  EXPECT_EQ(readAll(reader).size(), 5u);
  ASSERT_EQ(reader.warnings().size(), 1u);
  EXPECT_EQ(reader.warnings()[0], copy +
                                      ": ends after 5 of 5 declared frames (no ElementDataFile line: the recording was "
                                      "cut short); recovered 5");

  // Any prefix of the complete file gives the frames it holds fully.
  const std::string full = readFile(path);
  const std::size_t frame4 = full.find("Seq_Frame0004_");
  const std::size_t frame5 = full.find("Seq_Frame0005_");
  ASSERT_NE(frame5, std::string::npos);
  for (const std::size_t cut : {frame4 + 10, frame5 - 1, frame5, frame5 + 60}) {
    test::writeFile(copy, full.substr(0, cut));
    PlusSequenceReader prefix(copy);
    const std::size_t expected = cut <= frame5 - 1 ? 4 : 5;
    EXPECT_EQ(readAll(prefix).size(), expected) << "cut at byte " << cut;
    ASSERT_EQ(prefix.warnings().size(), 1u);
    EXPECT_NE(prefix.warnings()[0].find("recovered " + std::to_string(expected)), std::string::npos);
  }
}

TEST(PlusWriter, DestructorCloses) {
  TempDir dir;
  const std::string path = dir.file("d.mha");
  {
    PlusSequenceWriter writer(path, {"AToB"});
    Frame f;
    f.tools.resize(1);
    f.tools[0].status = PoseStatus::kOk;
    writer.write(f);
  }
  PlusSequenceReader reader(path);
  EXPECT_EQ(reader.tools(), std::vector<std::string>{"AToB"});
  EXPECT_EQ(readAll(reader).size(), 1u);
  EXPECT_TRUE(reader.warnings().empty());
}

TEST(PlusWriter, WriteErrorsNameThePath) {
  TempDir dir;
  // A missing folder is made, as for every output; one under a regular file cannot be.
  PlusSequenceWriter(dir.file("new_folder/x.igs.mha"), {"Stylus"}).close();
  EXPECT_TRUE(std::filesystem::exists(dir.file("new_folder/x.igs.mha")));
  test::writeFile(dir.file("plain"), "a file");
  const std::string path = (dir.path() / "plain" / "x.igs.mha").string();
  PIVOTAL_EXPECT_INPUT_ERROR(
      PlusSequenceWriter(path, {"Stylus"}), path + ": ",
      "cannot create folder " + dir.file("plain") + ": " + dir.file("plain") + " is a file, not a folder");
}

TEST(PlusWriter, MisuseIsAProgrammingError) {
  TempDir dir;
  PlusSequenceWriter writer(dir.file("m.mha"), {"A", "B"});
  Frame f;
  f.tools.resize(1);
  EXPECT_THROW(writer.write(f), std::invalid_argument);
  writer.close();
  f.tools.resize(2);
  EXPECT_THROW(writer.write(f), std::logic_error);
}

}  // namespace
}  // namespace pivotal::io
