// A simulated OpenIGTLink tracker for the browser test of `--serve`
// (tests/browser/serve_page.test.js): plays one phase of a session on
// 127.0.0.1 in real time (100 Hz; landmarks 50 Hz), prints `port N` on stdout once it listens, and exits
// when the script is done (every wait bounded). An optional second argument
// delays listening by that many milliseconds (the page opens first).
//   serve_session_server calibration   600 frames pivoting about one point (tip kLiveTip)
//   serve_session_server landmarks     pivoting on A, B, C: frames 0-59, 90-149, 180-239
//   serve_session_server sweep         a 600-frame stroke
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "igtl_test_server.h"
#include "live_test_util.h"
#include "pivotal/cal/simulate.h"

namespace {

using pivotal::test::IgtlStep;

IgtlStep step(const pivotal::Pose& pose, int i, std::int64_t period_us = 10000) {
  IgtlStep s;
  s.device = "StylusToTracker";
  s.pose = pose;
  s.timestamp_s = 1000.0 + 1e-6 * static_cast<double>(period_us) * i;
  s.at_us = 300000 + period_us * i;  // paced, after 0.3 s
  return s;
}

std::vector<IgtlStep> script(const std::string& phase) {
  std::vector<IgtlStep> out;
  if (phase == "calibration") {
    pivotal::cal::PivotSimOptions o;
    o.samples = 600;
    o.rate_hz = 100.0;
    o.tip_offset_mm = pivotal::test::kLiveTip;
    o.seed = 7;
    const pivotal::cal::PivotSimulation sim = pivotal::cal::simulatePivot(o);
    for (std::size_t i = 0; i < sim.samples.size(); ++i) {
      pivotal::Pose p = pivotal::Pose::Identity();
      p.linear() = sim.samples[i].rotation;
      p.translation() = sim.samples[i].position;
      out.push_back(step(p, static_cast<int>(i)));
    }
  } else if (phase == "landmarks") {
    const Eigen::Vector3d points[3] = {{990.0, 40.0, -30.0}, {1040.0, 45.0, -25.0}, {1010.0, 90.0, -28.0}};
    for (int i = 0; i < 240; ++i) {
      const int k = i / 90, in = i % 90;
      out.push_back(step(in < 60 ? pivotal::test::pivotPose(i, points[k]) : pivotal::test::strokePose(i), i, 20000));
    }
  } else if (phase == "sweep") {
    for (int i = 0; i < 600; ++i) out.push_back(step(pivotal::test::strokePose(i), i));
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3 || script(argv[1]).empty()) {
    std::fprintf(stderr, "usage: serve_session_server calibration|landmarks|sweep [START_DELAY_MS]\n");
    return 2;
  }
  const int delay_ms = argc == 3 ? std::atoi(argv[2]) : 0;
  pivotal::test::IgtlTestServer server(script(argv[1]), delay_ms, 3000);
  std::printf("port %d\n", server.port());
  std::fflush(stdout);
  server.join();
  return 0;
}
