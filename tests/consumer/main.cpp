// Calibrates a pivot recording through the installed pivotal::calibrate and
// prints the tip offset p: calibrate_demo RECORDING [TOOL]
#include <cstdio>
#include <exception>

#include "pivotal/calibrate/calibration.h"
#include "pivotal/io/error.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: calibrate_demo RECORDING [TOOL]\n");
    return 2;
  }
  pivotal::pipeline::CalibrationInput in;
  in.source.path = argv[1];
  in.tool = argc > 2 ? argv[2] : "Stylus";
  try {
    const pivotal::pipeline::CalibrationRun run = pivotal::pipeline::runCalibration(in, {});
    if (!run.result.solved) {
      std::fprintf(stderr, "refused: %s\n", run.result.refusal.c_str());
      return 1;
    }
    const Eigen::Vector3d& p = run.result.tip_offset_mm;
    std::printf("p = %.17g %.17g %.17g\n", p.x(), p.y(), p.z());
    std::printf("rms = %.6f mm over %zu poses\n", run.result.rms_error_mm, run.result.samples_used);
    return run.result.passed() ? 0 : 1;
  } catch (const pivotal::io::InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
}
