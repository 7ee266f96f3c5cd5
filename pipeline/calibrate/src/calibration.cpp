#include "pivotal/calibrate/calibration.h"

#include <stdexcept>

#include "pivotal/io/error.h"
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

namespace {

// The pointer's and the reference's own poses, each in the tracker frame, for
// the time offset estimate (the whole recording: the estimate needs it all).
void readStreams(io::FrameSource& source, const io::ToolSelection& sel, std::vector<cal::TimedPose>& tool,
                 std::vector<cal::TimedPose>& reference) {
  io::Frame frame;
  while (source.next(frame)) {
    const io::ToolSample& t = frame.tools[sel.tool_index];
    const io::ToolSample& r = frame.tools[sel.reference_index];
    tool.push_back({frame.timestamp_s, t.tracker_from_tool, t.status});
    reference.push_back({frame.timestamp_s, r.tracker_from_tool, r.status});
  }
}

}  // namespace

CalibrationRun runCalibration(const CalibrationInput& input, const cal::PivotOptions& options) {
  CalibrationRun run;
  io::SourceSpec spec = input.source;
  if (!input.tool.empty() && spec.tool_name == "Tool") spec.tool_name = input.tool;
  auto source = io::openSource(spec, &run.format_note);
  run.source_description = source->describe();
  run.tip_radius_mm = input.tip_radius_mm;
  if (!input.estimate_time_offset) {
    io::ToolStream stream(std::move(source), input.tool, input.reference);
    run.tool_pose_name = stream.toolPoseName();
    run.frame = stream.frameName();
    run.tool_name = io::toolPart(run.tool_pose_name);
    io::TrackedPose pose;
    while (stream.next(pose)) run.samples.push_back(pivotSample(pose));
    run.source_warnings = stream.source().warnings();
    run.result = cal::calibratePivot(run.samples, options);
    return run;
  }

  const io::ToolSelection sel = io::selectTool(*source, input.tool, input.reference);
  run.tool_pose_name = sel.tool_pose_name;
  run.frame = sel.frame_name;
  run.tool_name = io::toolPart(run.tool_pose_name);
  if (input.reference.empty())
    throw std::invalid_argument("estimating the time offset needs a reference tool (--reference)");
  if (!sel.use_reference)
    io::throwInputError(run.source_description, 0,
                        "the source carries " + sel.tool_pose_name +
                            " itself, not the reference's own poses: no time offset between the two can be estimated");
  std::vector<cal::TimedPose> tool;
  std::vector<cal::TimedPose> reference;
  readStreams(*source, sel, tool, reference);
  run.time_offset = cal::estimateTimeOffset(tool, reference, input.time_offset);
  if (!run.time_offset->estimated) {
    run.result.refusal = "time offset not estimated: " + run.time_offset->refusal;
    run.result.samples_total = tool.size();
    for (std::size_t i = 0; i < tool.size(); ++i) {
      const bool ok = tool[i].status == PoseStatus::kOk && reference[i].status == PoseStatus::kOk;
      (ok ? run.result.samples_usable : run.result.samples_invalid) += 1;
    }
    run.source_warnings = source->warnings();
    return run;
  }
  // Calibrate with the estimate applied: the pointer at t paired with the
  // reference interpolated at t (TipStream, as digitizing pairs them).
  PairingSettings pairing;
  pairing.reference_time_offset_s = run.time_offset->reference_time_offset_s;
  pairing.max_pairing_gap_s = input.time_offset.max_gap_s;
  TipStream stream(io::openSource(spec), input.tool, input.reference, pairing);
  PairedPose pose;
  while (stream.next(pose))
    run.samples.push_back(
        pivotSample(io::TrackedPose{pose.index, pose.timestamp_s, pose.frame_from_tool, pose.status}));
  run.source_warnings = stream.source().warnings();
  run.result = cal::calibratePivot(run.samples, options);
  return run;
}

}  // namespace pivotal::pipeline
