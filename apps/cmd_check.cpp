// pivotal check tool.json RECORDING [options]: pivots once more and compares
// the tip offset with the stored calibration; appends the check to tool.json.
#include <CLI/CLI.hpp>
#include <iostream>

#include "cli_common.h"
#include "pivotal/calibrate/calibration.h"
#include "pivotal/calibrate/tool_check.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/file_hash.h"
#include "pivotal/io/igtl_source.h"
#include "pivotal/io/tool_file.h"
#include "source_options.h"

namespace pivotal::app {

int RunCheck(int argc, char** argv) {
  CLI::App app{
      "Checks a calibrated pointer before use: calibrates a short pivot recording (10-20 s) and compares its "
      "tip offset with the tool file's, against both uncertainties. Passes unless the tip moved by more than "
      "--gate-mm and significantly (Mahalanobis distance beyond the chi-square(3) quantile at --confidence); "
      "says what to do, and appends the check to tool.json's history without changing the calibration. "
      "Exit 0 passed, 1 failed or inconclusive, 2 bad input.",
      "pivotal check"};
  std::string tool_file;
  pipeline::CalibrationInput in;
  cal::PivotOptions opt;
  pipeline::ToolCheckSettings settings;
  std::string report;
  std::string method;
  app.add_option("tool_file", tool_file, "the stored calibration: tool.json (or a PLUS XML, without history)")
      ->required();
  addSourceOptions(app, in.source, "the check recording: any recording pivotal reads");
  app.add_option("--tool", in.tool, "tool name (default: the tool file's)");
  app.add_option("--reference", in.reference, "express poses relative to this tool, as the calibration did");
  addPivotOptions(app, opt, method, "the check recording's own gate");
  app.add_option("--gate-mm", settings.gate_mm, "a tip change larger than this (and significant) fails")
      ->capture_default_str();
  app.add_option("--confidence", settings.confidence, "level of the significance test (chi-square, 3 dof)")
      ->capture_default_str();
  app.add_flag("--no-history", "do not append the check to tool.json");
  app.add_option("--report", report, "the check as JSON (the history entry)");
  app.add_flag("-q,--quiet", "no summary on stderr");
  if (const auto code = parseCommandLine(app, "check", argc, argv)) return *code;
  return guarded("check", [&]() -> int {
    // The tool file is rewritten in place (its history) unless --no-history.
    const bool no_history = app.count("--no-history") > 0;
    std::vector<FileArgument> inputs{{"source", in.source.path}};
    if (no_history) inputs.push_back({"tool_file", tool_file});
    refuseOutputsOverInputs(inputs, {{"tool_file", no_history ? std::string() : tool_file}, {"--report", report}});
    opt.method = *cal::parsePivotMethod(method);
    requireValidOptions(app, opt.check());
    requireValidOptions(app, settings.check());
    if (io::isIgtlAddress(in.source.path))
      throw UsageError("check a recording: record the check first (pivotal record igtl://... -o check.igs.mha)");
    const io::ToolCalibration stored = io::readToolFile(tool_file, in.tool);
    const bool history = !no_history && stored.kind == "tool.json";
    if (in.tool.empty()) in.tool = stored.tool;
    const pipeline::CalibrationRun run = pipeline::runCalibration(in, opt);
    const pipeline::ToolCheck check = pipeline::checkTool(stored, run, settings);
    const std::string entry =
        pipeline::checkJson(check, settings, in.source.path, io::digestFile(in.source.path).sha256);
    if (history) pipeline::appendCheckHistory(tool_file, entry);
    if (!report.empty()) io::writeFileAtomic(report, entry + "\n");
    if (app.count("--quiet") == 0) {
      std::cerr << "pivotal check: " << run.tool_name << " (" << tool_file << ") with " << run.source_description
                << "\n"
                << pipeline::checkSummary(check, settings);
      for (const std::string& w : stored.warnings) std::cerr << "  warning: " << w << "\n";
      std::cerr << (history                      ? "  appended to the history in " + tool_file
                    : stored.kind == "tool.json" ? std::string("  not added to the history (--no-history)")
                                                 : "  no history: a " + stored.kind + " keeps none")
                << "\n";
    }
    return check.verdict == pipeline::CheckVerdict::kPassed ? kExitOk : kExitFailed;
  });
}

}  // namespace pivotal::app
