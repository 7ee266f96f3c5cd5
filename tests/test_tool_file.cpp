// Tool files: pivotal calibrate's tool.json (from a real run of the binary)
// and PLUS XML calibrations in both directions, and their errors.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io_test_util.h"
#include "pivotal/io/tool_file.h"
#include "test_util.h"

namespace pivotal {
namespace {

int run(const std::string& args) {
  const std::string cmd = std::string(PIVOTAL_BINARY) + " " + args + " >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(ToolFile, ReadsWhatCalibrateWrites) {
  test::TempDir dir;
  const std::string rec = dir.file("piv.igs.mha"), tool = dir.file("tool.json");
  ASSERT_EQ(run("simulate pivot --samples 300 --seed 5 -o " + rec), 0);
  ASSERT_EQ(run("calibrate " + rec + " --tip-radius-mm 1.5 -o " + tool + " -q"), 0);
  const io::ToolCalibration t = io::readToolFile(tool);
  std::ifstream in(tool);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(t.kind, "tool.json");
  EXPECT_EQ(t.tool, j["tool"].get<std::string>());
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(t.tip_offset_mm[i], j["tip_offset_mm"][static_cast<std::size_t>(i)].get<double>());
    for (int k = 0; k < 3; ++k)
      EXPECT_DOUBLE_EQ(
          t.tip_offset_covariance_mm2(i, k),
          j["tip_offset_covariance_mm2"][static_cast<std::size_t>(i)][static_cast<std::size_t>(k)].get<double>());
  }
  EXPECT_TRUE(t.has_covariance);
  EXPECT_GT(t.tip_offset_covariance_mm2.trace(), 0.0);
  EXPECT_DOUBLE_EQ(t.tip_radius_mm, 1.5);
  EXPECT_TRUE(t.warnings.empty());
}

TEST(ToolFile, RefusesUnsolvedWarnsOnFailedGates) {
  const std::string base = R"({"tool": "Stylus", "tip_offset_mm": [1, 2, 3], )";
  PIVOTAL_EXPECT_INPUT_ERROR(io::parseToolJson(base + R"("solved": false, "refusal": "no rotation"})", "t.json"),
                             "t.json: /solved", "no rotation");
  const io::ToolCalibration t = io::parseToolJson(base + R"("solved": true, "passed": false})", "t.json");
  EXPECT_EQ(t.tip_offset_mm, Eigen::Vector3d(1, 2, 3));
  ASSERT_EQ(t.warnings.size(), 2u);  // failed gates, no covariance
  EXPECT_NE(t.warnings[0].find("quality gates"), std::string::npos);
}

TEST(ToolFile, JsonErrorsNameThePointer) {
  PIVOTAL_EXPECT_INPUT_ERROR(io::parseToolJson(R"({"tip_offset_mm": [1, "x", 3]})", "t.json"),
                             "t.json: /tip_offset_mm/1", "number");
  PIVOTAL_EXPECT_INPUT_ERROR(io::parseToolJson(R"({"tip_offset_mm": [1, 2]})", "t.json"), "t.json: /tip_offset_mm",
                             "3 numbers");
  PIVOTAL_EXPECT_INPUT_ERROR(io::parseToolJson(R"({"tool": "S"})", "t.json"), "t.json: /tip_offset_mm", "missing");
  PIVOTAL_EXPECT_INPUT_ERROR(
      io::parseToolJson(R"({"tip_offset_mm": [1,2,3], "tip_offset_covariance_mm2": [[1,0,0],[0,1],[0,0,1]]})",
                        "t.json"),
      "t.json: /tip_offset_covariance_mm2/1", "row of 3");
  PIVOTAL_EXPECT_INPUT_ERROR(
      io::parseToolJson(R"({"tip_offset_mm": [1,2,3], "tip_offset_covariance_mm2": [[1,0,0],[0,-1,0],[0,0,1]]})",
                        "t.json"),
      "t.json: /tip_offset_covariance_mm2", "not a covariance");
  PIVOTAL_EXPECT_INPUT_ERROR(io::parseToolJson(R"({"tip_offset_mm": [1,2,3], "tip_radius_mm": -1})", "t.json"),
                             "t.json: /tip_radius_mm", ">= 0");
  PIVOTAL_EXPECT_INPUT_ERROR(io::parseToolJson("{\"tip", "t.json"), "t.json: ", "not valid JSON");
}

// A rotated tip transform: R about z by 90°, t = (1, 2, 3).
const char* kMatrix = "0 -1 0 1  1 0 0 2  0 0 1 3  0 0 0 1";

TEST(ToolFile, PlusXmlTipToToolIsTheTranslation) {
  const std::string xml = std::string(R"(<PlusConfiguration><CoordinateDefinitions>
      <Transform From="StylusTip" To="Stylus" Matrix=")") +
                          kMatrix + R"(" Error="0.48" Date="x"/>
      </CoordinateDefinitions></PlusConfiguration>)";
  const io::ToolCalibration t = io::parsePlusToolXml(xml, "c.xml", "");
  EXPECT_EQ(t.kind, "PLUS XML");
  EXPECT_EQ(t.tool, "Stylus");
  EXPECT_TRUE((t.tip_offset_mm - Eigen::Vector3d(1, 2, 3)).norm() < 1e-12);
  EXPECT_FALSE(t.has_covariance);
}

