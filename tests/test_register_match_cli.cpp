// `pivotal register` with landmarks as real sessions leave them: labels
// missing or wrong (--match auto), a layout too symmetric to pair, a
// landmark touched badly (--exclude-outliers), and a divot touched twice.
// The digitized landmarks are a known rigid motion of the model's plus
// seeded noise, so every pairing and transform is checked against the truth.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <random>
#include <sstream>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/io/landmark_files.h"
#include "register_test_util.h"
#include "test_util.h"

namespace pivotal {
namespace {

using json = nlohmann::json;
using test::CliRun;
using test::readJsonFile;
using test::runPivotal;

struct Landmark {
  std::string label;
  Eigen::Vector3d p;
};

class RegisterMatchCli : public ::testing::Test {
 protected:
  test::TempDir dir;
  std::mt19937 rng{20261216};
  // reference → model is the inverse of this: digitized = motion · model.
  Eigen::Isometry3d motion =
      Eigen::Translation3d(12.0, -25.0, 31.0) * Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, 3.0).normalized());

  // Eight landmarks spread over a 120 mm phantom, no two alike in shape.
  std::vector<Landmark> model() {
    std::uniform_real_distribution<double> u(-60.0, 60.0);
    std::vector<Landmark> m;
    for (const char* label : {"A", "B", "C", "D", "E", "F", "G", "H"})
      m.push_back({label, Eigen::Vector3d(u(rng), u(rng), 0.5 * u(rng))});
    return m;
  }

  std::vector<Landmark> digitize(const std::vector<Landmark>& m, double noise_mm) {
    std::normal_distribution<double> n(0.0, noise_mm / std::sqrt(3.0));
    std::vector<Landmark> d;
    for (const Landmark& l : m) d.push_back({l.label, motion * l.p + Eigen::Vector3d(n(rng), n(rng), n(rng))});
    return d;
  }

  std::string csv(const std::string& name, const std::vector<Landmark>& points) {
    std::ostringstream s;
    s.precision(10);
    for (const Landmark& l : points) s << l.label << "," << l.p.x() << "," << l.p.y() << "," << l.p.z() << "\n";
    const std::string path = dir.file(name);
    test::writeFile(path, s.str());
    return path;
  }

  // The registration's error against the truth: rotation [deg], translation [mm].
  std::pair<double, double> error(const json& registration) const {
    const Eigen::Matrix<double, 6, 1> e =
        test::transformError(test::matrixOf(registration["model_from_reference"]), motion.inverse().matrix());
    return {e.head<3>().norm() * 180.0 / M_PI, e.tail<3>().norm()};
  }
};

