// `pivotal run` as a lab runs it: the demo against its truth, parallel runs
// identical to serial ones, skip-unchanged and --force, --shard, a failing
// subject beside a good one, and an interrupted run that a re-run finishes.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "cli_test_util.h"
#include "pivotal/batch/batch_run.h"
#include "pivotal/batch/run_config.h"
#include "test_util.h"

namespace pivotal {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string testdata(const std::string& name) { return std::string(PIVOTAL_SOURCE_DIR) + "/testdata/" + name; }

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A study of `n` subjects s1..sn, each the demo's calibration, landmarks and sweep.
std::string writeStudy(const test::TempDir& dir, int n, const json& tool_extra = json::object()) {
  json j;
  j["study"] = "batch";
  j["output"] = "out";
  j["tool"] = {{"name", "Stylus"},
               {"calibration",
                {{"source", testdata("pivot_demo.igs.mha")},
                 {"tip_radius_mm", 1.5},
                 {"truth", testdata("pivot_demo.truth.json")}}}};
  j["reference"] = "Reference";
  j["subjects"] = json::array();
  for (int i = 1; i <= n; ++i) {
    json s;
    s["name"] = "s" + std::to_string(i);
    s["sessions"] = json::array({{{"name", "landmarks"},
                                  {"mode", "landmarks"},
                                  {"source", testdata("landmarks_demo.igs.mha")},
                                  {"landmarks", {{"labels", {"P1", "P2", "P3", "P4", "P5", "P6"}}}},
                                  {"truth", testdata("landmarks_demo.truth.json")}},
                                 {{"name", "sweep"}, {"mode", "sweep"}, {"source", testdata("sweep_demo.igs.mha")}}});
    if (i == 2 && !tool_extra.empty()) s["tool"] = tool_extra;
    j["subjects"].push_back(s);
  }
  const std::string path = dir.file("study.json");
  std::ofstream(path) << j.dump(2);
  return path;
}

// Every file under `root` (relative paths), sorted.
std::vector<std::string> filesUnder(const fs::path& root) {
  std::vector<std::string> out;
  if (!fs::exists(root)) return out;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) out.push_back(fs::relative(e.path(), root).string());
  std::sort(out.begin(), out.end());
  return out;
}

// A file's content with the output folder and the wall-clock times taken out.
std::string numericContent(const fs::path& file, const fs::path& root) {
  std::string text = readText(file);
  const std::string prefix = root.string();
  for (std::size_t pos = text.find(prefix); pos != std::string::npos; pos = text.find(prefix, pos))
    text.replace(pos, prefix.size(), "OUT");
  static const std::regex times("\"(created_utc|started_utc|finished_utc)\": \"[^\"]*\"");
  static const std::regex date("Date=\"[^\"]*\"");
  text = std::regex_replace(text, date, "Date=\"T\"");
  return std::regex_replace(text, times, "\"$1\": \"T\"");
}

