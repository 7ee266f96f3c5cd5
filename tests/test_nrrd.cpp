// PLUS sequences saved as .seq.nrrd (FORMATS.md): `field: value` header,
// `key:=value` frame fields, the header ending at the first blank line, and
// image data that is never read.

#include <gtest/gtest.h>

#include "io_test_util.h"
#include "pivotal/io/nrrd_reader.h"
#include "pivotal/io/open_source.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::readAll;
using test::TempDir;
using test::writeFile;

const std::string kHead =
    "NRRD0004\n"
    "# Complete NRRD file format specification at:\n"
    "type: unsigned char\n"
    "dimension: 3\n"
    "space: left-posterior-superior\n"
    "sizes: 2 2 3\n"
    "kinds: domain domain list\n"
    "encoding: raw\n"
    "space origin: (0,0,0)\n"
    "ElementType:=MET_UCHAR\n";

std::string frame(int i, const char* ref_status, double x) {
  const std::string n = "Seq_Frame000" + std::to_string(i) + "_";
  return n + "ReferenceToTrackerTransform:=1 0 0 10 0 1 0 20 0 0 1 30 0 0 0 1\n" + n +
         "ReferenceToTrackerTransformStatus:=" + ref_status + "\n" + n + "StylusToTrackerTransform:=0 -1 0 " +
         std::to_string(x) + " 1 0 0 2 0 0 1 -1000.5 0 0 0 1\n" + n + "StylusToTrackerTransformStatus:=OK\n" + n +
         "Timestamp:=" + std::to_string(280 + i) + ".25\n" + n + "ImageStatus:=OK\n";
}

// Image bytes with NUL bytes and newlines in them: a reader that went past
// the blank line would choke on them.
const std::string kImage = std::string("\x00\x01\n\xff\x00\n\x00\x00\n\x1f\x8b\x08\x00", 12) + std::string(4096, '\0');

TEST(Nrrd, FramesFromTheHeaderImageDataNeverRead) {
  TempDir dir;
  const std::string path = dir.file("probe.seq.nrrd");
  writeFile(path, kHead + frame(0, "OK", 1.5) + frame(1, "INVALID", 2.5) + frame(2, "OK", 3.5) + "\n" + kImage);
  NrrdSequenceReader reader(path);
  ASSERT_EQ(reader.tools(), (std::vector<std::string>{"ReferenceToTracker", "StylusToTracker"}));
  EXPECT_EQ(reader.declaredFrames(), 3);
  EXPECT_NE(reader.describe().find("image data raw, not read"), std::string::npos) << reader.describe();
  const auto frames = readAll(reader);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].timestamp_s, 280.25);
  EXPECT_EQ(frames[2].timestamp_s, 282.25);
  EXPECT_EQ(frames[1].tools[0].status, PoseStatus::kInvalid);
  EXPECT_EQ(frames[1].tools[1].status, PoseStatus::kOk);
  const Pose& s = frames[2].tools[1].tracker_from_tool;
  EXPECT_EQ(s.translation(), Eigen::Vector3d(3.5, 2, -1000.5));
  EXPECT_EQ(s.linear() * Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());
  EXPECT_EQ(frames[0].tools[0].tracker_from_tool.translation(), Eigen::Vector3d(10, 20, 30));
  EXPECT_EQ(frames[1].line, 17);
  EXPECT_TRUE(reader.warnings().empty());
}

TEST(Nrrd, GzipAndDetachedDataAreNotDecompressed) {
  TempDir dir;
  std::string head = kHead;
  head.replace(head.find("encoding: raw"), 13, "encoding: gzip");
  writeFile(dir.file("gz.seq.nrrd"), head + frame(0, "OK", 1) + "\n" + kImage);
  NrrdSequenceReader gz(dir.file("gz.seq.nrrd"));
  EXPECT_NE(gz.describe().find("image data gzip, not read"), std::string::npos);
  EXPECT_EQ(readAll(gz).size(), 1u);
  // A detached header may end at the end of its file: complete, no warning.
  writeFile(dir.file("d.nhdr"), head + "data file: d.raw.gz\n" + frame(0, "OK", 1) + frame(1, "OK", 2));
  NrrdSequenceReader detached(dir.file("d.nhdr"));
  EXPECT_EQ(readAll(detached).size(), 2u);
  const auto w = detached.warnings();
  ASSERT_EQ(w.size(), 1u);  // only the count: sizes say 3
  EXPECT_NE(w[0].find("holds 2 frames but its sizes declare 3"), std::string::npos) << w[0];
}

