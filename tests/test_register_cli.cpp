// `pivotal register` end to end, as a user runs it: simulate a landmark
// session, digitize it, register it, and compare with the simulator's truth.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/io/itk_transform.h"
#include "pivotal/io/landmark_files.h"
#include "pivotal/register/register_run.h"
#include "register_test_util.h"
#include "test_util.h"

namespace pivotal {
namespace {

using test::CliRun;
using test::readJsonFile;
using test::runPivotal;
using json = nlohmann::json;

using test::matrixOf;

class RegisterCli : public ::testing::Test {
 protected:
  test::TempDir dir;

  // A tool file with the simulator's true tip offset.
  std::string toolFileFrom(const json& truth, double tip_sd_mm = 0.0) {
    return test::writeTruthToolFile(truth, dir.file("tool.json"), tip_sd_mm);
  }

  // The truth's model landmarks as a Slicer .mrk.json (LPS), labels in another case.
  std::string modelMarkups(const json& truth, std::size_t keep = 1000) {
    json cps = json::array();
    for (std::size_t i = 0; i < truth["landmarks"].size() && i < keep; ++i) {
      const json& l = truth["landmarks"][i];
      std::string label = l["label"].get<std::string>();
      for (char& c : label) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      cps.push_back({{"id", std::to_string(i)},
                     {"label", " " + label},
                     {"position", l["model_mm"]},
                     {"positionStatus", "defined"}});
    }
    json m;
    m["markups"] = json::array(
        {{{"type", "Fiducial"}, {"coordinateSystem", "LPS"}, {"coordinateUnits", "mm"}, {"controlPoints", cps}}});
    const std::string path = dir.file("model.mrk.json");
    test::writeFile(path, m.dump());
    return path;
  }

  std::string digitized(const std::string& recording, const std::string& tool, const std::string& labels) {
    const std::string out = dir.file("digitized.json");
    const CliRun r =
        runPivotal("digitize " + recording + " --tool-file " + tool +
                   " --tool Stylus --reference Reference --mode landmarks --labels " + labels + " -o " + out + " -q");
    EXPECT_EQ(r.code, 0) << r.output;
    return out;
  }
};

TEST_F(RegisterCli, SimulatedSessionRecoversTheTruth) {
  const std::string rec = dir.file("rec.igs.mha"), truth_path = dir.file("truth.json");
  CliRun r = runPivotal("simulate landmarks --mesh " + std::string(PIVOTAL_SOURCE_DIR) + "/testdata/phantom.stl -o " +
                        rec + " --truth " + truth_path +
                        " --count 8 --labels A,B,C,D,E,F,G,H --position-noise-mm 0.1 --orientation-noise-deg 0.05 "
                        "--seed 7");
  ASSERT_EQ(r.code, 0) << r.output;
  const json truth = readJsonFile(truth_path);
  const std::string dig = digitized(rec, toolFileFrom(truth), "A,B,C,D,E,F,G,H");
  const std::string reg = dir.file("registration.json"), tfm = dir.file("model.tfm"), mrk = dir.file("lm.mrk.json");
  r = runPivotal("register --landmarks " + dig + " --model-landmarks " + modelMarkups(truth) + " -o " + reg + " -o " +
                 tfm + " -o " + mrk);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("8 matched"), std::string::npos) << r.output;
  const json j = readJsonFile(reg);
  for (const char* key : {"solved", "method", "model_from_reference", "model_space", "landmarks", "surface",
                          "transform_sd", "warnings", "pivotal_version", "git_revision", "created_utc"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["method"], "landmarks");
  EXPECT_TRUE(j["surface"].is_null());
  EXPECT_EQ(j["model_space"], "LPS");
  EXPECT_EQ(j["reference_frame"], "Reference");
  const json& lm = j["landmarks"];
  for (const char* key : {"fre_rms_mm", "per_landmark", "predicted_tre_mm", "fle_mm", "fle_ci_mm", "fle_estimated",
                          "tip_offset_tre_mm", "matched", "unmatched_digitized", "unmatched_model", "scale"})
    EXPECT_TRUE(lm.contains(key)) << key;
  ASSERT_EQ(lm["per_landmark"].size(), 8u);
  for (const json& p : lm["per_landmark"]) {
    EXPECT_TRUE(p["loo_error_mm"].is_number());
    EXPECT_FALSE(p["flagged"].get<bool>()) << p.dump();
  }
  EXPECT_EQ(lm["predicted_tre_mm"][0]["target"], "landmark centroid");
  EXPECT_LT(lm["fre_rms_mm"].get<double>(), 0.2);

  // The bounds for 0.1 mm noise, and within what the reported covariance allows.
  const Eigen::Matrix4d truth_m = matrixOf(truth["model_from_reference"]), est = matrixOf(j["model_from_reference"]);
  const Eigen::Matrix<double, 6, 1> e = test::transformError(est, truth_m);
  EXPECT_LT(e.head<3>().norm() * 180.0 / M_PI, 0.05) << e.transpose();
  EXPECT_LT(e.tail<3>().norm(), 0.1) << e.transpose();
  Eigen::Matrix<double, 6, 6> cov;
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 6; ++b)
      cov(a, b) = j["transform_sd"]["covariance"][static_cast<std::size_t>(a)][static_cast<std::size_t>(b)];
  EXPECT_LT(e.dot(cov.ldlt().solve(e)), 22.46) << "chi-square(6) 99.9% bound";
  EXPECT_NEAR(j["transform_sd"]["rotation_deg"][0].get<double>(), std::sqrt(cov(0, 0)) * 180.0 / M_PI, 1e-12);

