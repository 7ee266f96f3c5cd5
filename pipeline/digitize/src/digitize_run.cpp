// Running the digitizing stage and summarising it for a person.

#include "pivotal/digitize/digitize_run.h"

#include <chrono>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "pivotal/cal/numbers.h"
#include "pivotal/io/igtl_source.h"
#include "pivotal/io/tool_file.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::pipeline {
namespace {

// The warnings every run (and every checkpoint) ends with.
void addClosingWarnings(DigitizeRun& run, const StreamCounts& counts, const std::vector<std::string>& stage,
                        io::FrameSource& source) {
  for (const auto& w : stage) run.warnings.push_back(w);
  for (const auto& w : source.warnings()) run.warnings.push_back(w);
  if (counts.invalid + counts.unpaired > 0)
    run.warnings.push_back(std::to_string(counts.invalid) + " frames without a usable pose, " +
                           std::to_string(counts.unpaired) + " without a reference pose near in time: no point");
}

}  // namespace

cal::SettingProblems checkSettings(const DigitizeInput& in) {
  cal::SettingProblems problems = in.pairing.check();
  for (cal::SettingProblem& p : in.mode == DigitizeMode::kLandmarks ? in.landmarks.check() : in.sweep.check())
    problems.push_back(std::move(p));
  return problems;
}

DigitizeRun runDigitize(const DigitizeInput& in) {
  cal::requireValid(checkSettings(in));
  DigitizeRun run;
  run.mode = in.mode;
  run.pairing = in.pairing;
  // A live source calls back while it waits, so that what arrived is flushed
  // even when the stream falls silent; the checkpoint exists once the stream does.
  std::function<void()> flush_if_due;
  io::SourceSpec spec = in.source;
  if (io::isIgtlAddress(spec.path) && in.tool.empty())
    throw std::invalid_argument("a live source needs --tool (e.g. --tool Stylus)");
  if (io::isIgtlAddress(spec.path) && spec.live_tools.empty()) {
    spec.live_tools = {in.tool};
    if (!in.reference.empty()) spec.live_tools.push_back(in.reference);
  }
  if (in.checkpoint)
    spec.on_wait = [&flush_if_due] {
      if (flush_if_due) flush_if_due();
    };
  TipStream stream(io::openSource(spec, &run.format_note), in.tool, in.reference, in.pairing);
  // The PLUS XML element is picked by the resolved tool (an NDI port alias
  // or an exact pose name both give `Stylus`); no --tool: the only element.
  run.tool = io::readToolFile(in.tool_file, in.tool.empty() ? std::string() : io::toolPart(stream.toolPoseName()));
  run.warnings = run.tool.warnings;
  run.tool_pose_name = stream.toolPoseName();
  run.frame = stream.frameName();
  run.source_description = stream.source().describe();
  run.interpolated = stream.interpolating();
  if (!in.reference.empty() && !run.interpolated && in.pairing.tool_time_offset_s != in.pairing.reference_time_offset_s)
    run.warnings.push_back("the source pairs " + run.tool_pose_name + " itself: time offsets only shift timestamps");

  if (in.on_start) in.on_start(run);

  std::unique_ptr<LandmarkDigitizer> landmarks;
  std::unique_ptr<SweepDigitizer> sweep;
  if (in.mode == DigitizeMode::kLandmarks)
    landmarks = std::make_unique<LandmarkDigitizer>(run.tool, in.landmarks);
  else
    sweep = std::make_unique<SweepDigitizer>(run.tool, in.sweep);
  // Fills `out` with the result so far (the final one moves the cloud out).
  const auto complete = [&](DigitizeRun& out, bool final) {
    if (landmarks) {
      out.landmarks = landmarks->result();
      addClosingWarnings(out, out.landmarks.counts, out.landmarks.warnings, stream.source());
    } else {
      out.sweep = final ? sweep->take() : sweep->result();
      addClosingWarnings(out, out.sweep.counts, out.sweep.warnings, stream.source());
    }
  };
  using Clock = std::chrono::steady_clock;
  Clock::time_point last_checkpoint = Clock::now();
  bool dirty = false;
  std::string stop_reason;
  flush_if_due = [&] {
    if (!dirty || std::chrono::duration<double>(Clock::now() - last_checkpoint).count() < in.checkpoint_interval_s)
      return;
    DigitizeRun so_far = run;
    complete(so_far, false);
    in.checkpoint(so_far);
    if (in.stop_check) stop_reason = in.stop_check(so_far);
    dirty = false;
    last_checkpoint = Clock::now();
  };
  PairedPose p;
  std::int64_t frames = 0;
  while (stream.next(p)) {
    if (landmarks)
      landmarks->add(p);
    else
      sweep->add(p);
    ++frames;
    if (in.on_pose) in.on_pose(p);
    if (in.on_frame) in.on_frame(frames);
    if (in.checkpoint) {
      dirty = true;
      flush_if_due();
      if (!stop_reason.empty()) break;
    }
  }
  flush_if_due = nullptr;
  complete(run, true);
  if (const auto* live = dynamic_cast<const io::IgtlSource*>(&stream.source())) {
    run.end_reason = live->endReason();
    run.live_failure = live->failure();
  }
  if (!stop_reason.empty()) run.end_reason = stop_reason;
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
    s << "  reference interpolated in time: skew mean " << fixed(c.skew_mean_s, 4) << " s, max "
      << fixed(c.skew_max_s, 4) << " s\n";
  if (run.mode == DigitizeMode::kLandmarks) {
    for (const Landmark& l : run.landmarks.landmarks)
      s << "  " << l.label << ": (" << fixed(l.position_mm.x(), 2) << ", " << fixed(l.position_mm.y(), 2) << ", "
        << fixed(l.position_mm.z(), 2) << ") mm  ±" << fixed(l.uncertainty_mm, 2) << " mm (tip offset "
        << fixed(l.systematic_uncertainty_mm, 2) << ")  spread " << fixed(l.spread_rms_mm, 2) << " rms, frames "
        << l.frame_first << "-" << l.frame_last << " (" << fixed(l.t_start_s, 2) << "-" << fixed(l.t_end_s, 2)
        << " s), pivot " << fixed(l.pivot_deg, 0) << " deg, confidence " << fixed(l.confidence, 2) << "\n";
    for (const RejectedDwell& r : run.landmarks.rejected)
      s << "  not a landmark: frames " << r.frame_first << "-" << r.frame_last << ": " << r.reason << "\n";
  } else {
    const SweepResult& w = run.sweep;
    s << "  kept " << w.points.size() << " points; dropped " << w.dropped_spacing << " (spacing), " << w.dropped_speed
      << " (speed), " << w.dropped_dwell << " (dwell); tip speed rms " << fixed(w.speed_rms_mm_s, 1)
      << " mm/s, pairing skew error about " << fixed(w.skew_error_mm, 3) << " mm\n";
  }
  for (const auto& w : run.warnings) s << "  warning: " << w << "\n";
  return s.str();
}

}  // namespace pivotal::pipeline
