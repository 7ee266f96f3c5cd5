#include "pivotal/calibrate/calibration.h"

#include "pivotal/io/tool_stream.h"

namespace pivotal::pipeline {

cal::PivotSample pivotSample(const io::TrackedPose& pose) {
  cal::PivotSample s;
  s.rotation = pose.pose.linear();
  s.position = pose.pose.translation();
  s.timestamp_s = pose.timestamp_s;
  s.index = pose.index;
  s.status = pose.status;
  return s;
}

CalibrationRun runCalibration(const CalibrationInput& input, const cal::PivotOptions& options) {
  CalibrationRun run;
  io::SourceSpec spec = input.source;
  if (!input.tool.empty() && spec.tool_name == "Tool") spec.tool_name = input.tool;
  auto source = io::openSource(spec, &run.format_note);
  run.source_description = source->describe();
  io::ToolStream stream(std::move(source), input.tool, input.reference);
  run.tool_pose_name = stream.toolPoseName();
  run.frame = stream.frameName();
  run.tool_name = io::toolPart(run.tool_pose_name);
  run.tip_radius_mm = input.tip_radius_mm;

  io::TrackedPose pose;
  while (stream.next(pose)) run.samples.push_back(pivotSample(pose));
  run.source_warnings = stream.source().warnings();
  run.result = cal::calibratePivot(run.samples, options);
  return run;
}

}  // namespace pivotal::pipeline
