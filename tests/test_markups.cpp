// Slicer markups and pivotal's landmark JSON: round trips in RAS and LPS,
// both .fcsv layouts, the real Slicer 3 file, errors.
#include <gtest/gtest.h>

#include "io_test_util.h"
#include "pivotal/io/markups_io.h"
#include "test_util.h"

namespace pivotal {
namespace {

io::MarkupSet sample(const std::string& space) {
  io::MarkupSet s;
  s.space = space;
  s.points = {{"ASIS-L", {1.25, -40.5, 60.125}, ""},
              {"knee, medial", {-1234.5678901, 0.001, -7.0}, "a \"quoted\" note"},
              {"", {0, 0, 0}, ""}};
  return s;
}

void expectSame(const io::MarkupSet& a, const io::MarkupSet& b) {
  EXPECT_EQ(a.space, b.space);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i].label, b.points[i].label);
    EXPECT_LT((a.points[i].position_mm - b.points[i].position_mm).norm(), 1e-9) << i;
  }
}

class MarkupsRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(MarkupsRoundTrip, MrkJsonAndFcsvReadBackEqual) {
  test::TempDir dir;
  const io::MarkupSet s = sample(GetParam());
  io::writeMarkupsJson(dir.file("a.mrk.json"), s);
  io::writeFcsv(dir.file("a.fcsv"), s);
  expectSame(io::readMarkups(dir.file("a.mrk.json")), s);
  expectSame(io::readMarkups(dir.file("a.fcsv")), s);
  const std::string text = test::readFile(dir.file("a.fcsv"));
  EXPECT_NE(text.find("# CoordinateSystem = " + GetParam()), std::string::npos);
  EXPECT_NE(text.find("\"knee, medial\""), std::string::npos);
  EXPECT_NE(test::readFile(dir.file("a.mrk.json")).find("\"coordinateSystem\": \"" + GetParam() + "\""),
            std::string::npos);
}
INSTANTIATE_TEST_SUITE_P(Spaces, MarkupsRoundTrip, ::testing::Values("RAS", "LPS"));

TEST(Markups, RasLpsFlipsXAndY) {
  const io::MarkupSet lps = io::inSpace(sample("RAS"), "LPS");
  EXPECT_EQ(lps.space, "LPS");
  EXPECT_EQ(lps.points[0].position_mm, Eigen::Vector3d(-1.25, 40.5, 60.125));
  expectSame(io::inSpace(lps, "RAS"), sample("RAS"));
  EXPECT_THROW(io::inSpace(lps, "XYZ"), std::invalid_argument);
}

