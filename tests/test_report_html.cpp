// The HTML report in a real browser: headless Chromium renders it (screenshot),
// runs its script without errors, and the DOM holds every section and figure.
// The registration sections are fed from a registration.json fixture with the
// documented keys and a registered cloud with signed distances.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_test_util.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/report/report_html.h"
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

// The demo subject, then a registration.json fixture and a registered cloud in
// its sessions, then the report made again from those files.
fs::path demoReportWithRegistration(const test::TempDir& dir) {
  const fs::path out = dir.path() / "demo";
  const test::CliRun r =
      test::runPivotal("run " + std::string(PIVOTAL_SOURCE_DIR) + "/configs/demo.json -q --out " + out.string());
  EXPECT_EQ(r.code, 0) << r.output;
  const json truth = test::readJsonFile(std::string(PIVOTAL_SOURCE_DIR) + "/testdata/sweep_demo.truth.json");
  json reg;
  reg["model_from_reference"] = truth["model_from_reference"];
  reg["method"] = "landmarks+icp";
  reg["landmarks"] = {
      {"fre_rms_mm", 0.21}, {"per_landmark", json::array()}, {"predicted_tre_mm", json::array()}, {"fle_mm", 0.06}};
  for (int i = 1; i <= 6; ++i) {
    const std::string l = "P" + std::to_string(i);
    reg["landmarks"]["per_landmark"].push_back(
        {{"label", l}, {"residual_mm", 0.1 + 0.02 * i}, {"loo_error_mm", 0.2 + 0.03 * i}});
    reg["landmarks"]["predicted_tre_mm"].push_back({{"target", l}, {"tre_mm", 0.15 + 0.01 * i}});
  }
  reg["surface"] = {{"converged", true},
                    {"iterations", 14},
                    {"points_used", 700},
                    {"inlier_fraction", 0.97},
                    {"rms_mm", 0.31},
                    {"mean_mm", 0.25},
                    {"median_mm", 0.22},
                    {"p95_mm", 0.6},
                    {"max_mm", 1.1},
                    {"signed_mean_mm", 0.02},
                    {"weak_directions", json::array({"sliding along the long axis"})}};
  reg["transform_sd"] = {{"rotation_deg", {0.05, 0.04, 0.06}}, {"translation_mm", {0.1, 0.12, 0.09}}};
  reg["warnings"] = {"the sweep covers one side of the model only; touch the other side too"};
  for (const char* s : {"landmarks", "sweep"}) std::ofstream(out / "phantom" / s / "registration.json") << reg.dump(2);
  // Registered points with signed distances (the truth contacts, in the model frame).
  std::vector<io::CloudPoint> pts;
  const auto& m = truth["model_from_reference"];
  int k = 0;
  for (const auto& row : truth["sweep_contacts"]["rows"]) {
    io::CloudPoint p;
    Eigen::Vector3d x(row[4].get<double>(), row[5].get<double>(), row[6].get<double>());
    for (int i = 0; i < 3; ++i)
      p.position_mm[i] = m[i][0].get<double>() * x[0] + m[i][1].get<double>() * x[1] + m[i][2].get<double>() * x[2] +
                         m[i][3].get<double>();
    p.distance_mm = static_cast<float>(0.4 * std::sin(0.05 * k++));
    pts.push_back(p);
  }
  io::CloudMetadata meta;
  meta.frame = "model";
  io::writeCloud((out / "phantom/sweep/registered.pcd").string(), pts, meta);
  const std::string manifest = readText(out / "phantom/run.json");
  std::ofstream(out / "phantom/report.html") << pipeline::subjectReportHtml(manifest, (out / "phantom").string());
  return out / "phantom/report.html";
}

const char* const kIds[] = {"warnings",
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
  const std::string index = readText(html.parent_path().parent_path() / "index.html");
  EXPECT_NE(index.find("phantom/report.html"), std::string::npos);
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
