// Files of the registration stage: landmark files in every format, each in
// its declared space, and ITK transforms as 3D Slicer writes them.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "io_test_util.h"
#include "pivotal/io/itk_transform.h"
#include "pivotal/io/landmark_files.h"
#include "pivotal/register/register_run.h"
#include "test_util.h"

namespace pivotal {
namespace {

using io::LandmarkSide;
using io::readLandmarkFile;
using test::writeFile;

const char* kMrk =
    R"({"@schema": "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json#",
 "markups": [{"type": "Fiducial", "coordinateSystem": "%s", "coordinateUnits": "mm",
   "controlPoints": [{"id": "1", "label": "ASIS-L", "position": [1, 2, 3], "positionStatus": "defined"},
                     {"id": "2", "label": "ASIS-R", "position": [-4, 5.5, 6], "positionStatus": "defined"}]}]})";

std::string mrk(const char* space) {
  std::string s = kMrk;
  s.replace(s.find("%s"), 2, space);
  return s;
}

TEST(LandmarkFiles, MrkJsonInEitherSpace) {
  test::TempDir dir;
  writeFile(dir.file("lps.mrk.json"), mrk("LPS"));
  writeFile(dir.file("ras.mrk.json"), mrk("RAS"));
  // Model space is LPS: an LPS file keeps its numbers, a RAS one flips x and y.
  auto f = readLandmarkFile(dir.file("lps.mrk.json"));
  ASSERT_EQ(f.points.size(), 2u);
  EXPECT_EQ(f.declared_space, "LPS");
  EXPECT_EQ(f.points[0].label, "ASIS-L");
  EXPECT_EQ(f.points[0].position_mm, Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(std::isnan(f.points[0].uncertainty_mm));
  f = readLandmarkFile(dir.file("ras.mrk.json"));
  EXPECT_EQ(f.points[1].position_mm, Eigen::Vector3d(4, -5.5, 6));
  // Digitized side: tracker numbers, which Slicer shows as RAS.
  f = readLandmarkFile(dir.file("ras.mrk.json"), LandmarkSide::kDigitized);
  EXPECT_EQ(f.points[1].position_mm, Eigen::Vector3d(-4, 5.5, 6));
  f = readLandmarkFile(dir.file("lps.mrk.json"), LandmarkSide::kDigitized);
  EXPECT_EQ(f.points[0].position_mm, Eigen::Vector3d(-1, -2, 3));
}

TEST(LandmarkFiles, FcsvBothColumnLayouts) {
  test::TempDir dir;
  writeFile(dir.file("new.fcsv"),
            "# Markups fiducial file version = 4.11\n# CoordinateSystem = LPS\n"
            "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n"
            "vtkMRMLMarkupsFiducialNode_0,1.29,-40.18,60.15,0,0,0,1,1,1,0,F-1,,\n"
            "vtkMRMLMarkupsFiducialNode_1,2,3,4,0,0,0,1,1,1,0,\"F,2\",,\n");
  writeFile(dir.file("old.fcsv"), "# columns = label,x,y,z,sel,vis\nA,1,2,3,1,1\nB,4,5,6,1,1\n");
  auto f = readLandmarkFile(dir.file("new.fcsv"));
  ASSERT_EQ(f.points.size(), 2u);
  EXPECT_EQ(f.points[0].label, "F-1");
  EXPECT_EQ(f.points[1].label, "F,2");
  EXPECT_EQ(f.points[0].position_mm, Eigen::Vector3d(1.29, -40.18, 60.15));
  f = readLandmarkFile(dir.file("old.fcsv"));  // Slicer 3: RAS, flipped into LPS
  ASSERT_EQ(f.points.size(), 2u);
  EXPECT_EQ(f.declared_space, "RAS");
  EXPECT_EQ(f.points[1].label, "B");
  EXPECT_EQ(f.points[1].position_mm, Eigen::Vector3d(-4, -5, 6));
}

TEST(LandmarkFiles, RealSlicerFcsv) {
  PIVOTAL_REQUIRE_SHARED("plus/FcsvReaderTest1.fcsv");
  const auto f = readLandmarkFile((test::sharedData() / "plus/FcsvReaderTest1.fcsv").string());
  EXPECT_FALSE(f.points.empty());
  for (const auto& p : f.points) EXPECT_TRUE(p.position_mm.allFinite());
}

TEST(LandmarkFiles, PivotalJsonAndCsv) {
  test::TempDir dir;
  writeFile(dir.file("l.json"), R"({"frame": "Reference", "landmarks": [
      {"label": "A", "position_mm": [1, 2, 3], "uncertainty_mm": 0.2, "systematic_uncertainty_mm": 0.1},
      {"label": "B", "position_mm": [4, 5, 6]}]})");
  auto f = readLandmarkFile(dir.file("l.json"), LandmarkSide::kDigitized);
  ASSERT_EQ(f.points.size(), 2u);
  EXPECT_EQ(f.frame, "Reference");
  EXPECT_EQ(f.declared_space, "");
  EXPECT_EQ(f.points[0].position_mm, Eigen::Vector3d(1, 2, 3));  // no declared space: as written
  EXPECT_DOUBLE_EQ(f.points[0].uncertainty_mm, 0.2);
  EXPECT_DOUBLE_EQ(f.points[0].systematic_uncertainty_mm, 0.1);
  EXPECT_TRUE(std::isnan(f.points[1].uncertainty_mm));
  EXPECT_EQ(readLandmarkFile(dir.file("l.json")).points[1].position_mm, Eigen::Vector3d(4, 5, 6));

  writeFile(dir.file("h.csv"), "\xEF\xBB\xBFname, z, x, y\r\n# comment\r\n\"A, left\", 3, 1, 2\r\n\r\nB,6,4,5\r\n");
  f = readLandmarkFile(dir.file("h.csv"));
  ASSERT_EQ(f.points.size(), 2u);
  EXPECT_EQ(f.points[0].label, "A, left");
  EXPECT_EQ(f.points[0].position_mm, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(f.points[1].position_mm, Eigen::Vector3d(4, 5, 6));
  writeFile(dir.file("n.csv"), "A,1,2,3\nB,-4.5,5e1,6\n");
  f = readLandmarkFile(dir.file("n.csv"));
  ASSERT_EQ(f.points.size(), 2u);
  EXPECT_EQ(f.points[1].position_mm, Eigen::Vector3d(-4.5, 50, 6));
}