  // The Slicer transform reads back as F · model_from_reference; the registered
  // landmarks land on the model landmarks.
  EXPECT_LT((io::readItkTransform(tfm) - io::slicerNodeFromModelFromReference(est)).cwiseAbs().maxCoeff(), 1e-9);
  const auto reg_lm = io::readLandmarkFile(mrk);
  EXPECT_EQ(reg_lm.declared_space, "LPS");
  ASSERT_EQ(reg_lm.points.size(), 8u);
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(reg_lm.points[i].label, truth["landmarks"][i]["label"]);
    const json& m = truth["landmarks"][i]["model_mm"];
    EXPECT_LT((reg_lm.points[i].position_mm - Eigen::Vector3d(m[0], m[1], m[2])).norm(), 0.2) << i;
  }
}

TEST_F(RegisterCli, ShippedDemoWithMeshTargetsAndToolFile) {
  // testdata/landmarks_demo: a 1.5 mm ball tip touching surface landmarks, so
  // the digitized ball centres sit 1.5 mm off the model landmarks; with the
  // mesh the model landmarks are moved out by the radius along its normal, so
  // FRE is the tracker noise, and the reported uncertainty covers the error.
  const std::string base = std::string(PIVOTAL_SOURCE_DIR) + "/testdata/";
  const json truth = readJsonFile(base + "landmarks_demo.truth.json");
  const std::string tool = toolFileFrom(truth, 0.2);
  const std::string dig = digitized(base + "landmarks_demo.igs.mha", tool, "P1,P2,P3,P4,P5,P6");
  const std::string reg = dir.file("r.json");
  const CliRun r = runPivotal("register --landmarks " + dig + " --model-landmarks " + modelMarkups(truth) +
                              " --tool-file " + tool + " --mesh " + base + "phantom.stl -o " + reg + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output, "");
  const json j = readJsonFile(reg);
  const json& lm = j["landmarks"];
  ASSERT_EQ(lm["predicted_tre_mm"].size(), 9u);  // mesh centroid + 8 bounding-box corners
  EXPECT_EQ(lm["predicted_tre_mm"][0]["target"], "mesh centroid");
  EXPECT_NEAR(lm["tip_offset_tre_mm"].get<double>(), 0.2, 1e-9);
  for (const json& t : lm["predicted_tre_mm"])
    EXPECT_NEAR(t["tre_with_tip_offset_mm"].get<double>(), std::hypot(t["tre_mm"].get<double>(), 0.2), 1e-9);
  EXPECT_DOUBLE_EQ(j["tip_radius_mm"].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(lm["tip_radius_compensated_mm"].get<double>(), 1.5);
  EXPECT_LT(lm["fre_rms_mm"].get<double>(), 0.5) << "the tip radius is compensated";
  bool radius_warning = false;
  for (const json& w : j["warnings"]) radius_warning |= w.get<std::string>().find("ball centres") != std::string::npos;
  EXPECT_FALSE(radius_warning) << j["warnings"].dump();
  const Eigen::Matrix<double, 6, 1> e =
      test::transformError(matrixOf(j["model_from_reference"]), matrixOf(truth["model_from_reference"]));
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(std::abs(e[k]) * 180.0 / M_PI,
              3.0 * j["transform_sd"]["rotation_deg"][static_cast<std::size_t>(k)].get<double>());
    EXPECT_LT(std::abs(e[3 + k]), 3.0 * j["transform_sd"]["translation_mm"][static_cast<std::size_t>(k)].get<double>());
  }
}

