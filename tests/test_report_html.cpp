// The HTML report in a real browser: headless Chromium renders it (screenshot),
// runs its script without errors, and the DOM holds every section and figure.
// The registration sections are fed from a registration fixture (a RegisterRun
// with landmark and surface fits) and a registered cloud with signed distances.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "cli_test_util.h"
#include "pivotal/batch/run_config.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/library_versions.h"
#include "pivotal/io/version.h"
#include "pivotal/report/report_html.h"
#include "pivotal/report/truth_compare.h"
#include "test_util.h"

namespace pivotal {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string shell(const std::string& cmd, int* code) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return out;
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = pclose(p);
  if (code != nullptr) *code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

std::string chromium() {
  for (const char* c : {"chromium", "chromium-browser", "google-chrome"}) {
    int code = 0;
    const std::string where = shell(std::string("command -v ") + c, &code);
    if (code == 0 && !where.empty()) return c;
  }
  return {};
}

// The stages of the demo subject run in process, as `pivotal run` runs them
// (with the tool file it calibrated), for the report's results.
struct DemoResults {
  pipeline::CalibrationRun calibration;
  std::map<std::string, pipeline::DigitizeRun> digitized;
  std::map<std::string, pipeline::RegisterRun> registered;
};

// A registration fixture: the true transform, six landmarks' residuals and
// predicted TREs, a surface fit with a weak direction, a technician's warning.
pipeline::RegisterRun registrationFixture(const json& truth) {
  pipeline::RegisterRun reg;
  reg.solved = true;
  reg.method = "landmarks+icp";
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k) reg.model_from_reference(i, k) = truth["model_from_reference"][i][k].get<double>();
  pipeline::LandmarkRegistrationResult lm;
  lm.fre_rms_mm = 0.21;
  lm.fle_mm = 0.06;
  for (int i = 1; i <= 6; ++i) {
    const std::string l = "P" + std::to_string(i);
    pipeline::LandmarkResidual r;
    r.label = l;
    r.residual_mm = 0.1 + 0.02 * i;
    r.loo_error_mm = 0.2 + 0.03 * i;
    lm.per_landmark.push_back(r);
    pipeline::TargetTre t;
    t.target = l;
    t.tre_mm = 0.15 + 0.01 * i;
    lm.predicted_tre.push_back(t);
  }
  reg.landmarks = lm;
  pipeline::SurfaceRegistrationResult surf;
  surf.converged = true;
  surf.iterations = 14;
  surf.points_used = 700;
  surf.inlier_fraction = 0.97;
  surf.rms_mm = 0.31;
  surf.mean_mm = 0.25;
  surf.median_mm = 0.22;
  surf.p95_mm = 0.6;
  surf.max_mm = 1.1;
  surf.signed_mean_mm = 0.02;
  surf.weak_directions = {"sliding along the long axis"};
  reg.surface = surf;
  // 1σ of rotation 0.05, 0.04, 0.06 deg and of translation 0.1, 0.12, 0.09 mm.
  const double rad = 3.14159265358979323846 / 180.0;
  const Eigen::Matrix<double, 6, 1> sd =
      (Eigen::Matrix<double, 6, 1>() << 0.05 * rad, 0.04 * rad, 0.06 * rad, 0.1, 0.12, 0.09).finished();
  reg.covariance = sd.cwiseAbs2().asDiagonal();
  reg.warnings = {"the sweep covers one side of the model only; touch the other side too"};
  return reg;
}

