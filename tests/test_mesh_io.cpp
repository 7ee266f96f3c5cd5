// Meshes: our strict STL reader (ASCII, binary, hostile headers), PLY/OBJ/VTK
// through PCL after our checks, units, Slicer's SPACE tag, degenerate
// triangles, and the real PLUS phantom models.
#include <gtest/gtest.h>

#include <cstring>

#include "io_test_util.h"
#include "pivotal/io/mesh_io.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::TempDir;
using test::writeFile;

// A unit right tetrahedron scaled by `s`: 4 vertices, 4 faces.
Mesh tetrahedron(double s) {
  Mesh m;
  m.vertices = {{0, 0, 0}, {s, 0, 0}, {0, s, 0}, {0, 0, s}};
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return m;
}

std::string binaryStl(std::uint32_t declared, std::size_t records) {
  std::string b(84 + 50 * records, '\0');
  std::memcpy(b.data() + 80, &declared, 4);
  for (std::size_t t = 0; t < records; ++t) {
    const float f[12] = {0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, static_cast<float>(t)};
    std::memcpy(b.data() + 84 + 50 * t, f, sizeof f);
  }
  return b;
}

TEST(MeshIo, BinaryStlRoundTripMergesVerticesAndKeepsTheSpaceTag) {
  TempDir dir;
  writeMeshStl(dir.file("t.stl"), tetrahedron(10.0), "SPACE=LPS pivotal test");
  const Mesh m = readMesh(dir.file("t.stl"));
  EXPECT_EQ(m.triangles.size(), 4u);
  EXPECT_EQ(m.vertices.size(), 4u);
  EXPECT_EQ(m.declared_space, "LPS");
  EXPECT_EQ(m.degenerate_triangles, 0u);
  EXPECT_DOUBLE_EQ(boundingBoxExtent(m), 10.0);
}

TEST(MeshIo, AsciiStlWithUpperCaseExtensionUnitsAndSpace) {
  TempDir dir;
  writeFile(
      dir.file("a.STL"),
      "solid SPACE=RAS\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n"
      "  endloop\n endfacet\n facet normal 0 0 1\n  outer loop\n   vertex 1 0 0\n   vertex 1 1 0\n   vertex 0 1 0\n"
      "  endloop\n endfacet\nendsolid\n");
  MeshReadOptions o;
  o.units = LengthUnit::kMetre;
  const Mesh m = readMesh(dir.file("a.STL"), o);
  EXPECT_EQ(m.triangles.size(), 2u);
  EXPECT_EQ(m.vertices.size(), 4u);
  EXPECT_EQ(m.declared_space, "RAS");
  EXPECT_DOUBLE_EQ(boundingBoxExtent(m), 1000.0);
  EXPECT_FALSE(probablyWrongUnits(m));
  writeMeshStl(dir.file("small.stl"), tetrahedron(0.25));  // 0.25 "mm" across: metres read as mm
  EXPECT_TRUE(probablyWrongUnits(readMesh(dir.file("small.stl"))));
}

TEST(MeshIo, HostileStlFilesGiveInputErrorsNamingTheFile) {
  TempDir dir;
  const std::vector<std::tuple<std::string, std::string, std::string>> cases = {
      {"empty.stl", "", "empty"},
      {"claims_1e9.stl", binaryStl(1000000000u, 2), "declares 1000000000 triangles"},
      {"truncated.stl", binaryStl(3, 3).substr(0, 84 + 50 * 3 - 7), "declares 3 triangles"},
      {"short.stl", "abc", "too short"},
      {"ascii_cut.stl", "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n", "ends inside a facet"},
      {"ascii_bad.stl", "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 zero 0\n", "malformed 'vertex'"},
      {"ascii_empty.stl", "solid x\nendsolid x\n", "no triangles"},
      {"nan.stl",
       "solid x\nfacet normal 0 0 1\nouter loop\nvertex nan 0 0\nvertex 1 0 0\nvertex 0 1 "
       "0\nendloop\nendfacet\nendsolid\n",
       "vertex"},
  };
  for (const auto& c : cases) {
    // Named copies: lambdas may not capture structured bindings before C++20.
    const std::string& name = std::get<0>(c);
    writeFile(dir.file(name), std::get<1>(c));
    PIVOTAL_EXPECT_INPUT_ERROR(readMesh(dir.file(name)), dir.file(name), std::get<2>(c));
  }
  // The ASCII error names the line.
  PIVOTAL_EXPECT_INPUT_ERROR(readMesh(dir.file("ascii_bad.stl")), dir.file("ascii_bad.stl") + ":4:", "vertex");
}