TEST(LandmarkFiles, BadFilesNameFileAndLine) {
  test::TempDir dir;
  writeFile(dir.file("a.csv"), "label,x,y,z\nA,1,2,3\nB,1,two,3\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("a.csv")), dir.file("a.csv") + ":3:", "column y: 'two'");
  writeFile(dir.file("b.csv"), "A,1,2\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("b.csv")), dir.file("b.csv") + ":1:", "expected 4 fields");
  writeFile(dir.file("c.csv"), "name,x,y\nA,1,2\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("c.csv")), dir.file("c.csv") + ":1:", "label, x, y and z");
  writeFile(dir.file("d.csv"), "A,1,2,nan\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("d.csv")), dir.file("d.csv") + ":1:", "not a number");
  writeFile(dir.file("e.fcsv"), "# CoordinateSystem = LPS\n# columns = label,x,y,z\nA,1,2,3\nB,1,2\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("e.fcsv")), dir.file("e.fcsv") + ":4:", "fields");
  writeFile(dir.file("f.json"), R"({"landmarks": [{"label": "A", "position_mm": [1, 2, 3], "uncertainty_mm": "x"}]})");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("f.json")), dir.file("f.json") + ": /landmarks/0/uncertainty_mm",
                             "number");
  writeFile(dir.file("g.mrk.json"), R"({"markups": [{"coordinateSystem": "XYZ"}]})");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("g.mrk.json")), dir.file("g.mrk.json") + ": /markups/0", "XYZ");
  writeFile(dir.file("h.txt"), "A,1,2,3\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("h.txt")), dir.file("h.txt"), "unknown landmark file type");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("none.csv")), dir.file("none.csv"), "no such file");
  writeFile(dir.file("q.csv"), "\"A,1,2,3\n");
  PIVOTAL_EXPECT_INPUT_ERROR(readLandmarkFile(dir.file("q.csv")), dir.file("q.csv") + ":1:", "quote");
}

// FORMATS.md: a Slicer transform showing translation (−12, 14, 6) mm (RAS,
// to parent) is saved as `Parameters: 1 0 0 0 1 0 0 0 1 -12 14 -6`.
TEST(ItkTransform, KnownSlicerCase) {
  test::TempDir dir;
  Eigen::Matrix4d shown = Eigen::Matrix4d::Identity();
  shown.block<3, 1>(0, 3) = Eigen::Vector3d(-12, 14, 6);
  io::writeItkTransform(dir.file("t.tfm"), shown);
  const std::string text = test::readFile(dir.file("t.tfm"));
  EXPECT_EQ(text.rfind("#Insight Transform File V1.0\n", 0), 0u) << text;
  EXPECT_NE(text.find("Transform: AffineTransform_double_3_3\n"), std::string::npos);
  EXPECT_NE(text.find("\nParameters: 1 0 0 0 1 0 0 0 1 -12 14 -6\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nFixedParameters: 0 0 0\n"), std::string::npos);
  // And the file Slicer wrote reads back as what Slicer showed.
  writeFile(dir.file("s.txt"),
            "#Insight Transform File V1.0\n#Transform 0\nTransform: AffineTransform_double_3_3\n"
            "Parameters: 1 0 0 0 1 0 0 0 1 -12 14 -6\nFixedParameters: 0 0 0\n");
  EXPECT_LT((io::readItkTransform(dir.file("s.txt")) - shown).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(ItkTransform, RoundTripAndCentreOfRotation) {
  test::TempDir dir;
  std::mt19937 rng(21);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 20; ++i) {
    const double w = n(rng), x = n(rng), y = n(rng), z = n(rng), a = n(rng), b = n(rng), c = n(rng);
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
    m.block<3, 1>(0, 3) = 300.0 * Eigen::Vector3d(a, b, c);
    io::writeItkTransform(dir.file("r.tfm"), m);
    EXPECT_LT((io::readItkTransform(dir.file("r.tfm")) - m).cwiseAbs().maxCoeff(), 1e-12) << i;
  }
  // FixedParameters c: x' = M (x − c) + c + t. A rotation by 90° about z about
  // the point (10, 0, 0) (LPS, from parent) maps (10, 0, 0) to itself.
  writeFile(dir.file("c.tfm"),
            "#Insight Transform File V1.0\n#Transform 0\nTransform: AffineTransform_double_3_3\n"
            "Parameters: 0 -1 0 1 0 0 0 0 1 0 0 0\nFixedParameters: 10 0 0\n");
  const Eigen::Matrix4d shown = io::readItkTransform(dir.file("c.tfm"));
  const Eigen::Vector4d fixed_ras(-10, 0, 0, 1);  // (10, 0, 0) LPS in RAS
  EXPECT_LT((shown * fixed_ras - fixed_ras).norm(), 1e-12);
  // model_from_reference to the Slicer node: F · T.
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.block<3, 1>(0, 3) = Eigen::Vector3d(1, 2, 3);
  const Eigen::Vector3d node_t = io::slicerNodeFromModelFromReference(t).block<3, 1>(0, 3);
  EXPECT_EQ(node_t, Eigen::Vector3d(-1, -2, 3));
}

TEST(ItkTransform, BadFiles) {
  test::TempDir dir;
  const std::string head = "#Insight Transform File V1.0\n#Transform 0\n";
  writeFile(dir.file("a.tfm"), head + "Transform: BSplineTransform_double_3_3\nParameters: 1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readItkTransform(dir.file("a.tfm")), dir.file("a.tfm") + ":3:", "BSpline");
  writeFile(dir.file("b.tfm"), head + "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 1 0 0 0 1 1 2\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readItkTransform(dir.file("b.tfm")), dir.file("b.tfm") + ":4:", "expected 12");
  writeFile(dir.file("c.tfm"), head + "Transform: AffineTransform_double_3_3\nParameters: 0 0 0 0 0 0 0 0 0 1 2 3\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readItkTransform(dir.file("c.tfm")), dir.file("c.tfm") + ":4:", "singular");
  writeFile(dir.file("d.tfm"), "Transform: AffineTransform_double_3_3\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readItkTransform(dir.file("d.tfm")), dir.file("d.tfm") + ":1:", "not an ITK");
  writeFile(dir.file("e.tfm"), head + "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 1 0 0 0 1 x 2 3\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readItkTransform(dir.file("e.tfm")), dir.file("e.tfm") + ":4:", "'x'");
  writeFile(dir.file("f.tfm"), head +
                                   "Transform: AffineTransform_double_3_3\nParameters: 1 0 0 0 1 0 0 0 1 0 0 0\n"
                                   "#Transform 1\nTransform: AffineTransform_double_3_3\n");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readItkTransform(dir.file("f.tfm")), dir.file("f.tfm") + ":6:", "more than one");
  PIVOTAL_EXPECT_INPUT_ERROR(io::writeItkTransform(dir.file("g.mat"), Eigen::Matrix4d::Identity()), dir.file("g.mat"),
                             ".tfm or .txt");
}

TEST(TransformMatrix, ReadsOneRigidMatrix) {
  test::TempDir dir;
  writeFile(dir.file("m.txt"), "0 -1 0 10\n1 0 0 20\n0 0 1 30\n0 0 0 1\n");
  const Eigen::Matrix4d m = pipeline::readTransformMatrix(dir.file("m.txt"));
  EXPECT_EQ(m(0, 1), -1.0);
  EXPECT_EQ(m(2, 3), 30.0);
  writeFile(dir.file("s.txt"), "2 0 0 10\n0 1 0 20\n0 0 1 30\n0 0 0 1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(pipeline::readTransformMatrix(dir.file("s.txt")), dir.file("s.txt"), "not a rigid");
  writeFile(dir.file("t.txt"), "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  PIVOTAL_EXPECT_INPUT_ERROR(pipeline::readTransformMatrix(dir.file("t.txt")), dir.file("t.txt"), "more than one");
}

}  // namespace
}  // namespace pivotal
