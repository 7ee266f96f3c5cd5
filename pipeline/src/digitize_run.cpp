// Running the digitizing stage and summarising it for a person.

#include <sstream>

#include "pivotal/io/tool_file.h"
#include "pivotal/pipeline/digitize_run.h"

namespace pivotal::pipeline {
namespace {

std::string fmt(int digits, double v) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

std::string toolNameOf(const std::string& tool) {
  // The tool part of an exact pose name, for picking a PLUS XML element.
  const std::size_t to = tool.rfind("To");
  return to != std::string::npos && to > 0 && to + 2 < tool.size() ? tool.substr(0, to) : tool;
}

}  // namespace

DigitizeRun runDigitize(const DigitizeInput& in) {
  in.pairing.check();
  DigitizeRun run;
  run.mode = in.mode;
  run.pairing = in.pairing;
  if (in.mode == DigitizeMode::kLandmarks) in.landmarks.check();
  else in.sweep.check();
  run.tool = io::readToolFile(in.tool_file, toolNameOf(in.tool));
  run.warnings = run.tool.warnings;
  TipStream stream(io::openSource(in.source, &run.format_note), in.tool, in.reference, in.pairing);
  run.tool_pose_name = stream.toolPoseName();
  run.frame = stream.frameName();
  run.source_description = stream.source().describe();
  run.interpolated = stream.interpolating();
  if (!in.reference.empty() && !run.interpolated &&
      in.pairing.tool_time_offset_s != in.pairing.reference_time_offset_s)
    run.warnings.push_back("the source pairs " + run.tool_pose_name + " itself: time offsets only shift timestamps");
  const StreamCounts* counts = nullptr;
  if (in.mode == DigitizeMode::kLandmarks) {
    run.landmarks = digitizeLandmarks(stream, run.tool, in.landmarks);
    counts = &run.landmarks.counts;
    for (const auto& w : run.landmarks.warnings) run.warnings.push_back(w);
  } else {
    run.sweep = digitizeSweep(stream, run.tool, in.sweep);
    counts = &run.sweep.counts;
    for (const auto& w : run.sweep.warnings) run.warnings.push_back(w);
  }
  for (const auto& w : stream.source().warnings()) run.warnings.push_back(w);
  if (counts->invalid + counts->unpaired > 0)
    run.warnings.push_back(std::to_string(counts->invalid) + " frames without a usable pose, " +
                           std::to_string(counts->unpaired) + " without a reference pose near in time: no point");
  return run;
}

bool digitizeSucceeded(const DigitizeRun& run) {
  if (run.mode == DigitizeMode::kSweep) return !run.sweep.points.empty();
  return !run.landmarks.landmarks.empty() && !run.landmarks.label_mismatch;
}

std::string digitizeSummary(const DigitizeRun& run) {
  std::ostringstream s;
  const StreamCounts& c = run.mode == DigitizeMode::kLandmarks ? run.landmarks.counts : run.sweep.counts;
  s << "pivotal digitize: " << run.source_description << "\n"
    << "  tool " << run.tool_pose_name << ", tip offset from " << run.tool.kind << " " << run.tool.path << "\n"
    << "  frames " << c.frames << " (" << c.invalid << " invalid, " << c.unpaired << " unpaired); points in frame '"
    << run.frame << "'\n";
  if (run.interpolated)
    s << "  reference interpolated in time: skew mean " << fmt(4, c.skew_mean_s) << " s, max "
      << fmt(4, c.skew_max_s) << " s\n";
  if (run.mode == DigitizeMode::kLandmarks) {
    for (const Landmark& l : run.landmarks.landmarks)
      s << "  " << l.label << ": (" << fmt(2, l.position_mm.x()) << ", " << fmt(2, l.position_mm.y()) << ", "
        << fmt(2, l.position_mm.z()) << ") mm  ±" << fmt(2, l.uncertainty_mm) << " mm (tip offset "
        << fmt(2, l.systematic_uncertainty_mm) << ")  spread " << fmt(2, l.spread_rms_mm) << " rms, frames "
        << l.frame_first << "-" << l.frame_last << " (" << fmt(2, l.t_start_s) << "-" << fmt(2, l.t_end_s)
        << " s), pivot " << fmt(0, l.pivot_deg) << " deg, confidence " << fmt(2, l.confidence) << "\n";
    for (const RejectedDwell& r : run.landmarks.rejected)
      s << "  not a landmark: frames " << r.frame_first << "-" << r.frame_last << ": " << r.reason << "\n";
  } else {
    const SweepResult& w = run.sweep;
    s << "  kept " << w.points.size() << " points; dropped " << w.dropped_spacing << " (spacing), " << w.dropped_speed
      << " (speed), " << w.dropped_dwell << " (dwell); tip speed rms " << fmt(1, w.speed_rms_mm_s)
      << " mm/s, pairing skew error about " << fmt(3, w.skew_error_mm) << " mm\n";
  }
  for (const auto& w : run.warnings) s << "  warning: " << w << "\n";
  return s.str();
}

}  // namespace pivotal::pipeline