TEST(ToolFile, PlusXmlToolToTipIsInverted) {
  const std::string xml =
      std::string(R"(<Root><Transform From="Stylus" To="StylusTip" Matrix=")") + kMatrix + R"("/></Root>)";
  const io::ToolCalibration t = io::parsePlusToolXml(xml, "c.xml", "Stylus");
  // tip_from_stylus = [R | t]: p = -Rᵀ t = -(2, -1, 3)
  EXPECT_TRUE((t.tip_offset_mm - Eigen::Vector3d(-2, 1, -3)).norm() < 1e-12) << t.tip_offset_mm.transpose();
}

TEST(ToolFile, PlusXmlPicksByToolAndSaysWhatItHas) {
  const std::string xml = R"(<R><Transform From="StylusTip" To="Stylus" Matrix="1 0 0 1 0 1 0 0 0 0 1 0 0 0 0 1"/>
      <Transform From="NeedleTip" To="Needle" Matrix="1 0 0 0 0 1 0 0 0 0 1 9 0 0 0 1"/>
      <Transform From="Reference" To="Ras" Matrix="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1"/></R>)";
  EXPECT_EQ(io::parsePlusToolXml(xml, "c.xml", "Needle").tip_offset_mm, Eigen::Vector3d(0, 0, 9));
  EXPECT_EQ(io::parsePlusToolXml(xml, "c.xml", "Stylus").tip_offset_mm, Eigen::Vector3d(1, 0, 0));
  PIVOTAL_EXPECT_INPUT_ERROR(io::parsePlusToolXml(xml, "c.xml", ""), "c.xml: ", "several tip transforms");
  PIVOTAL_EXPECT_INPUT_ERROR(io::parsePlusToolXml(xml, "c.xml", "Probe"), "c.xml: ", "NeedleTip");
}

TEST(ToolFile, PlusXmlErrors) {
  PIVOTAL_EXPECT_INPUT_ERROR(io::parsePlusToolXml("<R><Transform", "c.xml", ""), "c.xml: ", "not valid XML");
  PIVOTAL_EXPECT_INPUT_ERROR(io::parsePlusToolXml("<R/>", "c.xml", ""), "c.xml: ", "no <Transform>");
  PIVOTAL_EXPECT_INPUT_ERROR(
      io::parsePlusToolXml(R"(<R><Transform From="StylusTip" To="Stylus" Matrix="1 0 0"/></R>)", "c.xml", ""),
      "c.xml: <Transform From=\"StylusTip\" To=\"Stylus\"> Matrix", "16 finite numbers");
  PIVOTAL_EXPECT_INPUT_ERROR(io::parsePlusToolXml(R"(<R><Transform From="StylusTip" To="Stylus"
      Matrix="2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1"/></R>)",
                                                  "c.xml", ""),
                             "c.xml: ", "not a rotation");
  PIVOTAL_EXPECT_INPUT_ERROR(io::parsePlusToolXml(R"(<R><Transform From="StylusTip" To="Stylus"
      Matrix="1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1"/></R>)",
                                                  "c.xml", ""),
                             "c.xml: ", "last row");
}

TEST(ToolFile, ReadsByContent) {
  test::TempDir dir;
  const std::string x = dir.file("stylus.cfg"), j = dir.file("tool.txt"), e = dir.file("empty");
  test::writeFile(
      x,
      R"(<?xml version="1.0"?><R><Transform From="StylusTip" To="Stylus" Matrix="1 0 0 4 0 1 0 5 0 0 1 6 0 0 0 1"/></R>)");
  test::writeFile(j, R"({"tip_offset_mm": [7, 8, 9]})");
  test::writeFile(e, "  \n");
  EXPECT_EQ(io::readToolFile(x).tip_offset_mm, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(io::readToolFile(j).tip_offset_mm, Eigen::Vector3d(7, 8, 9));
  PIVOTAL_EXPECT_INPUT_ERROR(io::readToolFile(e), e, "empty");
  PIVOTAL_EXPECT_INPUT_ERROR(io::readToolFile(dir.file("none.json")), dir.file("none.json"),
                             "no such file, expected a tool file");
}

}  // namespace
}  // namespace pivotal