DemoResults runDemoStages(const pipeline::SubjectConfig& s, const std::string& tool_file, const json& truth) {
  DemoResults d;
  pipeline::CalibrationInput ci;
  ci.source = s.tool.calibration_source;
  ci.tool = s.tool.name;
  ci.reference = s.tool.calibration_reference;
  ci.tip_radius_mm = s.tool.tip_radius_mm;
  d.calibration = pipeline::runCalibration(ci, s.tool.calibration);
  for (const pipeline::SessionConfig& sc : s.sessions) {
    pipeline::DigitizeInput in;
    in.source = sc.source;
    in.tool = s.tool.name;
    in.reference = s.reference;
    in.tool_file = tool_file;
    in.mode = sc.mode;
    in.pairing = sc.pairing;
    in.landmarks = sc.landmarks;
    in.sweep = sc.sweep;
    d.digitized.emplace(sc.name, pipeline::runDigitize(in));
    d.registered.emplace(sc.name, registrationFixture(truth));
  }
  // The landmarks paired by geometry, one excluded as an outlier, a divot touched twice.
  pipeline::RegisterRun& lmk = d.registered.at("landmarks");
  lmk.assignment = "geometry";
  pipeline::LandmarkMatch match;
  for (std::size_t i = 0; i < 6; ++i) match.best.pairs.emplace_back(i, i);
  match.best.rms_mm = 0.2;
  match.second = match.best;
  std::swap(match.second->pairs[0].second, match.second->pairs[1].second);
  match.second->rms_mm = 0.9;
  match.gap_mm = 0.7;
  lmk.match = match;
  lmk.landmarks_all = lmk.landmarks;
  lmk.landmarks_all->fre_rms_mm = 0.84;
  lmk.excluded.push_back({"P4", 3.2, 1e-4});
  lmk.duplicates.push_back({"P2", "P2b", 0.6});
  lmk.duplicate_distance_mm = 9.0;
  // Registered points with signed distances (the truth contacts, in the model frame).
  pipeline::RegisterRun& sweep = d.registered.at("sweep");
  const auto& m = truth["model_from_reference"];
  int k = 0;
  for (const auto& row : truth["sweep_contacts"]["rows"]) {
    io::CloudPoint p;
    Eigen::Vector3d x(row[4].get<double>(), row[5].get<double>(), row[6].get<double>());
    for (int i = 0; i < 3; ++i)
      p.position_mm[i] = m[i][0].get<double>() * x[0] + m[i][1].get<double>() * x[1] + m[i][2].get<double>() * x[2] +
                         m[i][3].get<double>();
    p.distance_mm = static_cast<float>(0.4 * std::sin(0.05 * k++));
    sweep.registered_sweep.push_back(p);
  }
  return d;
}

// The demo subject through `pivotal run` (its folder and the study index),
// then its report made again from its stages' results with a registration
// fixture in its sessions.
fs::path demoReportWithRegistration(const test::TempDir& dir) {
  const fs::path out = dir.path() / "demo";
  const std::string config = std::string(PIVOTAL_SOURCE_DIR) + "/configs/demo.json";
  const test::CliRun r = test::runPivotal("run " + config + " -q --out " + out.string());
  EXPECT_EQ(r.code, 0) << r.output;
  const json truth = test::readJsonFile(std::string(PIVOTAL_SOURCE_DIR) + "/testdata/sweep_demo.truth.json");
  const pipeline::StudyConfig study = pipeline::readStudyConfig(config);
  const pipeline::SubjectConfig& s = study.subjects.at(0);
  const DemoResults d = runDemoStages(s, (out / "phantom/calibration/tool.json").string(), truth);
  pipeline::SubjectReport report;
  report.subject = s.name;
  report.study = study.study;
  report.status = pipeline::SubjectStatus::kComplete;
  using pipeline::StageKind;
  report.stages.emplace_back("calibration", StageKind::kCalibration);
  report.stages.emplace_back("landmarks", StageKind::kLandmarks);
  report.stages.emplace_back("sweep", StageKind::kSweep);
  report.stages.emplace_back("landmarks:registration", StageKind::kRegistration);
  report.stages.emplace_back("sweep:registration", StageKind::kRegistration);
  pipeline::InputFile recording;
  recording.role = "calibration recording";
  recording.path = s.tool.calibration_source.path;
  recording.size_bytes = fs::file_size(recording.path);
  report.provenance.inputs.push_back(recording);
  report.provenance.build.pivotal_version = version();
  report.provenance.build.git_revision = gitRevision();
  report.provenance.build.libraries = libraryVersions();
  report.results.calibration = &d.calibration;
  report.results.calibration_truth = s.tool.calibration_truth;
  for (const pipeline::SessionConfig& sc : s.sessions) {
    pipeline::SessionResults sr;
    sr.name = sc.name;
    sr.mode = sc.mode;
    sr.truth = sc.truth;
    sr.mesh = sc.mesh;
    sr.mesh_units = sc.mesh_units;
    sr.digitized = &d.digitized.at(sc.name);
    sr.registration = &d.registered.at(sc.name);
    report.results.sessions.push_back(sr);
  }
  const std::optional<pipeline::TruthComparison> cmp = pipeline::compareWithTruth(report.results);
  EXPECT_TRUE(cmp.has_value());
  report.truth = cmp ? &*cmp : nullptr;
  report.goals = study.goals;
  std::ofstream(out / "phantom/report.html") << pipeline::subjectReportHtml(report);
  return out / "phantom/report.html";
}