TEST(Nrrd, HeaderCutShortKeepsTheCompleteFrames) {
  TempDir dir;
  const std::string f2 = frame(2, "OK", 3);
  writeFile(dir.file("cut.seq.nrrd"), kHead + frame(0, "OK", 1) + frame(1, "OK", 2) + f2.substr(0, f2.size() / 2));
  NrrdSequenceReader reader(dir.file("cut.seq.nrrd"));
  EXPECT_EQ(readAll(reader).size(), 2u);
  const auto w = reader.warnings();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("header ends after 2 of 3 declared frames without the blank line"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("incomplete last frame (from line 23) was dropped"), std::string::npos) << w[0];
}

TEST(Nrrd, OpenSourceByExtensionOrMagic) {
  TempDir dir;
  writeFile(dir.file("a.seq.nrrd"), kHead + frame(0, "OK", 1) + "\n");
  writeFile(dir.file("a.txt"), kHead + frame(0, "OK", 1) + "\n");
  for (const char* name : {"a.seq.nrrd", "a.txt"}) {
    SourceSpec spec;
    spec.path = dir.file(name);
    std::string picked;
    auto source = openSource(spec, &picked);
    EXPECT_EQ(picked.rfind("PLUS sequence NRRD (", 0), 0u) << picked;
    EXPECT_EQ(readAll(*source).size(), 1u);
  }
}

TEST(Nrrd, BadInputNamesFileAndLine) {
  TempDir dir;
  const auto fails = [&](const std::string& content, const std::string& where, const std::string& what) {
    const std::string path = dir.file("bad.seq.nrrd");
    writeFile(path, content);
    PIVOTAL_EXPECT_INPUT_ERROR(
        {
          NrrdSequenceReader r(path);
          readAll(r);
        },
        path + where, what);
  };
  fails("PLUS\n", ":1: ", "NRRD magic line");
  fails(kHead + "no colon here\n", ":11: ", "not a NRRD header line");
  std::string f1 = frame(1, "OK", 2);
  f1.replace(f1.find("1 0 0 10"), 8, "1 0 0");
  fails(kHead + frame(0, "OK", 1) + f1 + "\n", ":17: ", "expected 16 numbers");
  fails(kHead + frame(1, "OK", 1) + frame(0, "OK", 1) + "\n", ":17: ", "frame numbers go backwards");
  fails(kHead + "Seq_Frame00x_Timestamp:=1\n\n", ":11: ", "malformed frame field");
  // A key with a blank or a '=' in its name reads as the line `KEY = VALUE`
  // would in a .mha file.
  std::string blank = frame(1, "OK", 2);
  blank.replace(blank.find("StylusToTrackerTransform:"), 6, "Stylus ");
  fails(kHead + frame(0, "OK", 1) + blank + "\n", ":19: ", "malformed frame field");
  std::string equals = frame(1, "OK", 2);
  equals.replace(equals.find("Timestamp:="), 11, "Timestamp=5:=");
  fails(kHead + frame(0, "OK", 1) + equals + "\n", ":21: ", "Timestamp: expected one number, found '5 = 281.25'");
  std::string equals3 = frame(3, "OK", 2);
  equals3.replace(equals3.find("Timestamp:="), 11, "Timestamp=5:=");
  for (const std::size_t chunk : {std::size_t{64}, std::size_t{200}}) {
    setParallelReadForTesting(chunk);
    fails(kHead + frame(0, "OK", 1) + frame(1, "OK", 1) + frame(2, "OK", 1) + equals3 + "\n",
          ":33: ", "Timestamp: expected one number");
    setParallelReadForTesting(0);
  }
}

}  // namespace
}  // namespace pivotal::io
