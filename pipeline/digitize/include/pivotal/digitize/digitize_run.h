#pragma once
// The digitizing stage end to end: open the source, read the tool file,
// digitize landmarks or a sweep, write the outputs and the report.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pivotal/digitize/digitize.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/open_source.h"

namespace pivotal::pipeline {

enum class DigitizeMode { kLandmarks, kSweep };

struct DigitizeRun;

struct DigitizeInput {
  io::SourceSpec source;
  std::string tool;       ///< --tool
  std::string reference;  ///< --reference (empty: tracker frame)
  std::string tool_file;  ///< tool.json or PLUS XML
  DigitizeMode mode = DigitizeMode::kLandmarks;
  PairingSettings pairing;
  LandmarkSettings landmarks;
  SweepSettings sweep;
  /// Called with the run so far whenever new frames arrived and at least
  /// checkpoint_interval_s of wall time passed since the last call (also
  /// while a live source waits for a message), so that a live capture can
  /// write its outputs as it goes. Empty: no checkpoints.
  std::function<void(const DigitizeRun&)> checkpoint;
  double checkpoint_interval_s = 0.5;  ///< [s]
  /// Asked after every checkpoint: a non-empty answer ends the capture with
  /// that end_reason (the guidance's stop rule: "goal met"). Empty: never.
  std::function<std::string(const DigitizeRun&)> stop_check;
  /// Called after every frame with the number of frames so far (progress; the
  /// CLI's test hook raises a signal from here).
  std::function<void(std::int64_t)> on_frame;
  /// Called once the source is open and the tool file read, with the run's
  /// names and tool filled in (no points yet): a live publisher sends the
  /// tip calibration from here.
  std::function<void(const DigitizeRun&)> on_start;
  /// Called with every paired pose of the pointer (usable or not), after the
  /// digitizer took it: a live publisher sends the pointer from here.
  std::function<void(const PairedPose&)> on_pose;
};

struct DigitizeRun {
  DigitizeMode mode = DigitizeMode::kLandmarks;
  io::ToolCalibration tool;
  std::string tool_pose_name;  ///< e.g. "StylusToReference"
  std::string frame;           ///< "tracker" or the reference's name
  std::string source_description;
  std::string format_note;
  bool interpolated = false;  ///< reference poses interpolated (time offsets differ)
  PairingSettings pairing;
  LandmarkResult landmarks;           ///< landmark mode
  SweepResult sweep;                  ///< sweep mode
  std::vector<std::string> warnings;  ///< tool file, source and stage warnings
  /// Live sources: why the stream ended ("stopped", "max frames", "duration",
  /// "idle timeout", "server lost"); empty for recordings.
  std::string end_reason;
  /// A live source whose server failed (io::IgtlSource::failure); empty otherwise.
  std::string live_failure;
};

/// Every problem of the settings the run uses: the pairing's, then the mode's.
[[nodiscard]] cal::SettingProblems checkSettings(const DigitizeInput& input);

/// Throws io::InputError on unreadable input, std::invalid_argument on bad
/// settings (every problem of checkSettings).
DigitizeRun runDigitize(const DigitizeInput& input);

/// Landmark mode succeeded: landmarks found, and as many as labels (if given).
bool digitizeSucceeded(const DigitizeRun& run);

/// The landmark JSON (docs/outputs.md, "Landmark JSON").
std::string landmarkJson(const DigitizeRun& run);
/// report.json: settings, counts, landmarks with covariances, rejected dwells, warnings.
std::string digitizeReportJson(const DigitizeRun& run);
/// The human summary printed to stderr.
std::string digitizeSummary(const DigitizeRun& run);

/// Checks an output path's extension for the mode before any work is done.
/// Throws std::invalid_argument naming the path.
void checkDigitizeOutput(DigitizeMode mode, const std::string& path);
/// Writes one output chosen by its extension: landmarks .mrk.json .fcsv .json
/// .pcd .ply; sweeps .pcd .ply.
void writeDigitizeOutput(const DigitizeRun& run, const std::string& path, io::CloudEncoding encoding);

}  // namespace pivotal::pipeline
