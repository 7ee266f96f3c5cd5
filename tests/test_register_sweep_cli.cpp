// `pivotal register --sweep` end to end: simulate a sweep session, digitize
// it, register the cloud to the mesh from a perturbed start (and jointly with
// landmarks), and compare with the simulator's truth; the registered cloud
// carries its signed distances; a mesh in metres is refused with a hint.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <vector>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/itk_transform.h"
#include "pivotal/io/landmark_files.h"
#include "pivotal/io/mesh_io.h"
#include "register_test_util.h"
#include "test_util.h"

namespace pivotal {
namespace {

using test::CliRun;
using test::readJsonFile;
using test::runPivotal;
using json = nlohmann::json;

using test::matrixOf;

std::string phantomStl() { return std::string(PIVOTAL_SOURCE_DIR) + "/testdata/phantom.stl"; }

// A registered cloud (.ply or .pcd): every point, in the model frame, with
// its signed distance. The digitized sweep keeps the lift-offs; the points
// used lie on the surface.
void expectRegisteredCloud(const std::string& path, const json& surface) {
  io::CloudMetadata meta;
  const auto pts = io::readCloud(path, &meta);
  EXPECT_EQ(pts.size(), surface["points_total"].get<std::size_t>()) << path;
  EXPECT_NE(meta.frame.find("model"), std::string::npos) << path;
  std::size_t small = 0;
  for (const auto& p : pts) small += std::isfinite(p.distance_mm) && std::abs(p.distance_mm) < 1.0f;
  EXPECT_GE(static_cast<double>(small), 0.9 * surface["points_used"].get<double>()) << path;
}

class RegisterSweepCli : public ::testing::Test {
 protected:
  test::TempDir dir;
  json truth;
  std::string tool, sweep;

  void SetUp() override {
    const std::string rec = dir.file("sweep.igs.mha"), truth_path = dir.file("truth.json");
    CliRun r = runPivotal("simulate sweep --mesh " + phantomStl() + " -o " + rec + " --truth " + truth_path +
                          " --strokes 16 --tip-radius-mm 1.5 --position-noise-mm 0.1 --orientation-noise-deg 0.05 "
                          "--seed 3");
    ASSERT_EQ(r.code, 0) << r.output;
    truth = readJsonFile(truth_path);
    tool = test::writeTruthToolFile(truth, dir.file("tool.json"));
    sweep = dir.file("sweep.pcd");
    r = runPivotal("digitize " + rec + " --tool-file " + tool +
                   " --tool Stylus --reference Reference --mode sweep -o " + sweep + " -q");
    ASSERT_EQ(r.code, 0) << r.output;
  }

  // The truth moved by 8 degrees and 6 mm.
  std::string perturbedInit() {
    Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
    d.linear() = Eigen::AngleAxisd(8.0 * M_PI / 180.0, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
    d.translation() = Eigen::Vector3d(3.0, -4.0, 3.0);
    const Eigen::Matrix4d m = d.matrix() * matrixOf(truth["model_from_reference"]);
    const std::string path = dir.file("init.txt");
    std::ofstream out(path);
    out.precision(17);
    for (int r = 0; r < 4; ++r) out << m(r, 0) << " " << m(r, 1) << " " << m(r, 2) << " " << m(r, 3) << "\n";
    return path;
  }
};

TEST_F(RegisterSweepCli, SweepFromAGivenStartRecoversTheTruth) {
  const std::string reg = dir.file("registration.json"), ply = dir.file("registered.ply"),
                    pcd = dir.file("registered.pcd");
  const CliRun r = runPivotal("register --sweep " + sweep + " --mesh " + phantomStl() + " --tool-file " + tool +
                              " --init " + perturbedInit() + " -o " + reg + " -o " + ply + " -o " + pcd);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("distance to the mesh"), std::string::npos) << r.output;
  const json j = readJsonFile(reg);
  EXPECT_EQ(j["method"], "surface");
  const json& s = j["surface"];
  for (const char* key : {"converged", "iterations", "points_used", "inlier_fraction", "rms_mm", "mean_mm", "median_mm",
                          "p95_mm", "max_mm", "signed_mean_mm", "weak_directions", "init"})
    EXPECT_TRUE(s.contains(key)) << key;
  EXPECT_TRUE(s["converged"].get<bool>());
  EXPECT_EQ(s["init"], "given");
  EXPECT_DOUBLE_EQ(j["tip_radius_mm"].get<double>(), 1.5);
  // Tip noise of 0.1 mm per axis plus orientation noise over a 160 mm shaft.
  EXPECT_LT(s["rms_mm"].get<double>(), 0.4);
  EXPECT_LT(std::abs(s["signed_mean_mm"].get<double>()), 0.05) << "the tip radius is accounted for";
  const Eigen::Matrix<double, 6, 1> e =
      test::transformError(matrixOf(j["model_from_reference"]), matrixOf(truth["model_from_reference"]));
  EXPECT_LT(e.head<3>().norm() * 180.0 / M_PI, 0.1) << e.transpose();
  EXPECT_LT(e.tail<3>().norm(), 0.3) << e.transpose();
  EXPECT_TRUE(j["transform_sd"]["translation_at_centroid_mm"].is_array());