TEST(BatchRun, DemoReproducesItsTruth) {
  test::TempDir dir;
  const fs::path out = dir.path() / "demo";
  const test::CliRun r =
      test::runPivotal("run " + std::string(PIVOTAL_SOURCE_DIR) + "/configs/demo.json --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("report: " + out.string() + "/index.html"), std::string::npos) << r.output;
  const json truth = test::readJsonFile((out / "phantom/truth.json").string());
  EXPECT_TRUE(truth["all_within_tolerance"].get<bool>()) << truth.dump(2);
  // Calibration: the tip offset within 0.1 mm of the truth and within 3 of its
  // own 1σ; every simulated outlier rejected.
  const json& cal = truth["calibration"];
  EXPECT_LT(cal["tip_offset_error_mm"].get<double>(), 0.1);
  EXPECT_LT(cal["tip_offset_error_mm"].get<double>(), 3.0 * cal["tip_offset_estimated_sd_mm"].get<double>() + 0.05);
  EXPECT_EQ(cal["outliers_rejected"], cal["outliers_true"]);
  // Landmarks: all six found, each within 3σ (+0.05 mm) of the true ball centre.
  const json& lm = truth["sessions"]["landmarks"];
  EXPECT_EQ(lm["landmarks_matched"], 6);
  EXPECT_LT(lm["rms_error_mm"].get<double>(), 0.15);
  // Sweep points against the simulated ball centres of their frames.
  const json& sw = truth["sessions"]["sweep"];
  EXPECT_GT(sw["points_compared"].get<int>(), 100);
  EXPECT_LT(sw["rms_error_mm"].get<double>(), 0.6);
  // Provenance: inputs with sizes and SHA-256 that agree with coreutils.
  const json run = test::readJsonFile((out / "phantom/run.json").string());
  EXPECT_EQ(run["status"], "complete");
  ASSERT_GE(run["inputs"].size(), 6u);
  for (const auto& in : run["inputs"]) {
    const std::string path = in["path"];
    EXPECT_EQ(in["size_bytes"].get<std::uintmax_t>(), fs::file_size(path)) << path;
    FILE* p = popen(("sha256sum '" + path + "'").c_str(), "r");
    ASSERT_NE(p, nullptr);
    char buf[128] = {0};
    ASSERT_NE(fgets(buf, sizeof buf, p), nullptr);
    pclose(p);
    EXPECT_EQ(std::string(buf).substr(0, 64), in["sha256"].get<std::string>()) << path;
  }
  for (const char* lib : {"eigen", "pcl", "nlohmann_json", "openigtlink", "onetbb", "openssl"})
    EXPECT_TRUE(run["libraries"].contains(lib)) << lib;
  EXPECT_FALSE(run["git_revision"].get<std::string>().empty());
  EXPECT_EQ(run["config"]["sessions"][0]["landmarks"]["labels"].size(), 6u);
  for (const auto& st : run["stages"]) EXPECT_EQ(st["status"], "ok") << st.dump();
  EXPECT_TRUE(fs::exists(out / "phantom/report.html"));
  EXPECT_TRUE(fs::exists(out / "index.html"));
  const json study = test::readJsonFile((out / "run.json").string());
  EXPECT_EQ(study["subjects"][0]["status"], "complete");
}

TEST(BatchRun, TwoJobsGiveTheSameNumbersAsOne) {
  test::TempDir dir;
  const std::string cfg = writeStudy(dir, 3);
  const fs::path a = dir.path() / "a", b = dir.path() / "b";
  const test::CliRun ra = test::runPivotal("run " + cfg + " --jobs 1 --out " + a.string());
  const test::CliRun rb = test::runPivotal("run " + cfg + " --jobs 2 --out " + b.string());
  ASSERT_EQ(ra.code, 0) << ra.output;
  ASSERT_EQ(rb.code, 0) << rb.output;
  const auto fa = filesUnder(a), fb = filesUnder(b);
  ASSERT_EQ(fa, fb);
  std::size_t compared = 0;
  for (const std::string& f : fa) {
    if (fs::path(f).extension() == ".html") continue;  // the report repeats run.json's numbers
    EXPECT_EQ(numericContent(a / f, a), numericContent(b / f, b)) << f;
    ++compared;
  }
  EXPECT_GE(compared, 3u * 9u);
  // Clouds are compared byte for byte (no times, no paths inside).
  EXPECT_EQ(readText(a / "s2/sweep/sweep.pcd"), readText(b / "s2/sweep/sweep.pcd"));
}

TEST(BatchRun, SkipsUnchangedSubjectsUnlessForced) {
  test::TempDir dir;
  const std::string cfg = writeStudy(dir, 2);
  const std::string out = (dir.path() / "out").string();
  ASSERT_EQ(test::runPivotal("run " + cfg).code, 0);
  const std::string first = readText(out + "/s1/run.json");
  const test::CliRun again = test::runPivotal("run " + cfg);
  EXPECT_EQ(again.code, 0) << again.output;
  EXPECT_NE(again.output.find("s1: unchanged since its last run"), std::string::npos) << again.output;
  EXPECT_EQ(readText(out + "/s1/run.json"), first) << "a skipped subject is not rewritten";
  // A changed setting is a changed config: that subject runs again.
  std::string text = readText(cfg);
  json j = json::parse(text);
  j["subjects"][1]["sessions"][1]["sweep"] = {{"min_spacing_mm", 0.75}};
  std::ofstream(cfg) << j.dump(2);
  const test::CliRun changed = test::runPivotal("run " + cfg);
  EXPECT_EQ(changed.code, 0);
  EXPECT_NE(changed.output.find("s1: unchanged"), std::string::npos);
  EXPECT_EQ(changed.output.find("s2: unchanged"), std::string::npos) << changed.output;
  // A changed input (by content, not by name) runs it again too.
  const std::string truth = dir.file("pivot_truth.json");
  fs::copy_file(testdata("pivot_demo.truth.json"), truth);
  j["tool"]["calibration"]["truth"] = truth;
  std::ofstream(cfg) << j.dump(2);
  ASSERT_EQ(test::runPivotal("run " + cfg).code, 0);
  std::ofstream(truth, std::ios::app) << "\n";
  const test::CliRun touched = test::runPivotal("run " + cfg);
  EXPECT_EQ(touched.output.find("unchanged"), std::string::npos) << touched.output;
  const test::CliRun forced = test::runPivotal("run " + cfg + " --force");
  EXPECT_EQ(forced.code, 0);
  EXPECT_EQ(forced.output.find("unchanged"), std::string::npos) << forced.output;
}

TEST(BatchRun, ShardRunsEveryNthSubject) {
  test::TempDir dir;
  const std::string cfg = writeStudy(dir, 3);
  const fs::path out = dir.path() / "out";
  const test::CliRun r = test::runPivotal("run " + cfg + " --shard 2/3");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(out / "s1"));
  EXPECT_TRUE(fs::exists(out / "s2/run.json"));
  EXPECT_FALSE(fs::exists(out / "s3"));
  // The index lists every subject of the study, run or not.
  const json study = test::readJsonFile((out / "run.json").string());
  ASSERT_EQ(study["subjects"].size(), 3u);
  EXPECT_EQ(study["subjects"][0]["status"], "not run");
  EXPECT_EQ(study["subjects"][1]["status"], "complete");
  ASSERT_EQ(test::runPivotal("run " + cfg + " --shard 1/3").code, 0);
  ASSERT_EQ(test::runPivotal("run " + cfg + " --shard 3/3").code, 0);
  const json all = test::readJsonFile((out / "run.json").string());
  for (const auto& s : all["subjects"]) EXPECT_EQ(s["status"], "complete");
  EXPECT_EQ(test::runPivotal("run " + cfg + " --shard 0/3").code, 2);
  EXPECT_EQ(test::runPivotal("run " + cfg + " --shard 4/3").code, 2);
  EXPECT_EQ(test::runPivotal("run " + cfg + " --shard x").code, 2);
}

