// The page of `--serve` with guidance, for the browser test: app::LiveServer
// (the code pivotal digitize runs) serves a sweep over a 100 mm square mesh of
// two patches, with every field of the `guidance` object (docs/live-page.md),
// for about SECONDS (default 4), then finishes as a capture does. The page's
// address goes to stderr, as pivotal prints it.
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <thread>

#include "live_serve.h"

int main(int argc, char** argv) {
  using nlohmann::json;
  const double seconds = argc > 1 ? std::atof(argv[1]) : 4.0;
  pivotal::app::ServedMesh mesh;
  constexpr int kN = 21;  // 5 mm grid
  for (int j = 0; j < kN; ++j)
    for (int i = 0; i < kN; ++i) mesh.mesh.vertices.emplace_back(5.0 * i, 5.0 * j, 0.0);
  for (int j = 0; j + 1 < kN; ++j)
    for (int i = 0; i + 1 < kN; ++i) {
      const int a = j * kN + i;
      mesh.mesh.triangles.emplace_back(a, a + 1, a + kN + 1);
      mesh.mesh.triangles.emplace_back(a, a + kN + 1, a + kN);
      mesh.patch_of_triangle.insert(mesh.patch_of_triangle.end(), 2, i >= 10 ? 17 : 3);
    }
  pivotal::app::LiveServer server("digitize", "sweep", "127.0.0.1:0", &mesh);
  server.setGuidance([] {
    return json{{"kind", "sweep"},
                {"model_from_reference", {1, 0, 0, 5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}},
                {"predicted_tre", {{{"target", "centroid"}, {"position_mm", {50, 50, 0}}, {"tre_mm", 1.23}}}},
                {"weak_directions", {"translation along z"}},
                {"next_patch", {{"id", 17}, {"center_mm", {75, 50, 0}}, {"normal", {0, 0, 1}}}},
                {"stop", {{"goal_mm", 1.0}, {"met", false}}},
                {"next_landmark", {{"label", "ASIS-R"}, {"model_mm", {20, 80, 0}}}},
                {"landmark_fit", {{"count", 4}, {"fre_mm", 0.8}, {"loo_mm", {{"A", 0.5}, {"B", 0.7}}}}},
                {"tilt", {{"direction", {1, 0, 0}}, {"text", "tilt towards +x"}}},
                {"messages", {"touch 4 again: it is 3.1 mm off the others"}}};
  });
  pivotal::pipeline::DigitizeRun run;
  run.mode = pivotal::pipeline::DigitizeMode::kSweep;
  run.tool_pose_name = "StylusToReference";
  run.frame = "Reference";
  run.tool.tip_offset_mm = Eigen::Vector3d(0, 0, -150);
  server.start(run);
  const int frames = static_cast<int>(seconds * 100);
  for (int k = 0; k < frames; ++k) {
    // A zig-zag over the left patch, 0.5 to 2.5 mm above the mesh.
    const double u = 2.0 + 40.0 * (k % 100) / 100.0, v = 5.0 + 0.9 * k * 100.0 / frames;
    const Eigen::Vector3d tip(u, v, 1.5 + std::sin(0.05 * k));
    pivotal::pipeline::PairedPose p;
    p.index = k;
    p.status = pivotal::PoseStatus::kOk;
    p.frame_from_tool.translation() = tip - run.tool.tip_offset_mm;
    server.pose(p);
    if (k % 5 == 0) {
      pivotal::io::CloudPoint c;
      c.position_mm = tip;
      c.frame = k;
      run.sweep.points.push_back(c);
    }
    if (k % 50 == 0) server.update(run);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  server.update(run);
  server.finish();
  return 0;
}