TEST(Markups, FcsvOldCoordinateSystemNumbersAndDefaults) {
  test::TempDir dir;
  const std::string cols = "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n";
  const std::string row = "vtkMRMLMarkupsFiducialNode_0,1.29,-40.18,60.15,0,0,0,1,1,1,0,F-1,,\n";
  test::writeFile(dir.file("ras.fcsv"), "# Markups fiducial file version = 4.6\n# CoordinateSystem = 0\n" + cols + row);
  test::writeFile(dir.file("lps.fcsv"), "# CoordinateSystem = 1\n" + cols + row);
  test::writeFile(dir.file("none.fcsv"), row);  // no header: v4.11 columns, RAS
  const auto ras = io::readMarkups(dir.file("ras.fcsv"));
  EXPECT_EQ(ras.space, "RAS");
  ASSERT_EQ(ras.points.size(), 1u);
  EXPECT_EQ(ras.points[0].label, "F-1");
  EXPECT_EQ(ras.points[0].position_mm, Eigen::Vector3d(1.29, -40.18, 60.15));
  EXPECT_EQ(io::readMarkups(dir.file("lps.fcsv")).space, "LPS");
  EXPECT_EQ(io::readMarkups(dir.file("none.fcsv")).points[0].label, "F-1");
  test::writeFile(dir.file("bad.fcsv"), "# CoordinateSystem = 7\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readMarkups(dir.file("bad.fcsv")), dir.file("bad.fcsv") + ":1: ", "CoordinateSystem");
  test::writeFile(dir.file("num.fcsv"), cols + "id,1,zz,3,0,0,0,1,1,1,0,A,,\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readMarkups(dir.file("num.fcsv")), dir.file("num.fcsv") + ":2: ", "'zz'");
  test::writeFile(dir.file("q.fcsv"), cols + "id,1,2,3,0,0,0,1,1,1,0,\"open,,\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readMarkups(dir.file("q.fcsv")), dir.file("q.fcsv") + ":2: ", "quote");
}

TEST(Markups, RealSlicer3Fcsv) {
  PIVOTAL_REQUIRE_SHARED("plus/FcsvReaderTest1.fcsv");
  const auto s = io::readMarkups((test::sharedData() / "plus/FcsvReaderTest1.fcsv").string());
  EXPECT_EQ(s.space, "RAS");
  ASSERT_EQ(s.points.size(), 18u);  // "# numPoints = 18"
  EXPECT_EQ(s.points[0].label, "L-P");
  EXPECT_EQ(s.points[0].position_mm, Eigen::Vector3d(-209.934, -223.544, 77));
  EXPECT_EQ(s.points[11].label, "L-P11");
}

TEST(Markups, MrkJsonDetailsAndErrors) {
  test::TempDir dir;
  // Two nodes in different spaces come back in the first node's space;
  // undefined points are skipped; no coordinateSystem means LPS.
  test::writeFile(dir.file("two.mrk.json"), R"({"markups": [
      {"type": "Fiducial", "coordinateSystem": "RAS", "controlPoints": [{"label": "a", "position": [1, 2, 3]},
        {"label": "u", "position": [0, 0, 0], "positionStatus": "undefined"}]},
      {"type": "Fiducial", "controlPoints": [{"label": "b", "position": [1, 2, 3]}]}]})");
  const auto s = io::readMarkups(dir.file("two.mrk.json"));
  EXPECT_EQ(s.space, "RAS");
  ASSERT_EQ(s.points.size(), 2u);
  EXPECT_EQ(s.points[1].position_mm, Eigen::Vector3d(-1, -2, 3));
  test::writeFile(dir.file("bad.mrk.json"),
                  R"({"markups": [{"controlPoints": [{"position": [1, 2, 3]}, {"position": [1, null, 3]}]}]})");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readMarkups(dir.file("bad.mrk.json")), dir.file("bad.mrk.json") + ": ",
                             "/markups/0/controlPoints/1/position/1");
  test::writeFile(dir.file("none.mrk.json"), "[]");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readMarkups(dir.file("none.mrk.json")), dir.file("none.mrk.json"), "/markups");
}

TEST(Markups, LandmarkJsonErrorsNameThePointer) {
  test::TempDir dir;
  test::writeFile(dir.file("l.json"), R"({"frame": "Reference", "landmarks": [
      {"label": "A", "position_mm": [1, 2, 3]}, {"label": "B", "position_mm": [1, 2]}]})");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readMarkups(dir.file("l.json")), dir.file("l.json") + ": ",
                             "/landmarks/1/position_mm");
  test::writeFile(dir.file("k.json"),
                  R"({"frame": "Reference", "landmarks": [{"label": "A", "position_mm": [1, 2, 3]}]})");
  const auto s = io::readMarkups(dir.file("k.json"));
  EXPECT_EQ(s.frame, "Reference");
  EXPECT_EQ(s.space, "");
  EXPECT_EQ(s.points.at(0).position_mm, Eigen::Vector3d(1, 2, 3));
  test::writeFile(dir.file("k.txt"), "1,2,3\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readMarkups(dir.file("k.txt")), dir.file("k.txt"), "unknown landmark file type");
}

}  // namespace
}  // namespace pivotal