// Two shards that end together: shard 1 reads the folder before shard 2 has
// written s2's run.json, which lands while shard 1 writes the study's files
// (the hook); shard 1 looks again, finds it changed and writes them again,
// with s2, so the index renamed last is complete.
TEST(BatchRun, ShardWritesTheStudyFilesAgainWhenAnotherShardEndsMeanwhile) {
  test::TempDir dir;
  const std::string cfg = writeStudy(dir, 2);
  const fs::path out = dir.path() / "out";
  const fs::path other = dir.path() / "other";
  ASSERT_EQ(test::runPivotal("run " + cfg + " --shard 2/2 --out " + other.string()).code, 0);
  pipeline::BatchOptions opt;
  opt.shard_index = 1;
  opt.shard_count = 2;
  std::vector<int> passes;
  bool landed = false;
  opt.after_study_files = [&](const std::string& folder, int pass) {
    EXPECT_EQ(fs::path(folder), out);
    passes.push_back(pass);
    if (!landed) fs::copy(other / "s2", out / "s2", fs::copy_options::recursive);
    landed = true;
  };
  const pipeline::BatchResult r = pipeline::runBatch({pipeline::readStudyConfig(cfg)}, opt);
  EXPECT_EQ(r.exitCode(), 0);
  EXPECT_EQ(passes, (std::vector<int>{0, 1}));
  const json study = test::readJsonFile((out / "run.json").string());
  ASSERT_EQ(study["subjects"].size(), 2u);
  EXPECT_EQ(study["subjects"][0]["status"], "complete");
  EXPECT_EQ(study["subjects"][1]["status"], "complete") << "the second pass lists the other shard's subject";
  // Without another shard ending meanwhile, one pass.
  passes.clear();
  opt.force = true;
  ASSERT_EQ(pipeline::runBatch({pipeline::readStudyConfig(cfg)}, opt).exitCode(), 0);
  EXPECT_EQ(passes, (std::vector<int>{0}));
}

TEST(BatchRun, AFailingSubjectDoesNotStopTheOthers) {
  test::TempDir dir;
  // s2's calibration gate is impossible to meet: it fails (exit 1), s1 and s3 complete.
  const std::string cfg = writeStudy(dir, 3, {{"calibration", {{"max_rms_mm", 0.01}}}});
  const test::CliRun r = test::runPivotal("run " + cfg + " --jobs 2");
  EXPECT_EQ(r.code, 1) << r.output;
  const fs::path out = dir.path() / "out";
  EXPECT_EQ(test::readJsonFile((out / "s1/run.json").string())["status"], "complete");
  EXPECT_EQ(test::readJsonFile((out / "s2/run.json").string())["status"], "failed");
  EXPECT_EQ(test::readJsonFile((out / "s3/run.json").string())["status"], "complete");
  EXPECT_NE(r.output.find("quality gate failed"), std::string::npos) << r.output;
  // The summary table names subject, stage, status and figures.
  EXPECT_NE(r.output.find("subject"), std::string::npos);
  EXPECT_NE(r.output.find("calibration  failed"), std::string::npos) << r.output;
}

