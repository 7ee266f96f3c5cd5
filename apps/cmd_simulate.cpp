// pivotal simulate pivot -o recording.igs.mha [--truth truth.json] [settings]
#include <CLI/CLI.hpp>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "cmd_simulate_session.h"
#include "pivotal/cal/simulate.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/plus_writer.h"
#include "pivotal/io/version.h"

namespace pivotal::app {
namespace {

int simulatePivotCommand(const cal::PivotSimOptions& o, const std::string& motion, const std::string& out,
                         const std::string& truth_path, const std::string& tool) {
  const cal::PivotSimulation sim = cal::simulatePivot(o);
  io::writeRecordingAtomic(out, {tool + "ToTracker"}, [&](io::PlusSequenceWriter& writer) {
    io::Frame frame;
    frame.tools.resize(1);
    for (const auto& s : sim.samples) {
      frame.index = s.index;
      frame.timestamp_s = s.timestamp_s;
      frame.tools[0].status = s.status;
      frame.tools[0].tracker_from_tool.linear() = s.rotation;
      frame.tools[0].tracker_from_tool.translation() = s.position;
      writer.write(frame);
    }
  });

  if (!truth_path.empty()) {
    nlohmann::json t;
    t["kind"] = "pivot";
    t["tool"] = tool;
    t["frame"] = "tracker";
    t["tip_offset_mm"] = io::vectorJson<nlohmann::json>(sim.tip_offset_mm);
    t["pivot_point_mm"] = io::vectorJson<nlohmann::json>(sim.pivot_point_mm);
    t["shaft_direction"] = io::vectorJson<nlohmann::json>(sim.shaft_direction);
    if (sim.spin_first < sim.samples.size()) t["spin_first_frame"] = sim.spin_first;
    nlohmann::json outliers = nlohmann::json::array();
    nlohmann::json invalid = nlohmann::json::array();
    for (std::size_t i = 0; i < sim.samples.size(); ++i) {
      if (sim.is_outlier[i] != 0) outliers.push_back(i);
      if (sim.samples[i].status != PoseStatus::kOk) invalid.push_back(i);
    }
    t["outlier_frames"] = outliers;
    t["invalid_frames"] = invalid;
    t["settings"] = {{"samples", o.samples},
                     {"rate_hz", o.rate_hz},
                     {"motion", motion},
                     {"cone_deg", o.cone_deg},
                     {"spin_deg", o.spin_deg},
                     {"spin_samples", o.spin_samples},
                     {"spin_range_deg", o.spin_range_deg},
                     {"spin_lean_deg", o.spin_lean_deg},
                     {"spin_wobble_deg", o.spin_wobble_deg},
                     {"position_noise_mm", o.position_noise_mm},
                     {"orientation_noise_deg", o.orientation_noise_deg},
                     {"outlier_fraction", o.outlier_fraction},
                     {"outlier_min_mm", o.outlier_min_mm},
                     {"outlier_max_mm", o.outlier_max_mm},
                     {"invalid_fraction", o.invalid_fraction},
                     {"slip_mm", o.slip_mm},
                     {"slip_at", o.slip_at},
                     {"seed", o.seed}};
    t["recording"] = out;
    t["pivotal_version"] = version();
    io::writeFileAtomic(truth_path, io::dumpJson(t, 2) + "\n");
  }
  std::cerr << "pivotal simulate pivot: wrote " << sim.samples.size() << " frames to " << out
            << (truth_path.empty() ? "" : " and the truth to " + truth_path) << "\n";
  return kExitOk;
}

}  // namespace

int RunSimulate(int argc, char** argv) {
  CLI::App app{"Synthetic recordings with known ground truth.", "pivotal simulate"};
  app.require_subcommand(1);
  auto* pivot = app.add_subcommand("pivot", "a pointer pivoting in a divot, written as a PLUS .igs.mha");
  cal::PivotSimOptions o;
  std::string out;
  std::string truth;
  std::string tool = "Stylus";
  std::string motion = "cone";
  std::vector<double> tip;
  std::vector<double> pivot_point;
  pivot->add_option("-o,--output", out, "recording to write (.igs.mha)")->required();
  pivot->add_option("--truth", truth, "truth JSON to write");
  pivot->add_option("--tool", tool, "tool name; the pose is written as <tool>ToTracker")->capture_default_str();
  pivot->add_option("--samples", o.samples, "number of frames")->capture_default_str();
  pivot->add_option("--rate-hz", o.rate_hz, "frame rate")->capture_default_str();
  pivot->add_option("--motion", motion, "cone|one-axis|still|spin")
      ->check(CLI::IsMember({"cone", "one-axis", "still", "spin"}))
      ->capture_default_str();
  pivot->add_option("--cone-deg", o.cone_deg, "largest tilt from upright")->capture_default_str();
  pivot->add_option("--spin-deg", o.spin_deg, "turning about the shaft, ±")->capture_default_str();
  pivot->add_option("--tip-offset-mm", tip, "true tip offset p (3 numbers)")->expected(3);
  pivot->add_option("--pivot-point-mm", pivot_point, "true pivot point q (3 numbers)")->expected(3);
  pivot->add_option("--position-noise-mm", o.position_noise_mm, "per-axis σ")->capture_default_str();
  pivot->add_option("--orientation-noise-deg", o.orientation_noise_deg, "per-axis σ")->capture_default_str();
  pivot->add_option("--outlier-fraction", o.outlier_fraction, "poses with the tip out of the divot")
      ->capture_default_str();
  pivot->add_option("--outlier-min-mm", o.outlier_min_mm, "smallest outlier displacement")->capture_default_str();
  pivot->add_option("--outlier-max-mm", o.outlier_max_mm, "largest outlier displacement")->capture_default_str();
  pivot->add_option("--invalid-fraction", o.invalid_fraction, "frames reported invalid")->capture_default_str();
  pivot->add_option("--slip-mm", o.slip_mm, "the divot point jumps by this much")->capture_default_str();
  pivot->add_option("--slip-at", o.slip_at, "where the slip happens, as a fraction of the recording")
      ->capture_default_str();
  pivot->add_option("--spin-samples", o.spin_samples, "frames of spinning about the shaft after the pivoting")
      ->capture_default_str();
  pivot->add_option("--spin-range-deg", o.spin_range_deg, "full range the spin sweeps, there and back")
      ->capture_default_str();
  pivot->add_option("--spin-wobble-deg", o.spin_wobble_deg, "the shaft circles this far while spinning")
      ->capture_default_str();
  std::vector<double> shaft;
  pivot->add_option("--shaft-direction", shaft, "true shaft direction, sensor frame, toward the tip (default: along p)")
      ->expected(3);
  pivot->add_option("--seed", o.seed, "RNG seed")->capture_default_str();
  const auto session = addSessionCommands(app);  // landmarks, sweep, phantom
  if (const auto code = parseCommandLine(app, "simulate", argc, argv)) return *code;
  return guarded("simulate", [&] {
    if (const int rc = runSessionCommands(*session); rc >= 0) return rc;
    refuseOutputsOverInputs({}, {{"-o", out}, {"--truth", truth}});
    if (tip.size() == 3) o.tip_offset_mm = Eigen::Vector3d(tip[0], tip[1], tip[2]);
    if (pivot_point.size() == 3) o.pivot_point_mm = Eigen::Vector3d(pivot_point[0], pivot_point[1], pivot_point[2]);
    if (shaft.size() == 3) o.shaft_direction = Eigen::Vector3d(shaft[0], shaft[1], shaft[2]);
    o.motion = motion == "one-axis" ? cal::PivotMotion::kOneAxis
               : motion == "still"  ? cal::PivotMotion::kStill
               : motion == "spin"   ? cal::PivotMotion::kSpin
                                    : cal::PivotMotion::kCone;
    requireValidOptions(*pivot, o.check());
    return simulatePivotCommand(o, motion, out, truth, tool);
  });
}

}  // namespace pivotal::app
