// The `pivotal` binary as a user runs it: exit codes, outputs, messages.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "test_util.h"

namespace {

using pivotal::test::CliRun;
CliRun pivotal(const std::string& args) { return pivotal::test::runPivotal(args); }

nlohmann::json readJson(const std::string& path) { return pivotal::test::readJsonFile(path); }

bool exists(const std::string& path) { return std::filesystem::exists(path); }

class Cli : public ::testing::Test {
 protected:
  pivotal::test::TempDir dir;
  std::string simulate(const std::string& name, const std::string& extra = "") {
    const std::string rec = dir.file(name + ".igs.mha");
    const CliRun r = pivotal("simulate pivot -o " + rec + " --truth " + dir.file(name + ".truth.json") + " " + extra);
    EXPECT_EQ(r.code, 0) << r.output;
    return rec;
  }
};

TEST_F(Cli, SimulateThenCalibrateRecoversTheTruth) {
  const std::string rec = simulate("demo", "--samples 400 --outlier-fraction 0.1 --seed 3");
  const CliRun r = pivotal("calibrate " + rec + " --tool Stylus -o " + dir.file("tool.json") + " -o " +
                           dir.file("stylus.xml") + " --report " + dir.file("report.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("PASSED"), std::string::npos) << r.output;
  const auto tool = readJson(dir.file("tool.json"));
  const auto truth = readJson(dir.file("demo.truth.json"));
  for (const char* key :
       {"tool", "method", "tip_offset_mm", "pivot_point_mm", "tip_offset_sd_mm", "pivot_point_sd_mm", "rms_error_mm",
        "mean_error_mm", "max_error_mm", "samples_total", "samples_used", "samples_rejected", "rotation_span_deg",
        "coverage_deg", "condition_number", "tip_radius_mm", "warnings"})
    EXPECT_TRUE(tool.contains(key)) << key;
  EXPECT_EQ(tool["tool"], "Stylus");
  EXPECT_EQ(tool["method"], "robust");
  EXPECT_EQ(tool["samples_total"], 400);
  // The 40 injected outliers, and at most a few noise-tail inliers.
  EXPECT_GE(tool["samples_rejected"].get<int>(), 40);
  EXPECT_LE(tool["samples_rejected"].get<int>(), 44);
  for (int k = 0; k < 3; ++k) {
    const double sd = tool["tip_offset_sd_mm"][k];
    EXPECT_NEAR(tool["tip_offset_mm"][k].get<double>(), truth["tip_offset_mm"][k].get<double>(), 5 * sd + 1e-3);
  }
  const auto report = readJson(dir.file("report.json"));
  ASSERT_EQ(report["samples"].size(), 400u);
  EXPECT_TRUE(report["samples"][0].contains("residual_mm"));
  EXPECT_TRUE(report["samples"][0].contains("inlier"));
  EXPECT_TRUE(report["samples"][0].contains("timestamp_s"));
  std::ifstream xml(dir.file("stylus.xml"));
  const std::string text((std::istreambuf_iterator<char>(xml)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("From=\"StylusTip\" To=\"Stylus\""), std::string::npos) << text;
  EXPECT_NE(text.find("Matrix=\"1 0 0 "), std::string::npos) << text;
  // Error holds the mean residual, as PLUS writes it (the RMS is larger).
  const std::size_t at = text.find("Error=\"");
  ASSERT_NE(at, std::string::npos) << text;
  const double error = std::stod(text.substr(at + 7));
  EXPECT_NEAR(error, tool["mean_error_mm"].get<double>(), 1e-6);
  EXPECT_LT(error, tool["rms_error_mm"].get<double>());
}

TEST_F(Cli, FailedGateExitsOneAndStillWritesTheReport) {
  const std::string rec = simulate("bad", "--outlier-fraction 0.3");
  const CliRun r = pivotal("calibrate " + rec + " --method lsq -o " + dir.file("tool.json") + " --report " +
                           dir.file("report.json"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("FAILED: RMS error"), std::string::npos) << r.output;
  EXPECT_TRUE(exists(dir.file("report.json")));
  EXPECT_EQ(readJson(dir.file("tool.json"))["passed"], false);
}

TEST_F(Cli, RefusalWritesNoToolFile) {
  const std::string rec = simulate("axis", "--motion one-axis");
  const CliRun r =
      pivotal("calibrate " + rec + " -o " + dir.file("tool.json") + " --report " + dir.file("report.json"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("one axis only"), std::string::npos) << r.output;
  EXPECT_FALSE(exists(dir.file("tool.json")));
  EXPECT_EQ(readJson(dir.file("report.json"))["solved"], false);
}

TEST_F(Cli, MissingFileIsBadInputNamingIt) {
  const CliRun r = pivotal("calibrate " + dir.file("nope.igs.mha") + " -o " + dir.file("t.json"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("nope.igs.mha"), std::string::npos) << r.output;
}

TEST_F(Cli, UnknownToolListsWhatTheFileHas) {
  const std::string rec = simulate("x");
  const CliRun r = pivotal("calibrate " + rec + " --tool Probe -o " + dir.file("t.json"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("StylusToTracker"), std::string::npos) << r.output;
}

TEST_F(Cli, UsageErrors) {
  EXPECT_EQ(pivotal("").code, 2);
  EXPECT_EQ(pivotal("--help").code, 0);
  EXPECT_EQ(pivotal("calibrate --help").code, 0);
  EXPECT_EQ(pivotal("simulate pivot --help").code, 0);
  const CliRun typo = pivotal("calibrat x");
  EXPECT_EQ(typo.code, 2);
  EXPECT_NE(typo.output.find("did you mean 'calibrate'"), std::string::npos) << typo.output;
  EXPECT_EQ(pivotal("calibrate").code, 2);
  EXPECT_EQ(pivotal("calibrate x.mha -o t.json --method ransac").code, 2);
  EXPECT_EQ(pivotal("calibrate x.mha -o t.json --bogus").code, 2);
  const CliRun ext = pivotal("calibrate x.mha -o t.txt");
  EXPECT_EQ(ext.code, 2);
  EXPECT_NE(ext.output.find("t.txt"), std::string::npos);
}

TEST_F(Cli, RealTableThroughTheCommandLine) {
  PIVOTAL_REQUIRE_SHARED("lsqrrecipes/pivot_clean.txt");
  const std::string file = (pivotal::test::sharedData() / "lsqrrecipes" / "pivot_clean.txt").string();
  const CliRun r = pivotal("calibrate " + file + " --columns x,y,z,qx,qy,qz,qw --method lsq -o " + dir.file("t.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto tool = readJson(dir.file("t.json"));
  EXPECT_NEAR(tool["tip_offset_mm"][2].get<double>(), -156.865, 5e-4);
  EXPECT_NEAR(tool["rms_error_mm"].get<double>(), 0.511, 5e-4);
}

TEST_F(Cli, SevenColumnTableWithoutLayoutAsksForColumns) {
  PIVOTAL_REQUIRE_SHARED("lsqrrecipes/pivot_clean.txt");
  const std::string file = (pivotal::test::sharedData() / "lsqrrecipes" / "pivot_clean.txt").string();
  const CliRun r = pivotal("calibrate " + file + " -o " + dir.file("t.json"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--columns"), std::string::npos) << r.output;
}

}  // namespace

namespace pivotal::test {
namespace {

// Peak memory [kB] of `pivotal ARGS`, or -1 when it did not exit 0.
long peakRssOf(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = spawnPivotal(args, log);
  int status = 0;
  rusage usage{};
  if (pid <= 0 || wait4(pid, &status, 0, &usage) != pid) return -1;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? usage.ru_maxrss : -1;
}

// The calibration report's per-sample rows are streamed into the file: with
// --report the peak memory stays that of the calibration alone (it was three
// times as much with the rows built as a JSON tree first).
TEST(CalibrateReport, RowsAreStreamedNotHeldInMemory) {
  TempDir dir;
  const int samples = scaled(200000, 20000);
  const std::string rec = dir.file("big.igs.mha");
  ASSERT_EQ(runPivotal("simulate pivot -o " + rec + " --samples " + std::to_string(samples)).code, 0);
  const long without = peakRssOf({"calibrate", rec, "-q", "-o", dir.file("t.json")}, dir.file("a.log"));
  const long with =
      peakRssOf({"calibrate", rec, "-q", "-o", dir.file("t.json"), "--report", dir.file("r.json")}, dir.file("b.log"));
  ASSERT_GT(without, 0) << readFile(dir.file("a.log"));
  ASSERT_GT(with, 0) << readFile(dir.file("b.log"));
  std::printf("calibrate of %d poses: peak %ld kB, with --report %ld kB\n", samples, without, with);
  EXPECT_LT(with, without + 24 * 1024) << "the report's rows grow memory";
  const nlohmann::json report = nlohmann::json::parse(readFile(dir.file("r.json")));
  ASSERT_EQ(report["samples"].size(), static_cast<std::size_t>(samples));
  EXPECT_TRUE(report["samples"][0].contains("residual_mm"));
  EXPECT_TRUE(report.contains("robust_scale_mm"));
}

}  // namespace
}  // namespace pivotal::test

namespace pivotal::test {
namespace {

// Text that is not UTF-8 (a tool named in Latin-1 in a PLUS file) never fails
// an output: every JSON file is written with each invalid byte as U+FFFD, and
// it parses as JSON again.
TEST(NonUtf8Text, ALatinOneToolNameIsWrittenAsReplacementCharacters) {
  TempDir dir;
  std::string plus = readFile(std::string(PIVOTAL_SOURCE_DIR) + "/testdata/pivot_demo.igs.mha");
  for (std::size_t at = plus.find("StylusToTracker"); at != std::string::npos;
       at = plus.find("StylusToTracker", at + 1))
    plus.replace(at, 6, "Stylus\xE9");
  writeFile(dir.file("latin1.igs.mha"), plus);
  const CliRun r = runPivotal("calibrate " + dir.file("latin1.igs.mha") + " -q -o " + dir.file("t.json") +
                              " --report " + dir.file("r.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* file : {"t.json", "r.json"}) {
    nlohmann::json j;
    ASSERT_NO_THROW(j = nlohmann::json::parse(readFile(dir.file(file)))) << file;
    EXPECT_EQ(j["tool"], "Stylus\xEF\xBF\xBD") << file;
  }
}

// Labels that are not UTF-8, given on the command line in Latin-1 (as a
// Windows-1252 CSV would carry them): the landmark files are written, the
// JSON ones with U+FFFD, and registration reads them back and pairs them.
TEST(NonUtf8Text, LatinOneLabelsAreWrittenAndReadBack) {
  TempDir dir;
  const std::string demo = std::string(PIVOTAL_SOURCE_DIR) + "/testdata/";
  const std::string tool = dir.file("tool.json");
  ASSERT_EQ(runPivotal("calibrate " + demo + "pivot_demo.igs.mha -q -o " + tool).code, 0);
  const CliRun r =
      runPivotal("digitize " + demo + "landmarks_demo.igs.mha --tool Stylus --reference Reference --tool-file " + tool +
                 " --mode landmarks --labels \"$(printf 'P1\\377,P2,P3,P4,P5,P\\3516')\" -q -o " +
                 dir.file("l.mrk.json") + " -o " + dir.file("l.json") + " -o " + dir.file("l.fcsv"));
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* file : {"l.mrk.json", "l.json"}) {
    nlohmann::json j;
    ASSERT_NO_THROW(j = nlohmann::json::parse(readFile(dir.file(file)))) << file;
    EXPECT_NE(j.dump().find("P1\xEF\xBF\xBD"), std::string::npos) << file;
  }
  const CliRun reg = runPivotal("register --landmarks " + dir.file("l.mrk.json") + " --model-landmarks " + demo +
                                "phantom_landmarks.mrk.json -q -o " + dir.file("reg.json"));
  EXPECT_EQ(reg.code, 0) << reg.output;
  const CliRun fcsv = runPivotal("register --landmarks " + dir.file("l.fcsv") + " --model-landmarks " + demo +
                                 "phantom_landmarks.mrk.json -q -o " + dir.file("reg2.json"));
  EXPECT_EQ(fcsv.code, 0) << fcsv.output;
  nlohmann::json reg2;
  EXPECT_NO_THROW(reg2 = nlohmann::json::parse(readFile(dir.file("reg2.json"))));
  EXPECT_TRUE(reg2.is_object());
}

}  // namespace
}  // namespace pivotal::test
