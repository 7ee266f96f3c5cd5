#include "pivotal/calibrate/calibration.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "pivotal/io/error.h"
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

// The poses with the time offset estimated first and applied (false: the
// estimate was refused, and run.result says why).
bool readPosesWithTimeOffset(const CalibrationInput& input, CalibrationRun& run) {
  io::SourceSpec spec = input.source;
  if (!input.tool.empty() && spec.tool_name == "Tool") spec.tool_name = input.tool;
  auto source = io::openSource(spec, &run.format_note);
  run.source_description = source->describe();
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
    return false;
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
  return true;
}

}  // namespace

CalibrationRun runCalibration(const CalibrationInput& input, const cal::PivotOptions& options) {
  CalibrationRun run;
  run.tip_radius_mm = input.tip_radius_mm;
  if (!input.estimate_time_offset)
    readPoses(input, run);
  else if (!readPosesWithTimeOffset(input, run))
    return run;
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
