#pragma once
// The calibration stage end to end: read a recording, calibrate, write the
// tool file, the PLUS XML and the report.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/cal/pivot.h"
#include "pivotal/cal/spin.h"
#include "pivotal/cal/time_offset.h"
#include "pivotal/calibrate/tip_stream.h"
#include "pivotal/io/open_source.h"

namespace pivotal::io {
struct TrackedPose;
}

namespace pivotal::pipeline {

/// One tracked pose as a pivot sample (rotation, position, time, index, status).
cal::PivotSample pivotSample(const io::TrackedPose& pose);

struct CalibrationInput {
  io::SourceSpec source;
  std::string tool;       ///< --tool (may be empty for one-tool sources)
  std::string reference;  ///< --reference (empty: tracker frame)
  double tip_radius_mm = 0.0;
  /// --spin: the recording also holds a spin about the shaft; find it and
  /// calibrate the shaft's direction with the pivot's tip offset.
  bool spin = false;
  cal::SpinOptions spin_options;
  /// Estimate the offset to add to the reference's timestamps from the data
  /// (cal::estimateTimeOffset; needs a reference with poses of its own), then
  /// calibrate with it applied through TipStream's interpolated pairing.
  bool estimate_time_offset = false;
  cal::TimeOffsetOptions time_offset;
};

/// The shaft's direction from a spin, and the tip frame it gives.
struct SpinCalibration {
  bool requested = false;
  cal::SpinSegment segment;  ///< where the spin lies in a pivot recording (--spin)
  cal::SpinResult result;
  Eigen::Vector3d tip_offset_mm = Eigen::Vector3d::Zero();  ///< p the tip frame's origin is at
  std::string tip_offset_from;                              ///< "the pivoting in this recording", or the tool file
  /// StylusTip → Stylus: tip-frame coordinates into the sensor frame
  /// (rotation columns X, Y, Z of cal::tipFrameRotation; translation p);
  /// identity rotation when the shaft was not solved.
  [[nodiscard]] Eigen::Matrix4d tipToTool() const;
};

struct CalibrationRun {
  cal::PivotResult result;
  std::vector<cal::PivotSample> samples;
  std::string tool_name;       ///< "Stylus" (from the pose name "StylusToTracker")
  std::string tool_pose_name;  ///< "StylusToTracker"
  std::string frame;           ///< "tracker" or the reference's name
  std::string source_description;
  std::string format_note;  ///< what `auto` picked
  std::vector<std::string> source_warnings;
  double tip_radius_mm = 0.0;
  SpinCalibration spin;  ///< with --spin
  /// Every requested part solved and passed its gates (exit 0).
  [[nodiscard]] bool passed() const { return result.passed() && (!spin.requested || spin.result.passed()); }
  /// The estimate, when CalibrationInput::estimate_time_offset asked for one;
  /// a refused estimate refuses the calibration (result.refusal says why).
  std::optional<cal::TimeOffsetResult> time_offset;
};

/// Reads the whole recording's poses of the tool and calibrates. Throws
/// io::InputError on unreadable input.
CalibrationRun runCalibration(const CalibrationInput& input, const cal::PivotOptions& options);

/// Spin only (`calibrate --method spin --tool-file T`): the recording is a
/// spin about the shaft; the tip offset comes from the tool file.
struct SpinRun {
  SpinCalibration spin;
  std::vector<cal::PivotSample> samples;
  std::string tool_file;       ///< the tool file giving p
  std::string tool_file_text;  ///< its bytes (a tool.json is written back with the shaft added)
  bool tool_file_is_json = false;
  double tool_mean_error_mm = -1.0;  ///< the pivot's mean residual from a tool.json (-1: none)
  std::string tool_name;
  std::string tool_pose_name;
  std::string frame;
  std::string source_description;
  std::string format_note;
  std::vector<std::string> source_warnings;
};
SpinRun runSpinCalibration(const CalibrationInput& input, const std::string& tool_file);
/// Writes one output of a spin-only run: .json (the tool file's own keys with
/// `shaft` and `tip_to_tool` set; needs a tool.json --tool-file) or .xml.
void writeSpinOutput(const SpinRun& run, const std::string& path);
/// report.json of a spin-only run: the `shaft` object and per-sample rows.
void writeSpinReportJson(const SpinRun& run, const std::string& path);
std::string spinSummary(const SpinRun& run);

/// tool.json: the keys documented in docs/outputs.md (tool, method, tip_offset_mm, ...).
std::string toolJson(const CalibrationRun& run);
/// Writes report.json atomically: tool.json's keys, the slip check's chunks,
/// the covariances, then the per-sample rows (streamed: memory does not grow
/// with the recording). Throws io::InputError on a write failure.
void writeReportJson(const CalibrationRun& run, const std::string& path);
/// A PLUS CoordinateDefinitions element StylusTip → tool, as PLUS writes it.
std::string plusXml(const CalibrationRun& run);
/// The human summary printed to stderr.
std::string humanSummary(const CalibrationRun& run, const cal::PivotOptions& options);

/// Writes one output chosen by its extension (.json tool file, .xml PLUS).
/// Throws io::InputError on an unknown extension or a write failure.
void writeCalibrationOutput(const CalibrationRun& run, const std::string& path);

}  // namespace pivotal::pipeline