TEST_F(RegisterCli, OptionsScaleFleTargets) {
  // Landmark files written by hand: digitized CSV, model CSV scaled by 1.01.
  test::writeFile(dir.file("d.csv"), "label,x,y,z\nA,0,0,0\nB,80,5,3\nC,10,60,-4\nD,-30,25,40\nE,55,45,30\n");
  test::writeFile(dir.file("m.csv"),
                  "A,0,0,0\nB,80.8,5.05,3.03\nC,10.1,60.6,-4.04\nD,-30.3,25.25,40.4\nE,55.55,45.45,30.3\n");
  test::writeFile(dir.file("t.csv"), "label,x,y,z\ntip of nose,100,0,0\n");
  const std::string reg = dir.file("r.json");
  CliRun r = runPivotal("register --landmarks " + dir.file("d.csv") + " --model-landmarks " + dir.file("m.csv") +
                        " --scale --fle-mm 0.5 --targets " + dir.file("t.csv") + " -o " + reg + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  json j = readJsonFile(reg);
  EXPECT_EQ(j["method"], "landmarks-similarity");
  EXPECT_NEAR(j["landmarks"]["scale"].get<double>(), 1.01, 1e-9);
  EXPECT_FALSE(j["landmarks"]["fle_estimated"].get<bool>());
  EXPECT_DOUBLE_EQ(j["landmarks"]["fle_mm"].get<double>(), 0.5);
  EXPECT_TRUE(j["landmarks"]["fle_ci_mm"][0].is_null());
  EXPECT_EQ(j["landmarks"]["predicted_tre_mm"][0]["target"], "tip of nose");
  EXPECT_LT(j["landmarks"]["fre_rms_mm"].get<double>(), 1e-9);
  // Rigid: the 1% scale is left as FRE.
  r = runPivotal("register --landmarks " + dir.file("d.csv") + " --model-landmarks " + dir.file("m.csv") + " -o " +
                 reg + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  j = readJsonFile(reg);
  EXPECT_EQ(j["method"], "landmarks");
  EXPECT_GT(j["landmarks"]["fre_rms_mm"].get<double>(), 0.1);
  // Three landmarks: no leave-one-out, said so.
  test::writeFile(dir.file("d3.csv"), "A,0,0,0\nB,80,5,3\nC,10,60,-4\n");
  r = runPivotal("register --landmarks " + dir.file("d3.csv") + " --model-landmarks " + dir.file("d3.csv") + " -o " +
                 reg);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(", leave-one-out n/a"), std::string::npos) << r.output;
  EXPECT_TRUE(readJsonFile(reg)["landmarks"]["per_landmark"][0]["loo_error_mm"].is_null());
}

TEST_F(RegisterCli, RefusalWritesTheReasonOnly) {
  test::writeFile(dir.file("d.csv"), "A,0,0,0\nB,80,5,3\nC,10,60,-4\n");
  test::writeFile(dir.file("m.csv"), "A,0,0,0\nB,80,5,3\nX,10,60,-4\n");
  const std::string reg = dir.file("r.json"), tfm = dir.file("r.tfm");
  CliRun r = runPivotal("register --landmarks " + dir.file("d.csv") + " --model-landmarks " + dir.file("m.csv") +
                        " -o " + reg + " -o " + tfm);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("registration refused: 2 landmark labels matched"), std::string::npos) << r.output;
  const json j = readJsonFile(reg);
  EXPECT_FALSE(j["solved"].get<bool>());
  EXPECT_NE(j["refusal"].get<std::string>().find("at least 3"), std::string::npos);
  EXPECT_TRUE(j["model_from_reference"].is_null());
  EXPECT_FALSE(std::ifstream(tfm).good());
  // Collinear: refused, the threshold named.
  test::writeFile(dir.file("m.csv"), "A,0,0,0\nB,80,0,0\nC,40,0,0\n");
  test::writeFile(dir.file("d.csv"), "A,0,0,0\nB,80,0,0\nC,40,0,0\n");
  r = runPivotal("register --landmarks " + dir.file("d.csv") + " --model-landmarks " + dir.file("m.csv") + " -o " +
                 reg);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("collinearity_threshold"), std::string::npos) << r.output;
}