const char* const kIds[] = {"headline",
                            "headline-verdict",
                            "headline-figures",
                            "headline-tre",
                            "warnings",
                            "stages",
                            "calibration",
                            "fig-cal-residuals",
                            "fig-cal-histogram",
                            "fig-cal-coverage",
                            "cal-tip-offset",
                            "landmarks-landmarks",
                            "fig-landmarks-landmarks",
                            "sweep-sweep",
                            "registration-landmarks",
                            "registration-sweep",
                            "fig-distance-histogram-sweep",
                            "fig-views-sweep",
                            "transform-sweep",
                            "provenance"};

TEST(ReportHtml, SelfContainedWithEverySection) {
  test::TempDir dir;
  const fs::path html = demoReportWithRegistration(dir);
  const std::string text = readText(html);
  for (const char* id : kIds) EXPECT_NE(text.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  // Nothing is fetched: no external scripts, styles or images.
  for (const char* bad : {"src=\"http", "href=\"http", "@import", "<link", "src=\"//"})
    EXPECT_EQ(text.find(bad), std::string::npos) << bad;
  // The technician's words and the truth next to the estimate.
  EXPECT_NE(text.find("touch the other side too"), std::string::npos);
  EXPECT_NE(text.find("true error"), std::string::npos);
  EXPECT_NE(text.find("sliding along the long axis"), std::string::npos);
  // How the landmarks were paired, what was excluded, what looks touched twice.
  EXPECT_NE(text.find("Landmarks paired by geometry (<code>match: auto</code>): 6 pairs, RMS 0.200 mm; the next best "
                      "fits 0.700 mm RMS worse"),
            std::string::npos);
  EXPECT_NE(text.find("P4 (leave-one-out 3.200 mm). FRE RMS with every landmark 0.840 mm, without 0.210 mm"),
            std::string::npos);
  EXPECT_NE(text.find("P2 and P2b (0.600 mm)"), std::string::npos);
  const std::string index = readText(html.parent_path().parent_path() / "index.html");
  EXPECT_NE(index.find("phantom/report.html"), std::string::npos);
}

// The axis range a figure was drawn with (its data-x0/x1/y0/y1).
std::map<std::string, double> axisRange(const std::string& html, const std::string& id) {
  std::map<std::string, double> r;
  const std::size_t at = html.find("<svg id=\"" + id + "\"");
  if (at == std::string::npos) return r;
  const std::string tag = html.substr(at, html.find('>', at) - at);
  for (const char* key : {"x0", "x1", "y0", "y1"}) {
    const std::size_t k = tag.find(std::string("data-") + key + "=\"");
    if (k != std::string::npos) r[key] = std::stod(tag.substr(k + 9));
  }
  return r;
}

// The answer first, and every plot scaled to its inliers: the demo's 90
// outliers of up to 50 mm must not stretch the residual axis over 1.6 mm of
// inliers, and the distance histogram spans the used points, not the 100×
// larger range of the approach points.
TEST(ReportHtml, OpensWithTheAnswerAndScalesPlotsToTheirInliers) {
  test::TempDir dir;
  const fs::path out = dir.path() / "demo";
  const test::CliRun r =
      test::runPivotal("run " + std::string(PIVOTAL_SOURCE_DIR) + "/configs/demo.json -q --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string html = readText(out / "phantom/report.html");
  ASSERT_NE(html.find("id=\"headline\""), std::string::npos);
  EXPECT_LT(html.find("id=\"headline\""), html.find("id=\"warnings\"")) << "the answer comes before the warnings";
  EXPECT_NE(html.find("<span class=\"verdict-pass\">pass</span>"), std::string::npos) << "the demo meets its goals";
  // The residual plot: covers every inlier, not 10× more.
  const json report = test::readJsonFile((out / "phantom/calibration/report.json").string());
  double max_in = 0.0;
  double max_all = 0.0;
  for (const json& row : report["samples"]) {
    if (!row["residual_mm"].is_number()) continue;
    const double e = row["residual_mm"].get<double>();
    max_all = std::max(max_all, e);
    if (row["inlier"].get<bool>()) max_in = std::max(max_in, e);
  }
  ASSERT_GT(max_all, 10.0 * max_in) << "the demo recording has far outliers";
  const auto res = axisRange(html, "fig-cal-residuals");
  ASSERT_EQ(res.size(), 4u);
  EXPECT_GE(res.at("y1"), max_in);
  EXPECT_LT(res.at("y1"), 3.0 * max_in);
  EXPECT_NE(html.find("above"), std::string::npos) << "the clipped outliers are counted";
  const auto hist = axisRange(html, "fig-cal-histogram");
  EXPECT_GE(hist.at("x1"), max_in);
  EXPECT_LT(hist.at("x1"), 3.0 * max_in);
  // The distance histogram: spans the used points' distances.
  const json reg = test::readJsonFile((out / "phantom/sweep/registration.json").string());
  const double p95 = reg["surface"]["p95_mm"].get<double>();
  const auto dist = axisRange(html, "fig-distance-histogram-sweep");
  ASSERT_EQ(dist.size(), 4u);
  EXPECT_GE(dist.at("x1"), p95);
  EXPECT_LT(dist.at("x1"), 20.0 * p95);
  EXPECT_NE(html.find("class=\"out\""), std::string::npos) << "points not used are drawn red";
  // The study index: the table of headline figures and its plot.
  const std::string index = readText(out / "index.html");
  EXPECT_NE(index.find("id=\"study-figures\""), std::string::npos);
  EXPECT_NE(index.find("id=\"fig-study-figures\""), std::string::npos);
  EXPECT_NE(index.find("verdict-pass"), std::string::npos);
  const json run = test::readJsonFile((out / "phantom/run.json").string());
  EXPECT_EQ(run["headline"]["verdict"], "pass");
  EXPECT_GT(run["headline"]["tre_mm"].get<double>(), 0.0);
}

TEST(ReportHtml, RendersInHeadlessChromiumWithoutScriptErrors) {
  const std::string browser = chromium();
  if (browser.empty())
    GTEST_SKIP() << "chromium not installed (Debian package 'chromium'; scripts/install-deps.sh installs it)";
  test::TempDir dir;
  const fs::path html = demoReportWithRegistration(dir);
  const std::string common = "timeout 120 " + browser +
                             " --headless --no-sandbox --disable-gpu --no-first-run "
                             "--user-data-dir=" +
                             dir.file("profile") + " --window-size=1200,2000 ";
  const std::string url = "file://" + html.string();
  int code = 0;
  // One launch for the screenshot with the console logged, one for the DOM.
  const std::string shot = dir.file("shot.png");
  const std::string log = shell(common + "--enable-logging=stderr --v=0 --screenshot=" + shot + " " + url, &code);
  EXPECT_EQ(code, 0) << log;
  ASSERT_TRUE(fs::exists(shot)) << log;
  EXPECT_GT(fs::file_size(shot), 50000u) << "a blank page compresses far below this";
  EXPECT_EQ(log.find("Uncaught"), std::string::npos) << log;
  std::istringstream lines(log);
  for (std::string line; std::getline(lines, line);)
    EXPECT_EQ(line.find(":CONSOLE("), std::string::npos) << "console message: " << line;
  const std::string dom = shell(common + "--dump-dom " + url + " 2>/dev/null", &code);
  EXPECT_EQ(code, 0);
  EXPECT_NE(dom.find("data-report-script=\"ok\""), std::string::npos) << "the report's script did not run";
  for (const char* id : kIds) EXPECT_NE(dom.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  EXPECT_NE(dom.find("<svg id=\"fig-views-sweep\""), std::string::npos);
}

}  // namespace
}  // namespace pivotal
