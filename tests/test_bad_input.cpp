// The bad-input catalogue (issue 7): one row per bad input, each with the
// exit code `pivotal` must give and a substring its one-line message must
// hold (the file, the line or JSON pointer, what is wrong). Rows that no
// command reads yet (markups, clouds) call the reader and expect an
// InputError with the message (exit code 2 stands for that).
//
// Adding rows: append to a section below or add a section function and list
// it in allRows(). In `args`, {f} is the row's file, {d} the scratch folder
// and {igtl} the address of a test server that plays `server`.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "cli_test_util.h"
#include "igtl_test_server.h"
#include "io_test_util.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/error.h"
#include "pivotal/io/markups_io.h"
#include "pivotal/io/mesh_io.h"
#include "test_util.h"

namespace pivotal::test {
namespace {

struct BadInput {
  std::string name;     ///< test name (letters, digits, _)
  std::string file;     ///< file written in the scratch folder; empty: none
  std::string content;  ///< its bytes
  std::string args;     ///< `pivotal` arguments, or @markups / @cloud / @mesh: the reader on {f}
  int exit_code = 2;
  std::string message;                                               ///< expected substring of the output
  std::vector<IgtlStep> server = {};                                 ///< played by a test server at {igtl}
  std::vector<std::pair<std::string, std::string>> more_files = {};  ///< other files (name, bytes) in {d}
};

// ---------------------------------------------------------------- helpers

const std::string kCal = "calibrate {f} --tool Stylus -o {d}/t.json";
const std::string kRecord = "record {f} -o {d}/r.igs.mha";
const std::string kTable = "calibrate {f} --format table --columns x,y,z,qw,qx,qy,qz -o {d}/t.json";
const std::string kMatrix = "calibrate {f} --format matrix -o {d}/t.json";
const std::string kDigitize = std::string("digitize ") + PIVOTAL_SOURCE_DIR +
                              "/testdata/sweep_demo.igs.mha --tool Stylus --mode sweep -o {d}/s.pcd --tool-file {f}";
const std::string kMeshSim = "simulate landmarks --mesh {f} -o {d}/sim.igs.mha";

std::string plusFrame(int i, const std::string& matrix, const std::string& status = "OK") {
  const std::string n = "Seq_Frame" + std::string(i < 10 ? "000" : "00") + std::to_string(i) + "_";
  return n + "StylusToTrackerTransform = " + matrix + "\n" + n + "StylusToTrackerTransformStatus = " + status + "\n" +
         n + "Timestamp = " + std::to_string(1 + i) + "\n";
}

std::string plusHeader(const std::string& frames_declared) {
  return "ObjectType = Image\nNDims = 3\nDimSize = 1 1 " + frames_declared +
         "\nElementType = MET_UCHAR\nUltrasoundImageOrientation = MF\n";
}

const std::string kIdentity = "1 0 0 1 0 1 0 2 0 0 1 3 0 0 0 1";

std::string binaryJunk(std::size_t n) {
  std::string s(n, '\0');
  for (std::size_t i = 0; i < n; ++i) s[i] = static_cast<char>((i * 131 + 7) % 256);
  return s;
}

const std::string kNdiHeader =
    "Tools,Port 0x01: Probe s/n:1,Frame,Time [sec],Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,Markers\n";
std::string ndiRow(int frame, const std::string& q_and_t, const std::string& error = "0.1") {
  return "1,Port 0x01: Probe s/n:1," + std::to_string(frame) + ",1778067471." + std::to_string(frame) + ",1,OK," +
         q_and_t + "," + error + ",0\n";
}

const std::string kNrrdHead =
    "NRRD0004\ntype: unsigned char\ndimension: 3\nsizes: 1 1 2\nkinds: domain domain list\nencoding: raw\n";
std::string nrrdFrame(int i, const std::string& matrix) {
  const std::string n = "Seq_Frame000" + std::to_string(i) + "_";
  return n + "StylusToTrackerTransform:=" + matrix + "\n" + n + "StylusToTrackerTransformStatus:=OK\n" + n +
         "Timestamp:=" + std::to_string(i) + "\n";
}

std::string stlTriangle(const std::string& a, const std::string& b, const std::string& c) {
  return " facet normal 0 0 1\n  outer loop\n   vertex " + a + "\n   vertex " + b + "\n   vertex " + c +
         "\n  endloop\n endfacet\n";
}

std::string binaryStl(std::uint32_t declared, std::uint32_t present) {
  std::string s(80, ' ');
  s.append(reinterpret_cast<const char*>(&declared), 4);
  for (std::uint32_t t = 0; t < present; ++t) {
    const float v[12] = {0, 0, 1, 0, 0, 0, 10, 0, 0, 0, 10, 0};
    s.append(reinterpret_cast<const char*>(v), sizeof v);
    s.append(2, '\0');
  }
  return s;
}

const std::string kPlyHead =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\n";

IgtlStep igtlTransform(int i) {
  IgtlStep s;
  s.pose = testPose(i);
  s.timestamp_s = 1000.0 + 0.01 * i;
  return s;
}

// ---------------------------------------------------------------- sections

std::vector<BadInput> plusRows() {
  return {
      {"PlusEmptyFile", "e.igs.mha", "", kCal, 2, "{f}: empty"},
      {"PlusHeaderOnly", "h.igs.mha", plusHeader("0") + "ElementDataFile = LOCAL\n", kCal, 2, "{f}"},
      {"PlusTruncatedLastLine", "t.igs.mha",
       plusHeader("2") + plusFrame(0, kIdentity) + "Seq_Frame0001_StylusToTrackerTransform = 1 0 0 1 0 1", kRecord, 0,
       "recovered"},
      {"PlusNaNInAPose", "n.igs.mha",
       plusHeader("1") + plusFrame(0, "1 0 0 nan 0 1 0 2 0 0 1 3 0 0 0 1") + "ElementDataFile = LOCAL\n", kRecord, 0,
       "with a pose not OK"},
      {"PlusInfInAPose", "i.igs.mha",
       plusHeader("1") + plusFrame(0, "1 0 0 inf 0 1 0 2 0 0 1 3 0 0 0 1") + "ElementDataFile = LOCAL\n", kRecord, 0,
       "with a pose not OK"},
      {"PlusNonOrthonormalRotation", "o.igs.mha",
       plusHeader("1") + plusFrame(0, "2 0 0 1 0 1 0 2 0 0 1 3 0 0 0 1") + "ElementDataFile = LOCAL\n", kRecord, 0,
       "(1 with a pose not OK)"},
      {"PlusMatrixWithFifteenNumbers", "f.igs.mha",
       plusHeader("1") + plusFrame(0, "1 0 0 1 0 1 0 2 0 0 1 3 0 0 0") + "ElementDataFile = LOCAL\n", kCal, 2, "{f}:6"},
      {"PlusDimSizeClaimsTenToTheTwelveFrames", "d.igs.mha",
       plusHeader("1000000000000") + plusFrame(0, kIdentity) + plusFrame(1, kIdentity) + "ElementDataFile = LOCAL\n",
       kRecord, 0, "wrote 2 frames"},
      {"PlusBinaryFileGivenAsText", "b.igs.mha", binaryJunk(4096), kCal, 2, "{f}"},
      {"PlusNoSuchTool", "s.igs.mha", plusHeader("1") + plusFrame(0, kIdentity) + "ElementDataFile = LOCAL\n",
       "calibrate {f} --tool Needle -o {d}/t.json", 2, "no tool 'Needle'"},
      {"PlusMissingFile", "", "", "calibrate {d}/absent.igs.mha --tool Stylus -o {d}/t.json", 2, "absent.igs.mha"},
      {"PlusDirectoryInsteadOfFile", "", "", "calibrate {d} --format plus --tool Stylus -o {d}/t.json", 2, "{d}"},
  };
}

std::vector<BadInput> nrrdRows() {
  return {
      {"NrrdEmptyFile", "e.seq.nrrd", "", kCal, 2, "{f}"},
      {"NrrdMagicOnly", "m.seq.nrrd", "NRRD0004\n", kCal, 2, "{f}"},
      {"NrrdBadMagic", "b.seq.nrrd", "NRRDxx04\ntype: float\n\n", kCal, 2, "{f}:1"},
      {"NrrdTruncatedLastLine", "t.seq.nrrd", kNrrdHead + nrrdFrame(0, kIdentity) + "Seq_Frame0001_StylusToTr", kRecord,
       0, "wrote 1 frames"},
      {"NrrdSizesClaimTenToTheTwelveFrames", "d.seq.nrrd",
       "NRRD0004\ntype: unsigned char\ndimension: 3\nsizes: 1 1 1000000000000\nencoding: raw\n" +
           nrrdFrame(0, kIdentity) + nrrdFrame(1, kIdentity) + "\n",
       kRecord, 0, "wrote 2 frames"},
      {"NrrdNaNInAPose", "n.seq.nrrd", kNrrdHead + nrrdFrame(0, "nan 0 0 1 0 1 0 2 0 0 1 3 0 0 0 1") + "\n", kRecord, 0,
       "(1 with a pose not OK)"},
      {"NrrdBinaryFileGivenAsText", "x.seq.nrrd", "NRRD0004\n" + binaryJunk(2048), kCal, 2, "{f}"},
  };
}

std::vector<BadInput> ndiRows() {
  const std::string ok = "1.0,0,0,0,10.00,20.00,-1500.00";
  return {
      {"NdiEmptyFile", "e.csv", "", kCal, 2, "{f}"},
      {"NdiHeaderOnly", "h.csv", kNdiHeader, "calibrate {f} -o {d}/t.json", 2, "{f} (0 tools"},
      {"NdiTruncatedLastLine", "t.csv", kNdiHeader + ndiRow(1, ok) + "1,Port 0x01: Probe s/n:1,2,177806",
       "record {f} -o {d}/r.igs.mha", 0, "wrote 1 frames"},
      {"NdiZeroLengthQuaternion", "z.csv", kNdiHeader + ndiRow(1, "0,0,0,0,10.00,20.00,-1500.00"),
       "record {f} -o {d}/r.igs.mha", 0, "(1 with a pose not OK)"},
      {"NdiNaNPosition", "n.csv", kNdiHeader + ndiRow(1, "1.0,0,0,0,nan,20.00,-1500.00"), "record {f} -o {d}/r.igs.mha",
       0, "(1 with a pose not OK)"},
      {"NdiToolCountDisagreesWithTheRow", "c.csv", kNdiHeader + "3," + ndiRow(1, ok).substr(2),
       "record {f} -o {d}/r.igs.mha", 2, "{f}:2"},
      {"NdiBinaryFileGivenAsText", "b.csv", binaryJunk(3000), "calibrate {f} --format ndi -o {d}/t.json", 2, "{f}"},
      {"NdiUnknownPort", "p.csv", kNdiHeader + ndiRow(1, ok), "calibrate {f} --tool Port07 -o {d}/t.json", 2,
       "no tool 'Port07'"},
  };
}

std::vector<BadInput> tableRows() {
  return {
      {"TableEmptyFile", "e.txt", "", kTable, 2, "{f}"},
      {"TableHeaderOnly", "h.txt", "x y z qw qx qy qz\n", kTable, 2, "{f}:1: a header row and no data rows after it"},
      {"TableHeaderNamesNoneOfTheColumns", "hn.csv", "Sample,Temp,Humidity,A,B,C,D\n1,2,3,1,0,0,0\n", kTable, 2,
       "{f}:1: the header row 'Sample,Temp,Humidity,A,B,C,D' names none of the declared columns"},
      {"TablePreambleWithoutHeader", "pre.csv", "Test Date: 22/12/2026\n\n1,2,3,1,0,0,0\n", kTable, 2,
       "give --skip-lines 1"},
      {"TableClockRunsBackwards", "cb.csv", "13:00:07.5,1,2,3,1,0,0,0\n13:00:07.0,1,2,3,1,0,0,0\n",
       "record {f} --format table --columns time,x,y,z,qw,qx,qy,qz -o {d}/r.igs.mha", 2,
       "{f}:2: the clock runs backwards (13:00:07.000 after 13:00:07.500)"},
      {"TableClockPartOutOfRange", "cp.csv", "12,61,0,0,1,2,3,1,0,0,0\n",
       "record {f} --format table --columns hour,minute,second,ms,x,y,z,qw,qx,qy,qz -o {d}/r.igs.mha", 2,
       "{f}:1: minute '61"},
      {"TableToolGroupTooFewColumns", "g.csv", "1,2,3,1,0,0,0,4,5,1,0,0,0\n",
       "record {f} --format table --columns A:x,A:y,A:z,A:qw,A:qx,A:qy,A:qz,B:x,B:y,B:qw,B:qx,B:qy,B:qz -o "
       "{d}/r.igs.mha",
       2, "needs all of x,y,z (tool B)"},
      {"TableToolsWithoutHeader", "th.csv", "1,2,3,1,0,0,0\n",
       "record {f} --format table --tools a=Stylus -o {d}/r.igs.mha", 2,
       "no line of the first 200 names x, y and z of a tool"},
      {"TableRateWithTimeColumn", "rt.csv", "0.5,1,2,3,1,0,0,0\n",
       "record {f} --format table --columns time,x,y,z,qw,qx,qy,qz --rate 20 -o {d}/r.igs.mha", 2,
       "--rate applies to tables without a time column"},
      {"TableOptionOnAnotherFormat", "", "",
       std::string("record ") + PIVOTAL_SOURCE_DIR + "/testdata/sweep_demo.igs.mha --skip-lines 3 -o {d}/r.igs.mha", 2,
       "--skip-lines applies to pose tables only"},
      {"TableTruncatedLastLine", "t.txt", "1 2 3 1 0 0 0\n4 5 6 1 0",
       "record {f} --format table --columns x,y,z,qw,qx,qy,qz -o {d}/r.igs.mha", 0, "{f}:2: the last line was cut off"},
      {"TableShortLineInTheMiddle", "m.txt", "1 2 3 1 0 0 0\n4 5 6 1 0\n7 8 9 1 0 0 0\n", kTable, 2,
       "{f}:2: expected 7 numbers"},
      {"TableNaN", "n.txt", "1 2 nan 1 0 0 0\n",
       "record {f} --format table --columns x,y,z,qw,qx,qy,qz -o {d}/r.igs.mha", 0, "(1 with a pose not OK)"},
      {"TableInf", "i.txt", "1 2 inf 1 0 0 0\n",
       "record {f} --format table --columns x,y,z,qw,qx,qy,qz -o {d}/r.igs.mha", 0, "(1 with a pose not OK)"},
      {"TableZeroLengthQuaternion", "z.txt", "1 2 3 0 0 0 0\n",
       "record {f} --format table --columns x,y,z,qw,qx,qy,qz -o {d}/r.igs.mha", 0, "(1 with a pose not OK)"},
      {"TableNonOrthonormalMatrix", "o.txt", "1 2 3 2 0 0 0 1 0 0 0 1\n",
       "record {f} --format table --columns x,y,z,r11,r12,r13,r21,r22,r23,r31,r32,r33 -o {d}/r.igs.mha", 0,
       "(1 with a pose not OK)"},
      {"TableNotANumber", "w.txt", "1 2 three 1 0 0 0\n", kTable, 2, "{f}:1"},
      {"TableWrongUnits", "u.txt", "1 2 3 1 0 0 0\n", kTable + " --units furlong", 2, "furlong"},
      {"TableUnknownColumn", "c.txt", "1 2 3 1 0 0 0\n",
       "calibrate {f} --format table --columns x,y,z,qw,qx,qy,qq -o {d}/t.json", 2, "qq"},
      {"TableBinaryFileGivenAsText", "b.txt", binaryJunk(2048), kTable, 2, "{f}"},
  };
}

std::vector<BadInput> matrixRows() {
  return {
      {"MatrixEmptyFile", "e.mat", "", kMatrix, 2, "{f}"},
      {"MatrixTruncatedMatrix", "t.mat", "1 0 0 1\n0 1 0 2\n0 0 1 3\n0 0 0", kMatrix, 2, "{f}:4"},
      {"MatrixNonOrthonormal", "o.mat", "3 0 0 1\n0 1 0 2\n0 0 1 3\n0 0 0 1\n",
       "record {f} --format matrix -o {d}/r.igs.mha", 0, "(1 with a pose not OK)"},
      {"MatrixNaN", "n.mat", "nan 0 0 1\n0 1 0 2\n0 0 1 3\n0 0 0 1\n", "record {f} --format matrix -o {d}/r.igs.mha", 0,
       "(1 with a pose not OK)"},
      {"MatrixBinaryFileGivenAsText", "b.mat", binaryJunk(1024), kMatrix, 2, "{f}"},
  };
}

std::vector<BadInput> toolFileRows() {
  return {
      {"ToolFileEmpty", "e.json", "", kDigitize, 2, "{f}: empty tool file"},
      {"ToolFileNotJson", "n.json", "{\"tip_offset_mm\": [1, 2, 3]", kDigitize, 2, "{f}: not valid JSON"},
      {"ToolFileOffsetOfTwoNumbers", "s.json", R"({"tip_offset_mm": [1, 2]})", kDigitize, 2, "{f}: /tip_offset_mm"},
      {"ToolFileNaNAsString", "a.json", R"({"tip_offset_mm": [1, "NaN", 3]})", kDigitize, 2, "/tip_offset_mm/1"},
      {"ToolFileRefusedCalibration", "r.json", R"({"solved": false, "tip_offset_mm": [1, 2, 3]})", kDigitize, 2,
       "{f}: /solved"},
      {"ToolFileCovarianceNotSymmetric", "c.json",
       R"({"tip_offset_mm": [1, 2, 3], "tip_offset_covariance_mm2": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]})", kDigitize, 2,
       "/tip_offset_covariance_mm2"},
      {"ToolFileNegativeTipRadius", "t.json", R"({"tip_offset_mm": [1, 2, 3], "tip_radius_mm": -1})", kDigitize, 2,
       "{f}: /tip_radius_mm"},
      {"ToolFileXmlWithoutTipTransform", "x.xml", "<PlusConfiguration><CoordinateDefinitions/></PlusConfiguration>",
       kDigitize, 2, "{f}"},
      {"ToolFileXmlMatrixOfFifteenNumbers", "m.xml",
       "<PlusConfiguration><CoordinateDefinitions><Transform From=\"StylusTip\" To=\"Stylus\" "
       "Matrix=\"1 0 0 1 0 1 0 2 0 0 1 3 0 0 0\"/></CoordinateDefinitions></PlusConfiguration>",
       kDigitize, 2, "Matrix: expected 16 finite numbers"},
      {"ToolFileXmlNotWellFormed", "w.xml", "<PlusConfiguration><Transform From=\"StylusTip\"", kDigitize, 2, "{f}"},
      {"ToolFileBinary", "b.json", binaryJunk(512), kDigitize, 2, "{f}"},
  };
}

std::vector<BadInput> meshRows() {
  const std::string tri = stlTriangle("0 0 0", "10 0 0", "0 10 0");
  return {
      {"MeshEmptyStl", "e.stl", "", kMeshSim, 2, "{f}"},
      {"MeshBinaryStlClaimsABillionTriangles", "c.stl", binaryStl(1000000000u, 2), kMeshSim, 2, "{f}"},
      {"MeshAsciiStlTruncated", "t.stl", "solid x\n" + tri.substr(0, 50), kMeshSim, 2, "{f}"},
      {"MeshStlNaNVertex", "n.stl", "solid x\n" + stlTriangle("0 0 0", "nan 0 0", "0 10 0") + "endsolid x\n", kMeshSim,
       2, "{f}:5"},
      {"MeshWithNoTriangles", "none.ply",
       kPlyHead + "element face 0\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n",
       kMeshSim, 2, "{f}"},
      {"MeshOnlyDegenerateTriangles", "deg.stl",
       "solid x\n" + stlTriangle("0 0 0", "1 1 1", "2 2 2") + stlTriangle("0 0 0", "0 0 0", "5 0 0") + "endsolid x\n",
       kMeshSim, 2, "{f}"},
      {"MeshPlyFaceIndexOutOfRange", "r.ply",
       kPlyHead + "element face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
       kMeshSim, 2, "{f}"},
      {"MeshPlyMalformedListProperty", "l.ply",
       kPlyHead + "element face 1\nproperty list uchar\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
       kMeshSim, 2, "{f}"},
      {"MeshObjFaceIndexOutOfRange", "r.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", kMeshSim, 2, "{f}"},
      {"MeshVtkBinaryJunk", "b.vtk", "# vtk DataFile Version 3.0\nx\nBINARY\n" + binaryJunk(800), kMeshSim, 2, "{f}"},
      {"MeshUnknownExtension", "m.3ds", "solid", kMeshSim, 2, "unknown mesh extension"},
      {"MeshWrongUnits", "u.stl", "solid x\n" + tri + "endsolid x\n", kMeshSim + " --units furlong", 2, "furlong"},
  };
}

std::vector<BadInput> libraryRows() {
  return {
      {"MarkupsEmptyMrkJson", "e.mrk.json", "", "@markups", 2, "{f}"},
      {"MarkupsJsonWithoutMarkups", "n.mrk.json", R"({"@schema": "x"})", "@markups", 2, "{f}"},
      {"MarkupsPositionOfTwoNumbers", "p.mrk.json",
       R"({"markups": [{"type": "Fiducial", "coordinateSystem": "LPS", "controlPoints": [{"label": "A", "position": [1, 2]}]}]})",
       "@markups", 2, "/markups/0/controlPoints/0/position"},
      {"MarkupsFcsvTruncatedLastLine", "t.fcsv",
       "# Markups fiducial file version = 4.11\n# CoordinateSystem = LPS\n"
       "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n"
       "vtkMRMLMarkupsFiducialNode_0,1,2,3,0,0,0,1,1,1,0,A,,\nvtkMRMLMarkupsFiducialNode_1,4,5",
       "@markups", 2, "{f}:5"},
      {"MarkupsFcsvNaN", "n.fcsv",
       "# Markups fiducial file version = 4.11\n# CoordinateSystem = RAS\n"
       "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n"
       "vtkMRMLMarkupsFiducialNode_0,1,nan,3,0,0,0,1,1,1,0,A,,\n",
       "@markups", 2, "{f}:4"},
      {"MarkupsFcsvUnknownCoordinateSystem", "c.fcsv",
       "# Markups fiducial file version = 4.11\n# CoordinateSystem = XYZ\n"
       "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n"
       "vtkMRMLMarkupsFiducialNode_0,1,2,3,0,0,0,1,1,1,0,A,,\n",
       "@markups", 2, "{f}:2"},
      {"CloudEmptyPcd", "e.pcd", "", "@cloud", 2, "{f}"},
      {"CloudPcdHeaderOnly", "h.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n",
       "@cloud", 2, "{f}"},
      {"CloudPcdClaimsABillionPoints", "c.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000000000\nHEIGHT 1\n"
       "POINTS 1000000000\nDATA binary\n" +
           std::string(24, '\0'),
       "@cloud", 2, "{f}"},
      {"CloudPlyWithoutXyz", "n.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n",
       "@cloud", 2, "{f}"},
      {"CloudBinaryJunk", "b.ply", binaryJunk(600), "@cloud", 2, "{f}"},
  };
}

std::vector<BadInput> cliRows() {
  const std::string rec = plusHeader("1") + plusFrame(0, kIdentity) + "ElementDataFile = LOCAL\n";
  const std::string tool = R"({"tip_offset_mm": [1, 2, 3]})";
  return {
      {"CliUnknownSubcommand", "", "", "frobnicate", 2, "frobnicate"},
      {"CliCalibrateWithoutOutput", "r.igs.mha", rec, "calibrate {f} --tool Stylus", 2, "--output"},
      {"CliCalibrateOutputExtension", "r.igs.mha", rec, "calibrate {f} --tool Stylus -o {d}/t.txt", 2, "t.txt"},
      {"CliDigitizeBadMode", "t.json", tool, "digitize {d}/x.igs.mha --tool-file {f} --mode wander -o {d}/s.pcd", 2,
       "--mode"},
      {"CliDigitizeDuplicateLabels", "t.json", tool,
       "digitize {d}/x.igs.mha --tool-file {f} --mode landmarks --labels A,B,A -o {d}/l.json", 2,
       "label 'A' is given twice"},
      {"CliDigitizeSweepToFcsv", "t.json", tool, "digitize {d}/x.igs.mha --tool-file {f} --mode sweep -o {d}/s.fcsv", 2,
       "s.fcsv"},
      {"CliRecordNegativeMaxFrames", "r.igs.mha", rec, "record {f} --max-frames -3 -o {d}/o.igs.mha", 2,
       "--max-frames"},
      {"CliRecordOutputExtension", "r.igs.mha", rec, "record {f} -o {d}/o.csv", 2, "o.csv"},
      {"CliUnknownFormat", "r.igs.mha", rec, "calibrate {f} --format mp4 -o {d}/t.json", 2, "mp4"},
      {"CliLiveOptionForAFile", "r.igs.mha", rec, "calibrate {f} --tool Stylus --idle-timeout 3 -o {d}/t.json", 2,
       "applies to a live igtl:// source only"},
  };
}

std::vector<BadInput> igtlRows() {
  IgtlStep huge;
  huge.kind = IgtlStep::kHugeBody;
  IgtlStep bad_crc;
  bad_crc.kind = IgtlStep::kBadCrc;
  std::vector<IgtlStep> with_huge = {igtlTransform(0), huge};
  for (int i = 1; i < 5; ++i) with_huge.push_back(igtlTransform(i));
  std::vector<IgtlStep> with_crc = {igtlTransform(0), bad_crc, igtlTransform(1)};
  IgtlStep trickle;
  trickle.kind = IgtlStep::kTrickle;
  trickle.pause_ms = 150;
  const std::string rec = "record {igtl} --tool Stylus --idle-timeout 0.5 --connect-timeout 5 -o {d}/r.igs.mha";
  const std::string exact =
      "record {igtl} --tool StylusToTracker --idle-timeout 0.5 --connect-timeout 5 -o {d}/r.igs.mha";
  return {
      // Issue 18, class 6: a stream of nothing but bad CRCs is no empty
      // recording, and a server that sends one byte every 150 ms is dropped.
      {"IgtlEveryMessageFailsItsCrc", "", "", exact, 2,
       "{igtl}: every message that could carry a pose failed its CRC check (20 of 20 messages",
       std::vector<IgtlStep>(20, bad_crc)},
      {"IgtlServerTricklesOneByteEvery150ms",
       "",
       "",
       exact,
       2,
       "{igtl}: a message was not complete 2.0 s after its first byte",
       {trickle}},
      {"IgtlBodySizeNearTwoToTheSixtyThree", "", "", rec, 0, "bad body size 1", with_huge},
      {"IgtlBadCrc", "", "", rec, 0, "bad CRC 1", with_crc},
      {"IgtlNoServer", "", "", "record igtl://127.0.0.1:1 --tool Stylus --connect-timeout 0.2 -o {d}/r.igs.mha", 2,
       "igtl://127.0.0.1:1: no OpenIGTLink server answers"},
      {"IgtlMalformedAddress", "", "", "record igtl://host:99999 --tool Stylus -o {d}/r.igs.mha", 2,
       "igtl://host:99999"},
  };
}

// `pivotal register`: {f} is both the digitized and the model landmark file.
std::vector<BadInput> registrationRows() {
  const std::string reg = "register --landmarks {f} --model-landmarks {f} -o {d}/r.json";
  return {
      {"RegisterTwoLandmarks", "two.csv", "A,0,0,0\nB,80,5,3\n", reg, 1, "at least 3 are needed"},
      {"RegisterCollinearLandmarks", "line.csv", "A,0,0,0\nB,40,0,0\nC,80,0,0\n", reg, 1, "collinearity_threshold"},
      {"RegisterDuplicateLabels", "dup.csv", "A,0,0,0\nB,80,5,3\n a ,10,60,-4\n", reg, 1, "duplicate digitized label"},
      {"RegisterCsvNotANumber", "n.csv", "A,0,0,0\nB,80,x,3\nC,10,60,-4\n", reg, 2, "{f}:2: column y"},
      {"RegisterCsvTooFewFields", "f.csv", "A,0,0\n", reg, 2, "{f}:1: expected 4 fields"},
      {"RegisterMrkJsonUnknownSpace", "s.mrk.json", R"({"markups": [{"coordinateSystem": "XYZ"}]})", reg, 2,
       "{f}: /markups/0/coordinateSystem"},
      {"RegisterLandmarkJsonBadPosition", "p.json", R"({"landmarks": [{"label": "A", "position_mm": [1, 2]}]})", reg, 2,
       "{f}: /landmarks/0/position_mm"},
      {"RegisterInitNotRigid", "i.txt", "2 0 0 1\n0 1 0 2\n0 0 1 3\n0 0 0 1\n",
       "register --landmarks {d}/none.csv --model-landmarks {d}/none.csv --init {f} -o {d}/r.json", 2,
       "{f}:1: not a rigid transform"},
      {"RegisterSweepOntoAMeshInMetres", "tiny.stl",
       "solid x\n" + stlTriangle("0 0 0", "0.2 0 0", "0 0.2 0") + "endsolid x\n",
       "register --sweep {d}/none.pcd --mesh {f} -o {d}/r.json", 2,
       "{f}: the mesh is less than 1 mm across: it is probably in metres (--mesh-units m)"},
      {"RegisterInitTwoMatrices", "m.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n",
       "register --landmarks {d}/none.csv --model-landmarks {d}/none.csv --init {f} -o {d}/r.json", 2,
       "{f}:5: more than one matrix"},
  };
}

// `pivotal validate` / `pivotal run` configs: {f} is the config.
std::vector<BadInput> configRows() {
  const std::string tool = R"("tool": {"name": "Stylus", "tool_file": "tool.json"})";
  const auto study = [&](const std::string& session) { return "{" + tool + R"(, "sessions": [)" + session + "]}"; };
  const std::string sweep = R"({"name": "s", "mode": "sweep", "source": "s.igs.mha")";
  const std::string lm = R"({"name": "l", "mode": "landmarks", "source": "l.igs.mha")";
  const std::string tiny = "solid x\n" + stlTriangle("0 0 0", "0.2 0 0", "0 0.2 0") + "endsolid x\n";
  return {
      {"ConfigEmptyFile", "c.json", "", "validate {f}", 2, "{f}: not valid JSON at line 1"},
      {"ConfigIsADirectory", "", "", "validate {d}", 2, "{d}: is a folder, expected a config file"},
      {"RunConfigIsADirectory", "", "", "run {d} --out {d}/out", 2, "{d}: is a folder, expected a config file"},
      {"ConfigSubjectGlobFindsADirectory", "c.json", R"({"subjects": ["."]})", "validate --no-inputs {f}", 2,
       "/subjects/0: {d}/: is a folder, expected a config file"},
      {"ConfigSubjectFileIsADevice", "c.json", R"({"subjects": ["/dev/zero"]})", "validate --no-inputs {f}", 2,
       "/dev/zero: is a character device (a terminal, /dev/...), not a file, expected a config file"},
      {"ConfigSourceIsADirectory", "c.json",
       study(R"({"name": "s", "mode": "sweep", "source": {"path": ".", "format": "plus"}})"), "validate {f}", 2,
       "/sessions/0/source/path: is a folder, expected a file"},
      {"ConfigTruncatedLastLine", "c.json", study(sweep + "}").substr(0, 60), "validate {f}", 2,
       "{f}: not valid JSON at line 1"},
      {"ConfigHeaderOnly", "c.json", "{}", "validate --no-inputs {f}", 2, "{f}: /: missing key 'subjects'"},
      {"ConfigNaN", "c.json", study(sweep + R"(, "pairing": {"max_skew_ms": NaN}})"), "validate {f}", 2,
       "{f}: not valid JSON at line 1"},
      {"ConfigNestedTenThousandDeep", "c.json", std::string(10000, '[') + std::string(10000, ']'), "validate {f}", 2,
       "nested deeper than 64 levels"},
      {"ConfigBinaryFileGivenAsText", "c.json", binaryJunk(2000), "validate {f}", 2, "{f}: not valid JSON"},
      {"ConfigWrongUnitsInAValue", "c.json", study(sweep + R"(, "mesh": "m.stl", "mesh_units": "furlong"})"),
       "validate --no-inputs {f}", 2, "/sessions/0/mesh_units: expected a unit of length"},
      {"ConfigWrongUnitsInAKey", "c.json",
       "{" + tool.substr(0, tool.size() - 1) + R"(, "calibration": {"tip_radius_cm": 1}}, "sessions": [)" + sweep +
           "}]}",
       "validate --no-inputs {f}", 2, "did you mean 'tip_radius_mm'"},
      {"ConfigDuplicateSessionNames", "c.json", study(sweep + "}, " + sweep + "}"), "validate --no-inputs {f}", 2,
       "/sessions/1/name: a second session named \"s\""},
      {"ConfigDuplicateLabels", "c.json", study(lm + R"(, "landmarks": {"labels": ["A", "B", "A"]}})"),
       "validate --no-inputs {f}", 2, "label 'A' is given twice"},
      {"ConfigMeshInMetres",
       "c.json",
       study(sweep + R"(, "mesh": "tiny.stl"})"),
       "validate {f}",
       2,
       "/sessions/0/mesh: less than 1 mm across in mm: probably in metres",
       {},
       {{"tiny.stl", tiny}}},
      {"RunMeshInMetres",
       "c.json",
       study(sweep + R"(, "mesh": "tiny.stl"})"),
       "run {f} --out {d}/out",
       2,
       "/sessions/0/mesh: less than 1 mm across in mm: probably in metres",
       {},
       {{"tiny.stl", tiny}}},
  };
}

// Usage errors: CLI11 parses, and every message names the option and the
// help to read (checked for every Usage row).
std::vector<BadInput> usageRows() {
  const std::string rec = plusHeader("1") + plusFrame(0, kIdentity) + "ElementDataFile = LOCAL\n";
  return {
      {"UsageCalibrateUnknownOptionSuggestsTheClosest", "r.igs.mha", rec, "calibrate {f} -o {d}/t.json --thresold-mm 3",
       2, "did you mean '--threshold-mm' for '--thresold-mm'"},
      {"UsageCalibrateNotANumber", "r.igs.mha", rec, "calibrate {f} -o {d}/t.json --seed abc", 2,
       "Could not convert: --seed = abc"},
      {"UsageCalibrateMethodNotAllowed", "r.igs.mha", rec, "calibrate {f} -o {d}/t.json --method fast", 2,
       "--method: fast not in"},
      {"UsageCalibrateNegativeTipRadius", "r.igs.mha", rec, "calibrate {f} -o {d}/t.json --tip-radius-mm -1", 2,
       "--tip-radius-mm must be >= 0"},
      {"UsageDigitizeMissingValue", "", "", "digitize {d}/x.igs.mha --mode sweep -o {d}/s.pcd --tool-file", 2,
       "--tool-file"},
      {"UsageDigitizeNegativeMaxFrames", "", "",
       "digitize igtl://127.0.0.1:1 --tool-file {d}/t.json --mode sweep --max-frames -1 -o {d}/s.pcd", 2,
       "--max-frames: must be >= 0, got -1"},
      {"UsageRecordWithoutSource", "", "", "record -o {d}/r.igs.mha", 2, "is required"},
      {"UsageRecordDurationNotANumber", "r.igs.mha", rec, "record {f} --duration soon -o {d}/o.igs.mha", 2,
       "--duration: 'soon' is not a number"},
      {"UsageRegisterNegativeFle", "", "",
       "register --landmarks {d}/a.csv --model-landmarks {d}/b.csv --fle-mm -1 -o {d}/r.json", 2,
       "--fle-mm must be positive"},
      {"UsageRegisterUnknownOption", "", "", "register --landmark {d}/a.csv -o {d}/r.json", 2, "--landmark"},
      {"UsageRunNoJobs", "", "", "run {d}/c.json --jobs 0", 2, "--jobs: Value 0 not in range 1 to 4096"},
      {"UsageRunBadShard", "", "", "run {d}/c.json --shard 3", 2, "--shard 3: expected I/N"},
      {"UsageValidateWithoutConfig", "", "", "validate", 2, "CONFIG is required"},
      {"UsageSimulateWithoutSubcommand", "", "", "simulate", 2, "A subcommand is required"},
      {"UsageSimulatePivotUnknownOption", "", "", "simulate pivot -o {d}/p.igs.mha --spin-dg 3", 2,
       "did you mean '--spin-deg'"},
  };
}

// Outputs that would destroy an input or what a crash left, and outputs that
// cannot be written (a FIFO, a device, a folder, a folder under a file): each
// refused before any work (tests/test_output_safety.cpp checks the files are
// untouched, through links too).
std::vector<BadInput> outputSafetyRows() {
  const std::string rec = plusHeader("1") + plusFrame(0, kIdentity) + "ElementDataFile = LOCAL\n";
  const std::string tool = R"({"tip_offset_mm": [1, 2, 3]})";
  const std::pair<std::string, std::string> recording{"r.igs.mha", rec};
  return {
      {"OutputCalibrateReportIsTheRecording", "r.igs.mha", rec,
       "calibrate {f} --tool Stylus -o {d}/t.json --report {f}", 2,
       "--report {f} is the same file as source {f}: writing it would destroy the input"},
      {"OutputCalibrateIsTheRecording", "r.xml", rec, "calibrate {f} --tool Stylus -o {f}", 2,
       "-o {f} is the same file as source {f}"},
      {"OutputDigitizeIsTheToolFile", "tool.json", tool,
       "digitize {d}/x.igs.mha --tool-file {f} --mode landmarks -o {f}", 2,
       "-o {f} is the same file as --tool-file {f}"},
      {"OutputDigitizeReportIsTheRecording", "r.igs.mha", rec,
       "digitize {f} --tool-file {d}/t.json --mode sweep -o {d}/s.pcd --report {f}", 2,
       "--report {f} is the same file as source {f}"},
      {"OutputRegisterIsTheModelLandmarks", "m.mrk.json", "{}",
       "register --landmarks {d}/a.csv --model-landmarks {f} -o {f}", 2,
       "-o {f} is the same file as --model-landmarks {f}"},
      {"OutputRegisterIsTheSweep", "sw.pcd", "x", "register --sweep {f} --mesh {d}/m.stl -o {f}", 2,
       "-o {f} is the same file as --sweep {f}"},
      {"OutputRegisterIsTheInitialTransform", "init.txt", kIdentity,
       "register --sweep {d}/sw.pcd --mesh {d}/m.stl --init {f} -o {f}", 2, "-o {f} is the same file as --init {f}"},
      {"OutputRecordIsTheSource", "r.igs.mha", rec, "record {f} -o {f}", 2, "-o {f} is the same file as source {f}"},
      {"OutputSimulateTruthIsTheRecording", "", "", "simulate pivot -o {d}/sim.igs.mha --truth {d}/sim.igs.mha", 2,
       "--truth {d}/sim.igs.mha is the same file as -o {d}/sim.igs.mha: one output would overwrite the other"},
      {"OutputSimulateModelLandmarksIsTheMesh", "m.stl", "solid x\nendsolid x\n",
       "simulate landmarks --mesh {f} -o {d}/sim.igs.mha --model-landmarks {f}", 2,
       "--model-landmarks {f} is the same file as --mesh {f}"},
      {"OutputCalibrateTwiceTheSameFile", "r.igs.mha", rec, "calibrate {f} --tool Stylus -o {d}/t.json -o {d}/./t.json",
       2, "one output would overwrite the other"},
      {"OutputIsAFolder", "r.igs.mha", rec, "record {f} -o {d}", 2, "{d}: is a directory, expected a file to write"},
      {"OutputIsACharacterDevice", "r.igs.mha", rec, "calibrate {f} --tool Stylus -o {d}/t.json --report /dev/zero", 2,
       "/dev/zero: is a character device, not a regular file: not written"},
      {"OutputUnderARegularFile",
       "plain",
       "a file",
       "record {d}/r.igs.mha -o {f}/sub/o.igs.mha",
       2,
       "cannot create folder {f}/sub: {f} is a file, not a folder",
       {},
       {recording}},
      {"OutputRecordPartialLeftByACrash",
       "o.igs.mha.partial",
       rec,
       "record {d}/r.igs.mha -o {d}/o.igs.mha",
       2,
       "{f} is there, left by a capture that did not finish",
       {},
       {recording}},
      {"OutputRecordFromItsOwnPartial", "o.igs.mha.partial", rec, "record {f} -o {d}/o.igs.mha", 2,
       "-o's unfinished recording {f} is the same file as source {f}"},
      {"OutputCheckReportIsTheRecording", "r.igs.mha", rec, "check {d}/t.json {f} --report {f}", 2,
       "--report {f} is the same file as source {f}"},
      {"OutputCheckReportIsTheToolFile", "t.json", tool, "check {f} {d}/r.igs.mha --report {f}", 2,
       "--report {f} is the same file as tool_file {f}: one output would overwrite the other"},
      {"OutputCheckReportIsTheToolFileWithoutHistory", "t.json", tool,
       "check {f} {d}/r.igs.mha --no-history --report {f}", 2,
       "--report {f} is the same file as tool_file {f}: writing it would destroy the input"},
      {"OutputCheckToolFileIsTheRecording", "t.json", tool, "check {f} {f}", 2,
       "tool_file {f} is the same file as source {f}"},
      {"OutputRunOutIsAFile", "afile", "mine", "run {d}/c.json --out {f}", 2, "--out {f}: is a file, not a folder"},
  };
}

// Samples no statistic may trust, whatever the format: a time that is no
// number, a coordinate no tracker measures, time that runs back or stands.
std::string plusTimed(int i, const std::string& matrix, const std::string& time) {
  const std::string n = "Seq_Frame000" + std::to_string(i) + "_";
  return n + "StylusToTrackerTransform = " + matrix + "\n" + n + "StylusToTrackerTransformStatus = OK\n" + n +
         "Timestamp = " + time + "\n";
}

std::vector<BadInput> badSampleRows() {
  const std::string kTimeTable = "record {f} --format table --columns time,x,y,z,qw,qx,qy,qz -o {d}/r.igs.mha";
  return {
      {"SamplePlusTimeNaN", "tn.igs.mha",
       plusHeader("2") + plusTimed(0, kIdentity, "1.0") + plusTimed(1, kIdentity, "nan") + "ElementDataFile = LOCAL\n",
       kRecord, 2, "{f}:9: frame 1: time NaN is not a number of seconds"},
      {"SampleTableTimeInf", "ti.txt", "0.5 1 2 3 1 0 0 0\ninf 1 2 3 1 0 0 0\n", kTimeTable, 2,
       "{f}:2: frame 1: time Inf is not a number of seconds"},
      {"SampleTableTimeNaNInTheFirstFrame", "nn.txt", "nan 1 2 3 1 0 0 0\n", kTimeTable, 2, "{f}:1: frame 0: time NaN"},
      {"SampleCoordinateBeyondAKilometre", "far.txt", "0.5 1e300 2 3 1 0 0 0\n0.6 1 2 3 1 0 0 0\n", kTimeTable, 0,
       "{f}:1: 1 poses with a coordinate beyond 1 km (not a measurement): not used"},
      {"SampleTimeRunsBackwards", "back.txt", "0.5 1 2 3 1 0 0 0\n0.7 1 2 3 1 0 0 0\n0.6 1 2 3 1 0 0 0\n", kTimeTable,
       0, "{f}:3: time runs backwards 1 time (first 0.600000 s after 0.700000 s)"},
      {"SampleTimeNeverMoves", "same.txt", "0.5 1 2 3 1 0 0 0\n0.5 1 2 4 1 0 0 0\n", kTimeTable, 0,
       "every frame has the same time (0.500000 s)"},
  };
}

// An ASCII PCD of `points` (x y z per line).
std::string asciiPcd(const std::vector<std::array<double, 3>>& points) {
  std::string s = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
                  std::to_string(points.size()) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
                  std::to_string(points.size()) + "\nDATA ascii\n";
  for (const auto& p : points)
    s += std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) + "\n";
  return s;
}

// Sweeps no surface registration can use: refused (exit 1) with the reason
// before any work, never "registered".
std::vector<BadInput> hopelessSweepRows() {
  const std::string phantom = std::string(PIVOTAL_SOURCE_DIR) + "/testdata/phantom.stl";
  std::vector<std::array<double, 3>> one(500, {10.0, 20.0, 30.0});
  std::vector<std::array<double, 3>> wide;
  for (int i = 0; i < 200; ++i) wide.push_back({1.5 * i, 0.5 * (i % 17), 0.25 * (i % 5)});  // 300 mm across
  const std::string small_mesh =
      "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 10 0 0\nvertex 0 10 0\nendloop\nendfacet\n"
      "facet normal 0 0 1\nouter loop\nvertex 10 0 0\nvertex 10 10 0\nvertex 0 10 0\nendloop\nendfacet\nendsolid s\n";
  // 20 000 points of uniform noise in the phantom's bounding box: no sweep of it.
  const io::Mesh mesh = io::readMesh(phantom);
  Eigen::Vector3d lo = mesh.vertices.front(), hi = lo;
  for (const Eigen::Vector3d& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  std::vector<std::array<double, 3>> noise;
  std::uint64_t state = 12345;
  const auto uniform = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (int i = 0; i < 20000; ++i) {
    const double x = lo.x() + (hi.x() - lo.x()) * uniform();
    const double y = lo.y() + (hi.y() - lo.y()) * uniform();
    const double z = lo.z() + (hi.z() - lo.z()) * uniform();
    noise.push_back({x, y, z});
  }
  // One vertex at 10^20 mm: refused at read, whichever closest-point backend.
  const std::string far_obj = "v 0 0 0\nv 10 0 0\nv 0 10 0\nv 1e20 0 0\nf 1 2 3\nf 2 4 3\n";
  const std::string far =
      "mesh vertex 3 (of triangle 1) at (1e+20, 0, 0) mm lies more than 10^6 mm (1 km) from the origin";
  return {
      {"SweepOfPureNoiseAroundTheMesh", "noise.pcd", asciiPcd(noise),
       "register --sweep {f} --mesh " + phantom + " -o {d}/r.json", 1,
       "surface registration refused: the residuals' robust scale is"},
      {"MeshVertexAtTenToTheTwenty", "far.obj", far_obj, "@mesh", 2, "{f}: " + far},
      {"MeshVertexAtTenToTheTwentyEmbree", "far.obj", far_obj,
       "register --sweep {d}/none.pcd --mesh {f} --mesh-index embree -o {d}/r.json", 2, "{f}: " + far},
      {"MeshVertexAtTenToTheTwentyVtk", "far.obj", far_obj,
       "register --sweep {d}/none.pcd --mesh {f} --mesh-index vtk -o {d}/r.json", 2, "{f}: " + far},
      {"SweepFiveHundredCopiesOfOnePoint", "one.pcd", asciiPcd(one),
       "register --sweep {f} --mesh " + phantom + " -o {d}/r.json", 1,
       "500 points at only 1 distinct positions; a surface registration needs at least 6"},
      {"SweepMuchWiderThanTheMesh",
       "wide.pcd",
       asciiPcd(wide),
       "register --sweep {f} --mesh {d}/small.stl -o {d}/r.json",
       1,
       "the whole mesh only 14.1 mm: it cannot lie on it; is the mesh in cm or m",
       {},
       {{"small.stl", small_mesh}}},
  };
}

std::vector<BadInput> allRows() {
  std::vector<BadInput> all;
  for (const auto& section : {plusRows(), nrrdRows(), ndiRows(), tableRows(), matrixRows(), toolFileRows(), meshRows(),
                              libraryRows(), cliRows(), igtlRows(), registrationRows(), configRows(), usageRows(),
                              outputSafetyRows(), badSampleRows(), hopelessSweepRows()})
    all.insert(all.end(), section.begin(), section.end());
  return all;
}

// ---------------------------------------------------------------- the test

std::string replaceAll(std::string s, const std::string& key, const std::string& value) {
  for (std::size_t at = s.find(key); at != std::string::npos; at = s.find(key, at + value.size()))
    s.replace(at, key.size(), value);
  return s;
}

// What a library row's reader says: "" when it accepted the file.
std::string libraryError(const std::string& kind, const std::string& path) {
  try {
    if (kind == "@markups")
      (void)io::readMarkups(path);
    else if (kind == "@cloud")
      (void)io::readCloud(path);
    else if (kind == "@mesh")
      (void)io::readMesh(path);
    else
      return "unknown library row " + kind;
  } catch (const io::InputError& e) {
    return std::string("InputError: ") + e.what();
  }
  return {};
}

void PrintTo(const BadInput& row, std::ostream* os) { *os << row.name; }

class BadInputCatalogue : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputCatalogue, ClearErrorAndExitCode) {
  const BadInput& row = GetParam();
  TempDir dir;
  const std::string d = dir.path().string();
  const std::string f = row.file.empty() ? std::string() : dir.file(row.file);
  if (!row.file.empty()) writeFile(f, row.content);
  for (const auto& [name, bytes] : row.more_files) writeFile(dir.file(name), bytes);
  std::unique_ptr<IgtlTestServer> server;
  if (!row.server.empty()) server = std::make_unique<IgtlTestServer>(row.server, 0, 300);
  const auto fill = [&](std::string s) {
    s = replaceAll(std::move(s), "{f}", f);
    s = replaceAll(std::move(s), "{d}", d);
    return server ? replaceAll(std::move(s), "{igtl}", server->address()) : s;
  };
  const std::string expected = fill(row.message);
  if (row.args.rfind('@', 0) == 0) {
    const std::string error = libraryError(row.args, f);
    EXPECT_EQ(error.rfind("InputError: ", 0), 0u) << "accepted: " << row.file;
    EXPECT_NE(error.find(expected), std::string::npos) << error << "\nexpected: " << expected;
    return;
  }
  const CliRun r = runPivotal(fill(row.args));
  EXPECT_EQ(r.signal, 0) << r.output;
  EXPECT_EQ(r.code, row.exit_code) << r.output;
  EXPECT_NE(r.output.find(expected), std::string::npos) << r.output << "\nexpected: " << expected;
  if (row.name.rfind("Usage", 0) == 0) {
    EXPECT_NE(r.output.find("; see 'pivotal " + row.args.substr(0, row.args.find(' ')) + " "), std::string::npos)
        << r.output;
  }
  if (row.exit_code == 2) {
    // One line that says what is wrong, and no output left behind.
    EXPECT_NE(r.output.find(": error: "), std::string::npos) << r.output;
    for (const std::string out : {"t.json", "s.pcd", "l.json", "sim.igs.mha"}) {
      if (out == row.file) continue;
      EXPECT_FALSE(std::filesystem::exists(dir.file(out))) << out;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Rows, BadInputCatalogue, ::testing::ValuesIn(allRows()),
                         [](const ::testing::TestParamInfo<BadInput>& row) { return row.param.name; });

TEST(BadInputCatalogue, HasAtLeastSixtyRows) { EXPECT_GE(allRows().size(), 60u); }

// Peak resident memory [KiB] of a child that runs `work` (fork, wait4); -1
// when the child did not end cleanly (an exception, bad_alloc included, or a
// signal). The child starts with the parent's resident pages, so the peak is
// at least the parent's: compare children with children.
long childPeakKiB(const std::function<void()>& work) {
  const pid_t pid = fork();
  if (pid == 0) {
    try {
      work();
    } catch (...) {
      _exit(3);
    }
    _exit(0);
  }
  int status = 0;
  rusage usage{};
  if (pid < 0 || wait4(pid, &status, 0, &usage) != pid) return -1;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return -1;
  return usage.ru_maxrss;
}

// The rows whose header or length field claims 10^9 to 10^12 elements, or a
// 2^63-byte body: the peak memory of the process that reads them stays
// within 64 MiB of the same process reading a small valid file. Measured,
// not inferred from the exit code: a reader that sized its buffers by the
// claim and touched them would pass the catalogue row only if the claim
// were small enough to fit.
TEST(BadInputMemory, ClaimedSizesDoNotGrowMemory) {
  const BadInput* rows[4] = {nullptr, nullptr, nullptr, nullptr};
  const char* names[4] = {"PlusDimSizeClaimsTenToTheTwelveFrames", "NrrdSizesClaimTenToTheTwelveFrames",
                          "MeshBinaryStlClaimsABillionTriangles", "CloudPcdClaimsABillionPoints"};
  const auto all = allRows();
  for (const auto& row : all)
    for (int k = 0; k < 4; ++k)
      if (row.name == names[k]) rows[k] = &row;
  TempDir dir;
  const std::string d = dir.path().string();
  // posix_spawn: the peak wait4 reports is the larger of the command's own
  // and this process's at the spawn (Linux folds the spawning address
  // space's peak into the child's at exec), so this process's peak is
  // checked to lie below the baselines: only then are they the commands'.
  const auto cli = [&](const std::string& args) {
    std::vector<std::string> words;
    std::string word;
    for (const char c : args + " ")
      if (c == ' ') {
        if (!word.empty()) words.push_back(word);
        word.clear();
      } else {
        word += c;
      }
    const pid_t pid = spawnPivotal(words, dir.file("log.txt"));
    int status = 0;
    rusage usage{};
    if (pid < 0 || wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status)) return -1L;  // a signal: -1
    return static_cast<long>(usage.ru_maxrss);
  };
  // Baselines: the same commands and reader on small valid inputs.
  const std::string small_plus = dir.file("small.igs.mha");
  writeFile(small_plus,
            plusHeader("2") + plusFrame(0, kIdentity) + plusFrame(1, kIdentity) + "ElementDataFile = LOCAL\n");
  const std::string small_mesh = dir.file("small.stl");
  writeFile(small_mesh, binaryStl(2, 2));
  const long base_record = cli("record " + small_plus + " -o " + d + "/base.igs.mha");
  const long base_sim = cli("simulate landmarks --mesh " + small_mesh + " -o " + d + "/base_sim.igs.mha");
  const long base_reader = childPeakKiB([] {});
  // Control: the measure sees 128 MiB that a child touches.
  const long touched = childPeakKiB([] {
    std::vector<char> big(std::size_t{128} << 20, 1);
    const volatile char* p = big.data();
    (void)p[big.size() - 1];
  });
  EXPECT_GT(touched, base_reader + 64 * 1024) << touched << " against " << base_reader;
  ASSERT_GT(base_record, 0);
  ASSERT_GT(base_sim, 0);
  rusage self{};
  getrusage(RUSAGE_SELF, &self);
  ASSERT_LT(self.ru_maxrss, std::min(base_record, base_sim))
      << "this process's peak would hide the commands' (" << base_record << ", " << base_sim << " KiB)";
  for (int k = 0; k < 4; ++k) {
    ASSERT_NE(rows[k], nullptr) << names[k];
    const BadInput& row = *rows[k];
    const std::string f = dir.file(row.file);
    writeFile(f, row.content);
    long peak = 0, base = 0;
    if (row.args.rfind('@', 0) == 0) {
      peak = childPeakKiB([&] { (void)libraryError(row.args, f); });
      base = base_reader;
    } else {
      peak = cli(replaceAll(replaceAll(row.args, "{f}", f), "{d}", d));
      base = row.args.rfind("record", 0) == 0 ? base_record : base_sim;
    }
    EXPECT_GT(peak, 0) << row.name;
    EXPECT_LT(peak, base + 64 * 1024) << row.name << ": peak " << peak << " KiB against " << base << " KiB";
    std::printf("[ memory   ] %s: peak %ld KiB (baseline %ld KiB)\n", row.name.c_str(), peak, base);
  }
}

}  // namespace
}  // namespace pivotal::test