TEST_F(RegisterCli, BadUsageAndInput) {
  test::writeFile(dir.file("d.csv"), "A,0,0,0\nB,80,5,3\nC,10,60,-4\n");
  const std::string d = dir.file("d.csv"), out = " -o " + dir.file("r.json");
  EXPECT_EQ(runPivotal("register --help").code, 0);
  EXPECT_NE(runPivotal("--help").output.find("register"), std::string::npos);
  CliRun r = runPivotal("register --landmarks " + d + " --model-landmarks " + dir.file("missing.csv") + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find(dir.file("missing.csv") + ": no such file"), std::string::npos) << r.output;
  r = runPivotal("register --landmarks " + d + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("go together"), std::string::npos) << r.output;
  r = runPivotal("register --landmarks " + d + " --model-landmarks " + d + " -o " + dir.file("r.stl"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("unknown type"), std::string::npos) << r.output;
  r = runPivotal("register --sweep " + dir.file("s.pcd") + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--sweep needs --mesh"), std::string::npos) << r.output;
  r = runPivotal("register" + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("nothing to register"), std::string::npos) << r.output;
  r = runPivotal("register --landmarks " + d + " --model-landmarks " + d + " --fle-mm -1" + out);
  EXPECT_EQ(r.code, 2);
  test::writeFile(dir.file("bad.csv"), "A,0,0,0\nB,80,x,3\n");
  r = runPivotal("register --landmarks " + d + " --model-landmarks " + dir.file("bad.csv") + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find(dir.file("bad.csv") + ":2:"), std::string::npos) << r.output;
  r = runPivotal("register --landmarks " + d + " --model-landmarks " + d + " --init " + dir.file("none.txt") + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("none.txt"), std::string::npos) << r.output;
}

// One check() holds every range check of the registration's settings: the
// CLI names each option out of range at once, runRegistration refuses them.
TEST_F(RegisterCli, EverySettingOutOfRangeIsNamedOnce) {
  pipeline::RegisterSettings s;
  EXPECT_TRUE(s.check().empty());
  s.fle_mm = 0.0;
  s.confidence_level = 1.0;
  s.collinearity_threshold = -1.0;
  s.tip_radius_mm = -2.0;
  s.surface.trim_fraction = 0.95;
  s.surface.max_iterations = 0;
  const cal::SettingProblems p = s.check();
  std::vector<std::string> fields;
  for (const auto& q : p) fields.push_back(q.field);
  EXPECT_EQ(fields, (std::vector<std::string>{"fle_mm", "collinearity_threshold", "confidence_level", "tip_radius_mm",
                                              "surface/max_iterations", "surface/trim_fraction"}));
  pipeline::RegisterInput in;
  static_cast<pipeline::RegisterSettings&>(in) = s;
  in.landmarks = in.model_landmarks = "x.csv";
  EXPECT_THROW(pipeline::runRegistration(in), std::invalid_argument);

  test::writeFile(dir.file("d.csv"), "A,0,0,0\nB,80,5,3\nC,10,60,-4\n");
  const std::string d = dir.file("d.csv");
  const CliRun r = runPivotal("register --landmarks " + d + " --model-landmarks " + d +
                              " --fle-mm 0 --confidence 1 --collinearity-threshold -1 --tip-radius-mm -2 --trim 0.95 "
                              "--max-iterations 0 -o " +
                              dir.file("r.json"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--fle-mm must be positive; --collinearity-threshold must be >= 0; --confidence must lie "
                          "between 0 and 1; --tip-radius-mm must be >= 0; --max-iterations must be at least 1; --trim "
                          "must be in [0, 0.9); see 'pivotal register --help'"),
            std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace pivotal