void expectOnlyCompleteFiles(const fs::path& out) {
  for (const std::string& f : filesUnder(out)) {
    EXPECT_EQ(f.find(".tmp."), std::string::npos) << "temporary file left: " << f;
    if (fs::path(f).extension() == ".json") {
      EXPECT_NO_THROW((void)test::readJsonFile((out / f).string())) << f;
    }
  }
}

void interruptAndResume(const char* signal_name, int expected_code) {
  test::TempDir dir;
  const std::string cfg = writeStudy(dir, 2);
  const fs::path out = dir.path() / "out";
  const test::CliRun r = test::runPivotal(
      "run " + cfg + " --jobs 1",
      std::string("PIVOTAL_TEST_RAISE_AFTER_STEP=s1/landmarks PIVOTAL_TEST_RAISE_SIGNAL=") + signal_name);
  EXPECT_EQ(r.code, expected_code) << r.output;
  expectOnlyCompleteFiles(out);
  EXPECT_TRUE(fs::exists(out / "s1/landmarks/landmarks.json"));
  EXPECT_FALSE(fs::exists(out / "s1/sweep")) << "the sweep started after the stop";
  EXPECT_EQ(test::readJsonFile((out / "s1/run.json").string())["status"], "interrupted");
  EXPECT_FALSE(fs::exists(out / "s2/run.json"));
  const test::CliRun again = test::runPivotal("run " + cfg + " --jobs 1");
  EXPECT_EQ(again.code, 0) << again.output;
  EXPECT_EQ(again.output.find("unchanged"), std::string::npos) << "an interrupted subject is never skipped";
  expectOnlyCompleteFiles(out);
  EXPECT_EQ(test::readJsonFile((out / "s1/run.json").string())["status"], "complete");
  EXPECT_EQ(test::readJsonFile((out / "s2/run.json").string())["status"], "complete");
  EXPECT_TRUE(fs::exists(out / "s1/sweep/sweep.pcd"));
}

TEST(BatchRun, SigintStopsAtASafePointAndARerunFinishes) { interruptAndResume("INT", 130); }
TEST(BatchRun, SigtermStopsAtASafePointAndARerunFinishes) { interruptAndResume("TERM", 143); }

TEST(BatchRun, BadConfigIsRefusedBeforeAnythingRuns) {
  test::TempDir dir;
  const std::string cfg = writeStudy(dir, 1);
  json j = json::parse(readText(cfg));
  j["subjects"][0]["sessions"][0]["landmarks"]["dwell_tolerance_cm"] = 1;
  std::ofstream(cfg) << j.dump();
  const test::CliRun r = test::runPivotal("run " + cfg);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("/subjects/0/sessions/0/landmarks/dwell_tolerance_cm: unknown key; did you mean "
                          "'dwell_tolerance_mm'?"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir.path() / "out"));
}

TEST(BatchRun, RealRecordingsConfig) {
  PIVOTAL_REQUIRE_SHARED("lsqrrecipes/pivot_clean.txt");
  PIVOTAL_REQUIRE_SHARED("plus/ReferenceToRASCalibration.igs.mha");
  test::TempDir dir;
  const fs::path out = dir.path() / "real";
  const std::string cfg = std::string(PIVOTAL_SOURCE_DIR) + "/configs/real_data.json";
  // The config names ../shared/data beside the project; elsewhere it does not apply.
  if (fs::absolute(test::sharedData()).lexically_normal() !=
      (fs::path(PIVOTAL_SOURCE_DIR) / "../shared/data").lexically_normal())
    GTEST_SKIP() << "configs/real_data.json reads ../shared/data beside the project";
  const test::CliRun r = test::runPivotal("run " + cfg + " --jobs 2 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  // The published least-squares answer of the clean recording, and the robust
  // estimate of the outlier recording within half a millimetre of it.
  const Eigen::Vector3d published(-17.7799, 1.1113, -156.865);
  for (const char* subject : {"lsqr_clean", "lsqr_outliers"}) {
    const json tool = test::readJsonFile((out / subject / "calibration/tool.json").string());
    const Eigen::Vector3d p(tool["tip_offset_mm"][0].get<double>(), tool["tip_offset_mm"][1].get<double>(),
                            tool["tip_offset_mm"][2].get<double>());
    EXPECT_LT((p - published).norm(), std::string(subject) == "lsqr_clean" ? 0.01 : 0.5) << subject;
  }
  const json lm = test::readJsonFile((out / "plus_water_tank/landmarks/landmarks.json").string());
  EXPECT_EQ(lm["landmarks"].size(), 2u);
  EXPECT_EQ(lm["frame"], "Reference");
}

}  // namespace
}  // namespace pivotal
