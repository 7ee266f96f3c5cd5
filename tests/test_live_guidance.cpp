// `pivotal digitize igtl://... --model-landmarks | --mesh --init`: guidance
// while capturing, against the test server streaming simulated sessions on
// the phantom with known truth: the prompts on stderr, the guidance JSON and
// the stop rule.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_test_util.h"
#include "igtl_test_server.h"
#include "io_test_util.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/simulate/simulate_session.h"
#include "test_util.h"

namespace pivotal::test {
namespace {

// Both tools' poses of every frame, paced `period_us` apart.
std::vector<IgtlStep> script(const pipeline::SessionSimulation& sim, std::int64_t period_us) {
  std::vector<IgtlStep> out;
  for (std::size_t i = 0; i < sim.frames.size(); ++i) {
    const pipeline::SessionFrame& f = sim.frames[i];
    for (const auto& [device, pose] : {std::pair<std::string, Pose>{"ReferenceToTracker", f.tracker_from_reference},
                                       std::pair<std::string, Pose>{"StylusToTracker", f.tracker_from_stylus}}) {
      IgtlStep s;
      s.device = device;
      s.pose = pose;
      s.timestamp_s = f.timestamp_s;
      s.at_us = period_us * static_cast<std::int64_t>(i);
      out.push_back(s);
    }
  }
  return out;
}

std::string toolJson(const TempDir& dir, const pipeline::SessionSimOptions& o) {
  const std::string path = dir.file("tool.json");
  char text[256];
  std::snprintf(text, sizeof text,
                R"({"tool": "Stylus", "tip_offset_mm": [%.17g, %.17g, %.17g], "tip_radius_mm": %.17g})",
                o.tip_offset_mm.x(), o.tip_offset_mm.y(), o.tip_offset_mm.z(), o.tip_radius_mm);
  writeFile(path, text);
  return path;
}

nlohmann::json readJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

Eigen::Matrix4d rowMajor(const nlohmann::json& j) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = j.at(static_cast<std::size_t>(4 * r + c)).get<double>();
  return m;
}

std::string base(const IgtlTestServer& server, const std::string& tool, const std::string& mode) {
  return "digitize " + server.address() + " --tool Stylus --reference Reference --tool-file " + tool + " --mode " +
         mode + " --connect-timeout 5 --idle-timeout 1 ";
}

// A landmark session on the phantom touching `touched` (model positions, in
// order), streamed at 100 Hz (the 40 Hz session 2.5x faster), then the
// pointer carried away for 1.5 s (the stream goes on after the last landmark,
// as it does live); the model file lists `model`, labelled L1, L2, ...
struct LandmarkSession {
  pipeline::SessionSimOptions options;
  pipeline::SessionSimulation sim;
  CliRun run;
};

LandmarkSession landmarkSession(const TempDir& dir, const std::vector<Eigen::Vector3d>& model,
                                const std::vector<Eigen::Vector3d>& touched) {
  LandmarkSession out;
  pipeline::SessionSimOptions& o = out.options;
  o.position_noise_mm = 0.05;
  o.orientation_noise_deg = 0.02;
  o.dwell_s = 1.2;
  o.travel_s = 0.6;
  o.rest_s = 0.5;
  out.sim = pipeline::simulateLandmarkSession(pipeline::makePhantomMesh(40, 48), touched, {}, o);
  std::string csv = "label,x,y,z\n";
  for (std::size_t i = 0; i < model.size(); ++i) {
    char row[160];
    std::snprintf(row, sizeof row, "L%zu,%.6f,%.6f,%.6f\n", i + 1, model[i].x(), model[i].y(), model[i].z());
    csv += row;
  }
  writeFile(dir.file("model.csv"), csv);
  std::vector<IgtlStep> steps = script(out.sim, 10000);
  const std::vector<IgtlStep> last(steps.end() - 2, steps.end());
  for (int i = 1; i <= 150; ++i) {
    for (IgtlStep s : last) {
      if (s.device == "StylusToTracker") s.pose.translation() += Eigen::Vector3d(0.0, 0.0, 2.0 * i);
      s.timestamp_s += 0.025 * i;
      s.at_us += 10000 * i;
      steps.push_back(s);
    }
  }
  IgtlTestServer server(steps, 0, 3000);
  out.run = runPivotal(base(server, toolJson(dir, o), "landmarks") + "--model-landmarks " + dir.file("model.csv") +
                       " --stop-tre-mm 5 --guidance " + dir.file("g.json") + " -o " + dir.file("lm.json"));
  return out;
}

TEST(LiveGuidance, LandmarksArePromptedInOrderAndTheCaptureStopsWhenDone) {
  TempDir dir;
  const std::vector<Eigen::Vector3d> model = pipeline::pickSpreadVertices(pipeline::makePhantomMesh(40, 48), 5);
  const LandmarkSession s = landmarkSession(dir, model, model);
  const CliRun& r = s.run;
  const pipeline::SessionSimOptions& o = s.options;
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("guide: touch L1 next"), std::string::npos) << r.output;
  int prompts = 0;  // checkpoints come every 0.5 s: most labels are prompted on their own
  for (const char* label : {"L2", "L3", "L4", "L5"})
    prompts += r.output.find(std::string("guide: touch ") + label + " next") != std::string::npos ? 1 : 0;
  EXPECT_GE(prompts, 2) << r.output;
  EXPECT_NE(r.output.find("guide: every landmark is captured"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("stopped (goal met)"), std::string::npos) << r.output;
  const nlohmann::json g = readJson(dir.file("g.json"));
  EXPECT_EQ(g["kind"], "landmarks");
  EXPECT_EQ(g["captured"], 5);
  EXPECT_EQ(g["landmark_fit"]["count"], 5);
  EXPECT_TRUE(g["stop"]["met"].get<bool>());
  EXPECT_FALSE(g.contains("next_landmark"));
  const Eigen::Matrix4d est = rowMajor(g["model_from_reference"]);
  EXPECT_LT((est.topRightCorner<3, 1>() - o.model_from_reference.translation()).norm(), 1.0);
  EXPECT_LT((est.topLeftCorner<3, 3>() - o.model_from_reference.linear()).norm(), 0.02);
}

// L3 touched 4 mm off: named while the pointer is in hand; touched again at
// the end, the later touch replaces it and the capture stops at its goal.
TEST(LiveGuidance, ABadTouchIsNamedAndTouchedAgain) {
  TempDir dir;
  const std::vector<Eigen::Vector3d> model = pipeline::pickSpreadVertices(pipeline::makePhantomMesh(40, 48), 5);
  const Eigen::Vector3d off = model[2] + Eigen::Vector3d(4.0, 0.0, 0.0);
  const LandmarkSession s = landmarkSession(dir, model, {model[0], model[1], off, model[3], model[4], model[2]});
  const CliRun& r = s.run;
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("guide: touch L3 again: it is"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("stopped (goal met)"), std::string::npos) << r.output;
  const nlohmann::json g = readJson(dir.file("g.json"));
  EXPECT_EQ(g["captured"], 5);
  EXPECT_TRUE(g["landmark_fit"]["retouch"].empty()) << g.dump(2);
  EXPECT_LT(g["landmark_fit"]["fre_mm"].get<double>(), 0.5);
  // The landmark file has L3 from the second touch.
  const nlohmann::json lm = readJson(dir.file("lm.json"));
  bool found = false;
  for (const auto& l : lm["landmarks"]) {
    if (l["label"] != "L3") continue;
    found = true;
    const Eigen::Vector3d p(l["position_mm"][0].get<double>(), l["position_mm"][1].get<double>(),
                            l["position_mm"][2].get<double>());
    EXPECT_LT((p - s.sim.landmarks[5].tip_center_reference_mm).norm(), 0.5);
  }
  EXPECT_TRUE(found) << lm.dump(2);
}

TEST(LiveGuidance, SweepFollowsTheMeshAndStopsAtItsTreGoal) {
  TempDir dir;
  const io::Mesh mesh = pipeline::makePhantomMesh(40, 48);
  io::writeMeshStl(dir.file("phantom.stl"), mesh);
  pipeline::SessionSimOptions o;
  o.position_noise_mm = 0.05;
  o.orientation_noise_deg = 0.02;
  o.rest_s = 0.5;
  o.strokes = 24;
  o.lift_s = 0.3;
  const pipeline::SessionSimulation sim = pipeline::simulateSweepSession(mesh, o);
  // The sweep starts 1 degree and 1 mm off the truth (as from landmarks).
  Pose init = o.model_from_reference;
  init.linear() = Eigen::AngleAxisd(M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix() * init.linear();
  init.translation() += Eigen::Vector3d(1.0, 0.0, 0.0);
  nlohmann::json reg;
  for (int row = 0; row < 4; ++row) {
    nlohmann::json r = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) r.push_back(init.matrix()(row, c));
    reg["model_from_reference"].push_back(r);
  }
  writeFile(dir.file("init.json"), reg.dump());
  const std::string args = "--mesh " + dir.file("phantom.stl") + " --init " + dir.file("init.json") +
                           " --patches 32 --guidance " + dir.file("g.json") + " -o " + dir.file("s.pcd");
  {
    // No goal: the whole sweep, guided all along.
    IgtlTestServer server(script(sim, 0), 0, 3000);
    const CliRun r = runPivotal(base(server, toolJson(dir, o), "sweep") + args);
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("guide: sweep patch"), std::string::npos) << r.output;
    const nlohmann::json g = readJson(dir.file("g.json"));
    EXPECT_EQ(g["kind"], "sweep");
    EXPECT_TRUE(g["registered"].get<bool>()) << g.dump(2);
    EXPECT_GE(g["next_patch"]["id"].get<int>(), 0);
    EXPECT_LT(g["next_patch"]["id"].get<int>(), 32);
    EXPECT_EQ(g["predicted_tre"].size(), 9u);  // the centroid and 8 bounding-box corners
    const double tre = g["max_tre_mm"].get<double>();
    const Eigen::Matrix4d est = rowMajor(g["model_from_reference"]);
    const Eigen::Matrix4d truth = o.model_from_reference.matrix();
    // The estimate against the truth at every target: within 4 predicted TREs.
    for (const auto& t : g["predicted_tre"]) {
      const Eigen::Vector3d at(t["position_mm"][0].get<double>(), t["position_mm"][1].get<double>(),
                               t["position_mm"][2].get<double>());
      const Eigen::Vector3d moved = (est * truth.inverse() * at.homogeneous()).head<3>();
      EXPECT_LT((moved - at).norm(), 4.0 * tre + 0.05) << t.dump();
    }
  }
  {
    // With a goal the capture stops before the session ends.
    IgtlTestServer server(script(sim, 1000), 0, 3000);
    const CliRun r = runPivotal(base(server, toolJson(dir, o), "sweep") + args + " --stop-tre-mm 1.5");
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("stopped (goal met)"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("guide: stop: predicted TRE below 1.50 mm"), std::string::npos) << r.output;
    const nlohmann::json g = readJson(dir.file("g.json"));
    EXPECT_TRUE(g["stop"]["met"].get<bool>());
    EXPECT_LT(g["max_tre_mm"].get<double>(), 1.5);
    EXPECT_TRUE(g["weak_directions"].empty());
  }
  // Sweep guidance without its mesh and start is a usage error.
  IgtlTestServer idle({}, 0, 100);
  const CliRun bad = runPivotal(base(idle, toolJson(dir, o), "sweep") + "--stop-tre-mm 1 -o " + dir.file("t.pcd"));
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("needs --mesh and --init"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace pivotal::test
