// pivotal calibrate RECORDING [options] -o tool.json [-o stylus.xml] [--report report.json]
// pivotal calibrate SPIN_RECORDING --method spin --tool-file tool.json -o tool-with-shaft.json
#include <CLI/CLI.hpp>
#include <iostream>

#include "cli_common.h"
#include "cmd_calibrate_live.h"
#include "pivotal/calibrate/calibration.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/igtl_source.h"
#include "source_options.h"

namespace pivotal::app {

int RunCalibrate(int argc, char** argv) {
  CLI::App app{
      "Pivot calibration: the tip offset p (sensor frame) and pivot point q from a recording of the "
      "pointer pivoting in a divot, with residuals, coverage, uncertainty and quality gates.",
      "pivotal calibrate"};
  pipeline::CalibrationInput in;
  cal::PivotOptions opt;
  std::vector<std::string> outputs;
  std::string report;
  std::string method;
  addSourceOptions(app, in.source,
                   "PLUS .igs.mha/.seq.mha/.mhd/.seq.nrrd, NDI CSV, a pose table, 4x4 matrix text/folder, or "
                   "igtl://HOST:PORT (live)");
  app.add_option("--tool", in.tool, "tool name (Stylus reads StylusToTracker) or exact pose name");
  app.add_option("--reference", in.reference, "express poses relative to this tool (e.g. Reference)");
  addPivotOptions(app, opt, method, "quality gate", {"spin"});
  app.add_flag("--spin", in.spin,
               "the recording also holds a spin about the shaft: find it and calibrate the shaft's direction "
               "(the tip frame)");
  std::string tool_file;
  app.add_option("--tool-file", tool_file, "with --method spin: the tool.json or PLUS XML whose tip offset to use");
  app.add_option("--min-spin-deg", in.spin_options.min_spin_deg, "spin gate: smallest turn about the shaft")
      ->capture_default_str();
  app.add_option("--max-wobble-deg", in.spin_options.max_tilt_rms_deg,
                 "spin gate: largest RMS tilt of the shaft while spinning")
      ->capture_default_str();
  app.add_option("--threshold-mm", opt.threshold_mm, "inlier threshold of the robust method (0: from the data)")
      ->capture_default_str();
  app.add_option("--tip-radius-mm", in.tip_radius_mm, "radius of the ball tip, carried into the tool file")
      ->capture_default_str();
  app.add_flag("--slip-gate", opt.slip_gate, "fail the calibration when the slip check finds a slip");
  app.add_flag("--estimate-time-offset", in.estimate_time_offset,
               "estimate the offset to add to the reference's timestamps (the reference must move), then "
               "calibrate with it applied");
  app.add_option("--time-offset-range-s", in.time_offset.range_s, "search the offset in +-this range [s]")
      ->capture_default_str();
  app.add_option("-o,--output", outputs, "tool.json and/or PLUS stylus.xml (by extension)")->required();
  app.add_option("--report", report, "report.json with per-sample residuals");
  app.add_flag("-q,--quiet", "no summary on stderr");
  LiveCalibrateArgs live;  // RECORDING igtl://HOST:PORT calibrates live
  addLiveCalibrateOptions(app, live);
  if (const auto code = parseCommandLine(app, "calibrate", argc, argv)) return *code;
  return guarded("calibrate", [&]() -> int {
    std::vector<FileArgument> files = eachFile("-o", outputs);
    files.push_back({"--report", report});
    files.push_back({"--record", live.settings.record_path});
    refuseOutputsOverInputs({{"source", in.source.path}, {"--tool-file", tool_file}}, files);
    const bool spin_only = method == "spin";
    if (spin_only && tool_file.empty())
      throw UsageError("--method spin needs --tool-file: the tool offset p of an earlier pivot calibration");
    if (!spin_only && !tool_file.empty())
      throw UsageError("--tool-file belongs to --method spin (a pivot calibration finds its own tip offset)");
    if (spin_only && in.spin)
      throw UsageError("--spin finds a spin in a pivot recording; --method spin is a spin only");
    if (!spin_only) opt.method = *cal::parsePivotMethod(method);
    requireValidOptions(app, in.spin_options.check());
    if (in.tip_radius_mm < 0) throw UsageError("--tip-radius-mm must be >= 0");
    requireValidOptions(app, opt.check());
    if (app.count("--time-offset-range-s") > 0 && !in.estimate_time_offset)
      throw UsageError("--time-offset-range-s needs --estimate-time-offset");
    if (in.estimate_time_offset) {
      if (in.reference.empty())
        throw UsageError("--estimate-time-offset needs --reference: the offset is the reference's against the tool's");
      if (io::isIgtlAddress(in.source.path))
        throw UsageError("--estimate-time-offset works on a recording, not a live igtl:// source (record it first)");
      if (!(in.time_offset.range_s > 0.0 && in.time_offset.range_s <= 60.0))
        throw UsageError("--time-offset-range-s must be in (0, 60] s");
    }
    for (const auto& o : outputs) {
      const std::string ext = io::outputExtension(o);
      if (ext != ".json" && ext != ".xml")
        throw UsageError("-o " + o + ": unknown output type '" + ext + "' (use .json or .xml)");
    }
    if (io::isIgtlAddress(in.source.path)) {
      if (spin_only || in.spin)
        throw UsageError("spin calibration reads a recording: record the spin first (pivotal record)");
      return runLiveCalibrate(app, in, opt, live, outputs, report, app.count("--quiet") > 0);
    }
    rejectLiveOptions(live);
    if (spin_only) {
      const pipeline::SpinRun run = pipeline::runSpinCalibration(in, tool_file);
      if (run.spin.result.solved)
        for (const auto& o : outputs) pipeline::writeSpinOutput(run, o);
      if (!report.empty()) pipeline::writeSpinReportJson(run, report);
      if (app.count("--quiet") == 0) std::cerr << pipeline::spinSummary(run);
      if (!run.spin.result.solved) std::cerr << "pivotal calibrate: no tool file written (spin calibration refused)\n";
      return run.spin.result.passed() ? kExitOk : kExitFailed;
    }
    const pipeline::CalibrationRun run = pipeline::runCalibration(in, opt);
    // A refused calibration has no tip offset: writing a tool file would
    // hand the digitizer a zero offset. The report is written either way.
    if (run.result.solved)
      for (const auto& o : outputs) pipeline::writeCalibrationOutput(run, o);
    if (!report.empty()) pipeline::writeReportJson(run, report);
    if (app.count("--quiet") == 0) std::cerr << pipeline::humanSummary(run, opt);
    if (!run.result.solved) std::cerr << "pivotal calibrate: no tool file written (calibration refused)\n";
    if (run.time_offset && !run.time_offset->estimated && app.count("--quiet") > 0)
      std::cerr << "pivotal calibrate: " << run.result.refusal << "\n";
    return run.passed() ? kExitOk : kExitFailed;
  });
}

}  // namespace pivotal::app