TEST_F(RegisterMatchCli, AutoPairsShuffledGenericLabelsWithExtraAndMissingPoints) {
  const std::vector<Landmark> m = model();
  std::vector<Landmark> d = digitize(m, 0.3);
  d.pop_back();                                             // H was not touched
  d.push_back({"", motion * Eigen::Vector3d(90, 90, 40)});  // a touch off the landmarks
  std::shuffle(d.begin(), d.end(), rng);
  std::vector<std::string> truth_label;
  for (std::size_t i = 0; i < d.size(); ++i) {
    truth_label.push_back(d[i].label.empty() ? "none" : d[i].label);
    d[i].label = "L" + std::to_string(i + 1);
  }
  const std::string dig = csv("d.csv", d), mod = csv("m.csv", m), reg = dir.file("r.json"),
                    mrk = dir.file("r.mrk.json");
  // By label nothing pairs: refused, and the refusal says so.
  CliRun r = runPivotal("register --landmarks " + dig + " --model-landmarks " + mod + " -o " + reg);
  EXPECT_EQ(r.code, 1) << r.output;

  r = runPivotal("register --match auto --landmarks " + dig + " --model-landmarks " + mod + " -o " + reg + " -o " +
                 mrk);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("paired by geometry: 7 pairs"), std::string::npos) << r.output;
  const json j = readJsonFile(reg);
  EXPECT_EQ(j["assignment"], "geometry");
  EXPECT_EQ(j["inputs"]["match"], "auto");
  EXPECT_EQ(j["landmarks"]["count"], 7);
  const json& match = j["matching"];
  ASSERT_TRUE(match.is_object());
  EXPECT_FALSE(match["ambiguous"].get<bool>());
  // The runner-up pairs fewer landmarks, or fits far worse.
  EXPECT_TRUE(match["second"]["pairs"].size() < 7u || match["gap_mm"].get<double>() > 1.0) << match.dump();
  EXPECT_EQ(match["unpaired_model"], json::array({"H"}));
  ASSERT_EQ(match["unpaired_digitized"].size(), 1u);
  for (const json& pair : match["best"]["pairs"]) {
    const std::size_t i = std::stoul(pair["digitized"].get<std::string>().substr(1)) - 1;
    EXPECT_EQ(pair["model"], truth_label.at(i)) << pair.dump();
  }
  const std::size_t extra = std::stoul(match["unpaired_digitized"][0].get<std::string>().substr(1)) - 1;
  EXPECT_EQ(truth_label.at(extra), "none");
  const auto [deg, mm] = error(j);
  EXPECT_LT(deg, 0.5);
  EXPECT_LT(mm, 0.5);
  // The registered landmarks carry the model labels they were paired with.
  const auto out = io::readLandmarkFile(mrk);
  ASSERT_EQ(out.points.size(), d.size());
  for (std::size_t i = 0; i < d.size(); ++i) {
    const std::string want = truth_label[i] == "none" ? "(unpaired) " + d[i].label : truth_label[i];
    EXPECT_EQ(out.points[i].label, want);
  }
}

TEST_F(RegisterMatchCli, SymmetricLayoutIsRefusedNamingTheAlternatives) {
  // A square of divots: turned a quarter, it is itself.
  const std::vector<Landmark> m = {{"A", {0, 0, 0}}, {"B", {50, 0, 0}}, {"C", {50, 50, 0}}, {"D", {0, 50, 0}}};
  std::vector<Landmark> d = digitize(m, 0.2);
  for (std::size_t i = 0; i < d.size(); ++i) d[i].label = "P" + std::to_string(i + 1);
  const std::string reg = dir.file("r.json");
  const CliRun r = runPivotal("register --match auto --landmarks " + csv("d.csv", d) + " --model-landmarks " +
                              csv("m.csv", m) + " -o " + reg);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("too symmetric"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("'A' is 'P"), std::string::npos) << r.output;
  const json j = readJsonFile(reg);
  EXPECT_FALSE(j["solved"].get<bool>());
  EXPECT_NE(j["refusal"].get<std::string>().find("give the landmarks their labels"), std::string::npos);
}

TEST_F(RegisterMatchCli, LabelsThatDisagreeWithTheGeometryAreNamed) {
  const std::vector<Landmark> m = model();
  std::vector<Landmark> d = digitize(m, 0.3);
  const std::string mod = csv("m.csv", m), reg = dir.file("r.json");
  CliRun r = runPivotal("register --landmarks " + csv("d.csv", d) + " --model-landmarks " + mod + " -o " + reg);
  ASSERT_EQ(r.code, 0) << r.output;
  json j = readJsonFile(reg);
  EXPECT_EQ(j["assignment"], "labels");
  EXPECT_TRUE(j["matching"]["labels_agree"].get<bool>());
  EXPECT_EQ(r.output.find("disagree"), std::string::npos) << r.output;

  std::swap(d[1].label, d[4].label);  // B and E touched in each other's place
  r = runPivotal("register --landmarks " + csv("d.csv", d) + " --model-landmarks " + mod + " -o " + reg);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("the labels disagree with the geometry: 'E' is model 'B', 'B' is model 'E'"),
            std::string::npos)
      << r.output;
  j = readJsonFile(reg);
  EXPECT_FALSE(j["matching"]["labels_agree"].get<bool>());
  // --match auto uses the geometry's pairing and recovers the truth.
  r = runPivotal("register --match auto --landmarks " + csv("d.csv", d) + " --model-landmarks " + mod + " -o " + reg);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("the geometry's pairing is used"), std::string::npos) << r.output;
  const auto [deg, mm] = error(readJsonFile(reg));
  EXPECT_LT(deg, 0.5);
  EXPECT_LT(mm, 0.5);
}

