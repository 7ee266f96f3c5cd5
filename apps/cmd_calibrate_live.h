#pragma once
// The live path of `pivotal calibrate igtl://HOST:PORT ...`: its options and
// its run (collect, show progress, stop on targets, write outputs).

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "pivotal/calibrate/live_calibration.h"

namespace pivotal::app {

struct LiveCalibrateArgs {
  pipeline::LiveCalibrationSettings settings;
  double max_skew_ms = 50.0;
  double idle_timeout_s = 0.0;
  double connect_timeout_s = 10.0;
  std::string publish;                ///< --publish [ADDR:]PORT (empty: none)
  std::string serve;                  ///< --serve [ADDR:]PORT (empty: none)
  std::vector<CLI::Option*> options;  ///< the live-only options, to refuse them for files
};

/// Adds --record, --target-*, --time-limit, --min-pose-change-*, --max-skew-ms,
/// --idle-timeout, --connect-timeout, --publish and --serve.
void addLiveCalibrateOptions(CLI::App& app, LiveCalibrateArgs& args);

/// Throws std::invalid_argument when a live-only option was given for a file.
void rejectLiveOptions(const LiveCalibrateArgs& args);

/// Checks the live settings (a usage error naming the options of `app`), runs
/// the live calibration and writes the outputs; returns the exit code
/// (0, 1 failed gate or refusal, 130/143 aborted by a second Ctrl-C / SIGTERM).
int runLiveCalibrate(const CLI::App& app, pipeline::CalibrationInput in, const cal::PivotOptions& options,
                     const LiveCalibrateArgs& args, const std::vector<std::string>& outputs, const std::string& report,
                     bool quiet);

}  // namespace pivotal::app