TEST(MeshIo, OnlyDegenerateTrianglesIsRefusedAndSomeAreCounted) {
  TempDir dir;
  Mesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  flat.triangles = {{0, 1, 2}, {1, 2, 3}, {0, 0, 3}};
  writeMeshStl(dir.file("deg.stl"), flat);
  PIVOTAL_EXPECT_INPUT_ERROR(readMesh(dir.file("deg.stl")), dir.file("deg.stl"), "3 degenerate");
  Mesh mixed = tetrahedron(5.0);
  mixed.vertices.push_back({10, 0, 0});
  mixed.triangles.push_back({0, 1, 4});  // collinear
  writeMeshStl(dir.file("mixed.stl"), mixed);
  const Mesh m = readMesh(dir.file("mixed.stl"));
  EXPECT_EQ(m.triangles.size(), 4u);
  EXPECT_EQ(m.degenerate_triangles, 1u);
}

TEST(MeshIo, ObjPlyAndVtkReadThroughPcl) {
  TempDir dir;
  // OBJ with a quad (split in two) and a triangle.
  writeFile(dir.file("m.OBJ"), "# SPACE=LPS\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\nf 1 2 5\n");
  const Mesh obj = readMesh(dir.file("m.OBJ"));
  EXPECT_EQ(obj.triangles.size(), 3u);
  EXPECT_EQ(obj.vertices.size(), 5u);
  EXPECT_EQ(obj.declared_space, "LPS");
  writeFile(dir.file("m.ply"),
            "ply\nformat ascii 1.0\ncomment SPACE=RAS\nelement vertex 4\nproperty float x\nproperty float y\n"
            "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
            "0 0 0\n2 0 0\n0 2 0\n0 0 2\n3 0 1 2\n3 0 1 3\n");
  MeshReadOptions cm;
  cm.units = LengthUnit::kCentimetre;
  const Mesh ply = readMesh(dir.file("m.ply"), cm);
  EXPECT_EQ(ply.triangles.size(), 2u);
  EXPECT_EQ(ply.declared_space, "RAS");
  EXPECT_DOUBLE_EQ(boundingBoxExtent(ply), 20.0);
  writeFile(dir.file("m.vtk"),
            "# vtk DataFile Version 3.0\nmesh SPACE=LPS\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n"
            "0 0 0 1 0 0 0 1 0 0 0 1\nPOLYGONS 2 8\n3 0 1 2\n3 0 1 3\n");
  const Mesh vtk = readMesh(dir.file("m.vtk"));
  EXPECT_EQ(vtk.triangles.size(), 2u);
  EXPECT_EQ(vtk.vertices.size(), 4u);
  EXPECT_EQ(vtk.declared_space, "LPS");
}

TEST(MeshIo, HostileObjPlyVtkGiveInputError) {
  TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n"},
      {"no_faces.obj", "v 0 0 0\n"},
      {"empty.obj", ""},
      {"cloud.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 "
       "0\n"},
      {"bad_face.ply",
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"},
      {"huge.vtk", "# vtk DataFile Version 3.0\nx\nBINARY\nDATASET POLYDATA\nPOINTS 1000000000 float\n"},
      {"grid.vtk", "# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\n"},
      {"empty.vtk", ""},
      {"mesh.xyz", "0 0 0\n"},
  };
  for (const auto& c : cases) {
    const std::string& name = c.first;
    writeFile(dir.file(name), c.second);
    const std::string message = test::inputErrorOf([&] { readMesh(dir.file(name)); });
    EXPECT_EQ(message.rfind(dir.file(name), 0), 0u) << name << ": " << message;
  }
  PIVOTAL_EXPECT_INPUT_ERROR(readMesh(dir.file("none.stl")), dir.file("none.stl"), "no such");
  EXPECT_FALSE(parseLengthUnit(std::string_view("furlong")).has_value());
  MeshReadOptions bad;
  bad.units = static_cast<LengthUnit>(9);  // no such unit
  EXPECT_FALSE(bad.check().empty());
}

