#include "pivotal/calibrate/calibration.h"

#include <nlohmann/json.hpp>

#include "pivotal/io/tool_file.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::pipeline {
namespace {

// Reads the tool's poses and what describes them into a CalibrationRun or
// a SpinRun (the same fields in both).
template <typename Run>
void readPoses(const CalibrationInput& input, Run& r) {
  io::SourceSpec spec = input.source;
  if (!input.tool.empty() && spec.tool_name == "Tool") spec.tool_name = input.tool;
  auto source = io::openSource(spec, &r.format_note);
  r.source_description = source->describe();
  io::ToolStream stream(std::move(source), input.tool, input.reference);
  r.tool_pose_name = stream.toolPoseName();
  r.frame = stream.frameName();
  r.tool_name = io::toolPart(r.tool_pose_name);
  io::TrackedPose pose;
  while (stream.next(pose)) r.samples.push_back(pivotSample(pose));
  r.source_warnings = stream.source().warnings();
}

}  // namespace

cal::PivotSample pivotSample(const io::TrackedPose& pose) {
  cal::PivotSample s;
  s.rotation = pose.pose.linear();
  s.position = pose.pose.translation();
  s.timestamp_s = pose.timestamp_s;
  s.index = pose.index;
  s.status = pose.status;
  return s;
}

Eigen::Matrix4d SpinCalibration::tipToTool() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (result.solved) m.topLeftCorner<3, 3>() = cal::tipFrameRotation(result.axis_sensor);
  m.topRightCorner<3, 1>() = tip_offset_mm;
  return m;
}

CalibrationRun runCalibration(const CalibrationInput& input, const cal::PivotOptions& options) {
  CalibrationRun run;
  readPoses(input, run);
  run.tip_radius_mm = input.tip_radius_mm;
  run.result = cal::calibratePivot(run.samples, options);
  if (input.spin) {
    // The spin poses keep the tip in the divot too, so the pivot above used
    // them all; the shaft comes from the spin segment alone.
    SpinCalibration& spin = run.spin;
    spin.requested = true;
    spin.tip_offset_from = "the pivoting in this recording";
    if (!run.result.solved) {
      spin.result.refusal = "no tip offset to orient the shaft: the pivot calibration was refused";
      return run;
    }
    spin.tip_offset_mm = run.result.tip_offset_mm;
    spin.segment = cal::findSpinSegment(run.samples, spin.tip_offset_mm, input.spin_options);
    if (!spin.segment.found) {
      spin.result.refusal = "no spin about the shaft found in the recording: " + spin.segment.reason +
                            "; turn the pointer about its own shaft for a few seconds, tip in the divot";
      return run;
    }
    const std::vector<cal::PivotSample> part(run.samples.begin() + static_cast<std::ptrdiff_t>(spin.segment.first),
                                             run.samples.begin() + static_cast<std::ptrdiff_t>(spin.segment.last + 1));
    spin.result = cal::calibrateSpin(part, spin.tip_offset_mm, input.spin_options);
  }
  return run;
}

SpinRun runSpinCalibration(const CalibrationInput& input, const std::string& tool_file) {
  SpinRun run;
  run.tool_file = tool_file;
  run.tool_file_text = io::readToolFileText(tool_file);
  const io::ToolCalibration tool = io::readToolFile(tool_file, input.tool);
  run.tool_file_is_json = tool.kind == "tool.json";
  if (run.tool_file_is_json) {
    const auto j = nlohmann::json::parse(run.tool_file_text, nullptr, false);
    if (j.is_object() && j.contains("mean_error_mm") && j["mean_error_mm"].is_number())
      run.tool_mean_error_mm = j["mean_error_mm"].get<double>();
  }
  readPoses(input, run);
  for (const auto& w : tool.warnings) run.source_warnings.push_back(w);
  run.spin.requested = true;
  run.spin.tip_offset_mm = tool.tip_offset_mm;
  run.spin.tip_offset_from = tool_file;
  run.spin.result = cal::calibrateSpin(run.samples, tool.tip_offset_mm, input.spin_options);
  return run;
}

}  // namespace pivotal::pipeline