TEST_F(RegisterMatchCli, ExcludeOutliersReportsBothRegistrations) {
  const std::vector<Landmark> m = model();
  std::vector<Landmark> d = digitize(m, 0.2);
  d[3].p += Eigen::Vector3d(4.0, -3.0, 2.0);  // D touched 5.4 mm off its divot
  const std::string dig = csv("d.csv", d), mod = csv("m.csv", m), reg = dir.file("r.json");
  CliRun r = runPivotal("register --landmarks " + dig + " --model-landmarks " + mod + " -o " + reg);
  ASSERT_EQ(r.code, 0) << r.output;
  json j = readJsonFile(reg);
  EXPECT_TRUE(j["excluded"].empty());
  EXPECT_TRUE(j["landmarks_all"].is_null());
  const double fre_all = j["landmarks"]["fre_rms_mm"].get<double>();
  const double err_all = error(j).second;

  r = runPivotal("register --exclude-outliers --landmarks " + dig + " --model-landmarks " + mod + " -o " + reg);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("without D (leave-one-out"), std::string::npos) << r.output;
  j = readJsonFile(reg);
  EXPECT_TRUE(j["inputs"]["exclude_outliers"].get<bool>());
  ASSERT_EQ(j["excluded"].size(), 1u) << j["excluded"].dump();
  EXPECT_EQ(j["excluded"][0]["label"], "D");
  EXPECT_GT(j["excluded"][0]["loo_error_mm"].get<double>(), 3.0);
  EXPECT_EQ(j["landmarks"]["count"], 7);
  EXPECT_EQ(j["landmarks_all"]["count"], 8);
  EXPECT_DOUBLE_EQ(j["landmarks_all"]["fre_rms_mm"].get<double>(), fre_all);
  EXPECT_LT(j["landmarks"]["fre_rms_mm"].get<double>(), 0.5);
  EXPECT_LT(error(j).second, 0.5 * err_all);
}

TEST_F(RegisterMatchCli, ADivotTouchedTwiceIsNamed) {
  const std::vector<Landmark> m = model();
  std::vector<Landmark> d = digitize(m, 0.2);
  d.insert(d.begin() + 1, {"A2", d[0].p + Eigen::Vector3d(0.5, 0.4, -0.3)});
  const std::string dig = csv("d.csv", d), mod = csv("m.csv", m), reg = dir.file("r.json");
  CliRun r = runPivotal("register --landmarks " + dig + " --model-landmarks " + mod + " -o " + reg);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("'A' and 'A2' lie 0.71 mm apart"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("probably the same divot touched twice"), std::string::npos) << r.output;
  json j = readJsonFile(reg);
  ASSERT_EQ(j["duplicates"].size(), 1u);
  EXPECT_EQ(j["duplicates"][0]["first"], "A");
  EXPECT_EQ(j["duplicates"][0]["second"], "A2");
  double spacing = 1e9;
  for (std::size_t a = 0; a < m.size(); ++a)
    for (std::size_t b = a + 1; b < m.size(); ++b) spacing = std::min(spacing, (m[a].p - m[b].p).norm());
  EXPECT_NEAR(j["duplicate_distance_mm"].get<double>(), 0.5 * spacing, 1e-6);  // the file holds 10 digits
  // A threshold below their distance: none named.
  r = runPivotal("register --duplicate-distance-mm 0.5 --landmarks " + dig + " --model-landmarks " + mod + " -o " +
                 reg);
  ASSERT_EQ(r.code, 0) << r.output;
  j = readJsonFile(reg);
  EXPECT_TRUE(j["duplicates"].empty());
  EXPECT_EQ(runPivotal("register --duplicate-distance-mm -1 --landmarks " + dig + " --model-landmarks " + mod).code, 2);
}

}  // namespace
}  // namespace pivotal