// VTK legacy meshes are read by our own reader: VTK's crashes on malformed
// cell data (fuzz/regressions/mesh/vtk_bad_polygons_segv, found by fuzz_mesh).
TEST(MeshIo, VtkLayoutsOfEveryVersionAndEncoding) {
  TempDir dir;
  // Version 5.1 (VTK 9, Slicer 5): OFFSETS and CONNECTIVITY; a quad becomes a fan.
  writeFile(dir.file("v5.vtk"),
            "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET POLYDATA\nPOINTS 4 float\n"
            "0 0 0 1 0 0 1 1 0 0 1 0\n\nMETADATA\nINFORMATION 0\n\nPOLYGONS 2 4\nOFFSETS vtktypeint64\n0 4\n"
            "CONNECTIVITY vtktypeint64\n0 1 2 3\n\nPOINT_DATA 4\nNORMALS Normals float\n0 0 1 0 0 1 0 0 1 0 0 1\n");
  const Mesh v5 = readMesh(dir.file("v5.vtk"));
  ASSERT_EQ(v5.triangles.size(), 2u);
  EXPECT_EQ(v5.triangles[1], Eigen::Vector3i(0, 2, 3));
  // BINARY (big-endian), classic cells, a triangle strip of 4 points: 2 triangles.
  std::string bin = "# vtk DataFile Version 3.0\nstrip\nBINARY\nDATASET POLYDATA\nPOINTS 4 float\n";
  const auto be32 = [&bin](std::uint32_t u) {
    for (int k = 3; k >= 0; --k) bin.push_back(static_cast<char>((u >> (8 * k)) & 0xffu));
  };
  const float coords[12] = {0, 0, 0, 10, 0, 0, 0, 10, 0, 10, 10, 0};
  for (const float f : coords) {
    std::uint32_t u = 0;
    std::memcpy(&u, &f, 4);
    be32(u);
  }
  bin += "\nTRIANGLE_STRIPS 1 5\n";
  for (const std::uint32_t v : {4u, 0u, 1u, 2u, 3u}) be32(v);
  bin += "\n";
  writeFile(dir.file("strip.vtk"), bin);
  const Mesh strip = readMesh(dir.file("strip.vtk"));
  ASSERT_EQ(strip.triangles.size(), 2u);
  EXPECT_EQ(strip.vertices[3], Eigen::Vector3d(10, 10, 0));
  EXPECT_EQ(strip.triangles[1], Eigen::Vector3i(2, 1, 3));
}

TEST(MeshIo, MalformedVtkCellsAreAnInputErrorNotACrash) {
  TempDir dir;
  // The fuzzer's input (its first byte picked the .vtk format).
  const std::string crash =
      test::readFile(std::string(PIVOTAL_SOURCE_DIR) + "/fuzz/regressions/mesh/vtk_bad_polygons_segv");
  writeFile(dir.file("crash.vtk"), crash.substr(1));
  PIVOTAL_EXPECT_INPUT_ERROR(readMesh(dir.file("crash.vtk")), dir.file("crash.vtk") + ":", "");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"short.vtk", "POLYGONS 1 4\n3 0 1\n"},
      {"over.vtk", "POLYGONS 1 4\n3 0 1 2 5\n"},
      {"count.vtk", "POLYGONS 1 9\n3 0 1 2\n"},
      {"word.vtk", "POLYGONS 1 4\n3 0 x 2\n"},
      {"negative.vtk", "POLYGONS 1 4\n3 0 -1 2\n"},
      {"offsets.vtk", "POLYGONS 2 3\nOFFSETS vtktypeint64\n0 5\nCONNECTIVITY vtktypeint64\n0 1 2\n"},
      {"section.vtk", "CELLS 1 4\n3 0 1 2\n"},
  };
  for (const auto& c : cases) {
    writeFile(dir.file(c.first),
              "# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
              "0 0 0 1 0 0 0 1 0\n" +
                  c.second);
    const std::string message = test::inputErrorOf([&] { readMesh(dir.file(c.first)); });
    EXPECT_EQ(message.rfind(dir.file(c.first) + ":", 0), 0u) << c.first << ": " << message;
  }
}

TEST(MeshIoReal, LegoPhantomExactCountAndBoundingBox) {
  PIVOTAL_REQUIRE_SHARED("plus/LegoPhantom.stl");
  const Mesh m = readMesh((test::sharedData() / "plus/LegoPhantom.stl").string());
  // 14144 records in the file (707284 = 84 + 50 * 14144), 9630 distinct vertices.
  EXPECT_EQ(m.triangles.size(), 14144u);
  EXPECT_EQ(m.degenerate_triangles, 0u);
  EXPECT_EQ(m.vertices.size(), 9630u);
  EXPECT_TRUE(m.declared_space.empty());
  Eigen::Vector3d lo = m.vertices[0], hi = lo;
  for (const auto& v : m.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  EXPECT_NEAR(lo.x(), -39.94477081298828, 1e-12);
  EXPECT_NEAR(lo.y(), -16.373188018798828, 1e-12);
  EXPECT_NEAR(lo.z(), -24.25448226928711, 1e-12);
  EXPECT_NEAR(hi.x(), 80.28147888183594, 1e-12);
  EXPECT_NEAR(hi.y(), 55.662960052490234, 1e-12);
  EXPECT_NEAR(hi.z(), 29.49935531616211, 1e-12);
  EXPECT_FALSE(probablyWrongUnits(m));
}

TEST(MeshIoReal, StylusExample) {
  PIVOTAL_REQUIRE_SHARED("plus/Stylus_Example.stl");
  const Mesh m = readMesh((test::sharedData() / "plus/Stylus_Example.stl").string());
  EXPECT_EQ(m.triangles.size(), 816u);
  EXPECT_EQ(m.degenerate_triangles, 0u);
  EXPECT_EQ(m.vertices.size(), 410u);
  EXPECT_NEAR(boundingBoxExtent(m), 210.0, 1e-9);
}

}  // namespace
}  // namespace pivotal::io
