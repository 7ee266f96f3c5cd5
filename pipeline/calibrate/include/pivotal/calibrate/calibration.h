#pragma once
// The calibration stage end to end: read a recording, calibrate, write the
// tool file, the PLUS XML and the report.

#include <optional>
#include <string>
#include <vector>

#include "pivotal/cal/pivot.h"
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
  /// Estimate the offset to add to the reference's timestamps from the data
  /// (cal::estimateTimeOffset; needs a reference with poses of its own), then
  /// calibrate with it applied through TipStream's interpolated pairing.
  bool estimate_time_offset = false;
  cal::TimeOffsetOptions time_offset;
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
  /// The estimate, when CalibrationInput::estimate_time_offset asked for one;
  /// a refused estimate refuses the calibration (result.refusal says why).
  std::optional<cal::TimeOffsetResult> time_offset;
};

/// Reads the whole recording's poses of the tool and calibrates. Throws
/// io::InputError on unreadable input.
CalibrationRun runCalibration(const CalibrationInput& input, const cal::PivotOptions& options);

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