  for (const std::string& path : {ply, pcd}) expectRegisteredCloud(path, s);
}

TEST_F(RegisterSweepCli, JointLandmarksAndSweepEndToEnd) {
  // A landmark session on the same phantom, pose and 1.5 mm ball tip: the
  // landmarks start the ICP and stay in it as a weighted term.
  const std::string lrec = dir.file("landmarks.igs.mha"), ltruth_path = dir.file("landmarks_truth.json");
  CliRun r = runPivotal("simulate landmarks --mesh " + phantomStl() + " -o " + lrec + " --truth " + ltruth_path +
                        " --count 6 --labels A,B,C,D,E,F --tip-radius-mm 1.5 --position-noise-mm 0.1 "
                        "--orientation-noise-deg 0.05 --seed 4");
  ASSERT_EQ(r.code, 0) << r.output;
  const json ltruth = readJsonFile(ltruth_path);
  ASSERT_EQ(ltruth["model_from_reference"], truth["model_from_reference"]);
  const std::string dig = dir.file("digitized.json");
  r = runPivotal("digitize " + lrec + " --tool-file " + tool +
                 " --tool Stylus --reference Reference --mode landmarks --labels A,B,C,D,E,F -o " + dig + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  json cps = json::array();
  for (const json& l : ltruth["landmarks"])
    cps.push_back({{"label", l["label"]}, {"position", l["model_mm"]}, {"positionStatus", "defined"}});
  json model;
  model["markups"] = json::array({{{"type", "Fiducial"}, {"coordinateSystem", "LPS"}, {"controlPoints", cps}}});
  const std::string model_path = dir.file("model.mrk.json");
  test::writeFile(model_path, model.dump());

  const std::string reg = dir.file("registration.json"), ply = dir.file("registered.ply"),
                    pcd = dir.file("registered.pcd"), tfm = dir.file("model.tfm"), mrk = dir.file("lm.mrk.json");
  r = runPivotal("register --landmarks " + dig + " --model-landmarks " + model_path + " --sweep " + sweep + " --mesh " +
                 phantomStl() + " --tool-file " + tool + " -o " + reg + " -o " + ply + " -o " + pcd + " -o " + tfm +
                 " -o " + mrk);
  ASSERT_EQ(r.code, 0) << r.output;
  const json j = readJsonFile(reg);
  EXPECT_EQ(j["method"], "landmarks+surface-joint");
  ASSERT_TRUE(j["landmarks"].is_object());
  EXPECT_EQ(j["landmarks"]["count"], 6);
  // The model landmarks were moved out by the tip radius along the normal.
  EXPECT_DOUBLE_EQ(j["landmarks"]["tip_radius_compensated_mm"].get<double>(), 1.5);
  const json& s = j["surface"];
  EXPECT_EQ(s["init"], "landmarks");
  EXPECT_TRUE(s["converged"].get<bool>());
  EXPECT_LT(std::abs(s["signed_mean_mm"].get<double>()), 0.05);

  // What each term contributes: the landmarks' share of the information on
  // each rotation and translation. Each landmark is the mean of a dwell of
  // ~60 frames (FLE ~0.03 mm here), each sweep point one frame (~0.35 mm):
  // 6 landmarks at 1/0.02² outweigh ~800 points at 1/0.35², so the landmarks
  // have most of it; the sweep still has a part. Scaling the landmark term
  // down by 1000 hands it to the sweep.
  auto shares = [](const json& surface) {
    std::vector<double> out;
    for (const char* key : {"landmark_share_rotation", "landmark_share_translation"}) {
      EXPECT_EQ(surface[key].size(), 3u) << key;
      for (const json& v : surface[key]) out.push_back(v.get<double>());
    }
    return out;
  };
  for (const double share : shares(s)) {
    EXPECT_GT(share, 0.5);
    EXPECT_LT(share, 0.995);
  }
  EXPECT_GT(s["landmark_rms_mm"].get<double>(), 0.0);
  EXPECT_LT(s["landmark_rms_mm"].get<double>(), 0.2);
  EXPECT_GT(s["effective_points"].get<double>(), 0.5 * s["points_used"].get<double>());
  EXPECT_LE(s["effective_points"].get<double>(), s["points_used"].get<double>());
  const std::string light = dir.file("light.json");
  r = runPivotal("register --landmarks " + dig + " --model-landmarks " + model_path + " --sweep " + sweep + " --mesh " +
                 phantomStl() + " --tool-file " + tool + " --landmark-weight 0.001 -o " + light + " -q");
  ASSERT_EQ(r.code, 0) << r.output;
  const json jl = readJsonFile(light);
  EXPECT_EQ(jl["method"], "landmarks+surface-joint");
  for (const double share : shares(jl["surface"])) EXPECT_LT(share, 0.1);

  // model_from_reference against the truth, and within the reported covariance.
  const Eigen::Matrix4d est = matrixOf(j["model_from_reference"]), truth_m = matrixOf(truth["model_from_reference"]);
  const Eigen::Matrix<double, 6, 1> e = test::transformError(est, truth_m);
  EXPECT_LT(e.head<3>().norm() * 180.0 / M_PI, 0.1) << e.transpose();
  EXPECT_LT(e.tail<3>().norm(), 0.3) << e.transpose();

  // Outputs: the Slicer transform, the registered clouds with their distances,
  // the digitized landmarks in the model frame.
  EXPECT_LT((io::readItkTransform(tfm) - io::slicerNodeFromModelFromReference(est)).cwiseAbs().maxCoeff(), 1e-9);
  for (const std::string& path : {ply, pcd}) expectRegisteredCloud(path, s);
  const auto registered = io::readLandmarkFile(mrk);
  const auto digitized = io::readLandmarkFile(dig, io::LandmarkSide::kDigitized);
  EXPECT_EQ(registered.declared_space, "LPS");
  ASSERT_EQ(registered.points.size(), 6u);
  const Eigen::Isometry3d truth_t(truth_m);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(registered.points[i].label, digitized.points[i].label);
    // Ball centres, mapped into the model: where the truth maps them.
    EXPECT_LT((registered.points[i].position_mm - truth_t * digitized.points[i].position_mm).norm(), 0.3) << i;
  }
}

TEST_F(RegisterSweepCli, MeshInMetresIsRefusedWithAHint) {
  const std::string reg = dir.file("registration.json");
  const CliRun r = runPivotal("register --sweep " + sweep + " --mesh " + phantomStl() + " --mesh-units in --init " +
                              perturbedInit() + " -o " + reg);
  // Inches make a mesh 25x too large: the sweep cannot lie on it (a robust
  // residual scale near 100 mm), refused with the units hint.
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("far above the 9.00 mm a sweep that touched the surface gives"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("is the mesh in the unit --mesh-units says (in)?"), std::string::npos) << r.output;
  // Simulate a model saved in metres: the mm mesh read as metres-to-mm of 1/1000.
  io::Mesh small = io::readMesh(phantomStl());
  for (auto& v : small.vertices) v /= 1000.0;
  const std::string metres = dir.file("metres.stl");
  io::writeMeshStl(metres, small);
  const CliRun bad = runPivotal("register --sweep " + sweep + " --mesh " + metres + " -o " + reg);
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--mesh-units m"), std::string::npos) << bad.output;
  const CliRun good = runPivotal("register --sweep " + sweep + " --mesh " + metres + " --mesh-units m --init " +
                                 perturbedInit() + " -o " + reg + " -q");
  EXPECT_EQ(good.code, 0) << good.output;
}

// Issue 18, class 8: an ICP that did not converge is refused, exit 1; a mesh
// 1000x too large (in mm, read as m) gets the units hint; a sweep of a small
// region of the mesh is no units problem and registers.
TEST_F(RegisterSweepCli, RefusesWhatDidNotConvergeAndHintsAtUnits) {
  const std::string reg = dir.file("registration.json");
  const CliRun once = runPivotal("register --sweep " + sweep + " --mesh " + phantomStl() + " --init " +
                                 perturbedInit() + " --levels 0 --max-iterations 1 -o " + reg);
  EXPECT_EQ(once.code, 1) << once.output;
  EXPECT_NE(once.output.find("surface registration refused: the ICP did not converge in 1 iterations"),
            std::string::npos)
      << once.output;
  const CliRun metres = runPivotal("register --sweep " + sweep + " --mesh " + phantomStl() + " --mesh-units m --init " +
                                   perturbedInit() + " -o " + reg);
  EXPECT_EQ(metres.code, 1) << metres.output;
  EXPECT_NE(metres.output.find("is the mesh in the unit --mesh-units says (m)? A mesh in mm read as m is 1000x too "
                               "large"),
            std::string::npos)
      << metres.output;
  // A patch: the sweep's points within 25 mm of its first one.
  const auto all = io::readCloud(sweep);
  std::vector<io::CloudPoint> patch;
  for (const auto& p : all)
    if ((p.position_mm - all.front().position_mm).norm() < 25.0) patch.push_back(p);
  ASSERT_GT(patch.size(), 30u);
  io::CloudMetadata meta;
  meta.tip_radius_mm = 1.5;
  const std::string patch_path = dir.file("patch.pcd");
  io::writeCloud(patch_path, patch, meta);
  const std::string truth_init = dir.file("truth_init.txt");
  {
    const Eigen::Matrix4d m = matrixOf(truth["model_from_reference"]);
    std::ofstream out(truth_init);
    out.precision(17);
    for (int r = 0; r < 4; ++r) out << m(r, 0) << " " << m(r, 1) << " " << m(r, 2) << " " << m(r, 3) << "\n";
  }
  const CliRun small = runPivotal("register --sweep " + patch_path + " --mesh " + phantomStl() + " --tool-file " +
                                  tool + " --init " + truth_init + " -o " + reg);
  EXPECT_EQ(small.code, 0) << small.output;
  EXPECT_EQ(small.output.find("--mesh-units says"), std::string::npos) << small.output;
}

TEST_F(RegisterSweepCli, BadSurfaceOptions) {
  const std::string reg = dir.file("registration.json");
  EXPECT_EQ(runPivotal("register --sweep " + sweep + " -o " + reg).code, 2);
  EXPECT_EQ(runPivotal("register --sweep " + sweep + " --mesh " + phantomStl() + " --kernel cauchy -o " + reg).code, 2);
  EXPECT_EQ(runPivotal("register --sweep " + sweep + " --mesh " + phantomStl() + " --levels 100,x -o " + reg).code, 2);
  EXPECT_EQ(runPivotal("register --sweep " + sweep + " --mesh " + phantomStl() + " --trim 0.95 -o " + reg).code, 2);
  const CliRun r = runPivotal("register --landmarks " + reg + " --model-landmarks " + reg + " -o " + dir.file("x.ply"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("needs --sweep"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace pivotal
