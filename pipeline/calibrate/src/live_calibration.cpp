#include "pivotal/calibrate/live_calibration.h"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ostream>
#include <stdexcept>

#include "pivotal/cal/numbers.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/igtl_source.h"
#include "pivotal/io/plus_writer.h"
#include "pivotal/io/record.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::pipeline {

namespace {

using Clock = std::chrono::steady_clock;

// Passes frames through and writes every one of them to a PLUS sequence
// metafile, flushed at least once a second while frames come in (a crash
// keeps all but the last second), as `pivotal record` does: into
// `<target>.partial`, renamed to the target once closed; a `.partial` an
// earlier capture left is never replaced.
class RecordingTee : public io::FrameSource {
 public:
  RecordingTee(std::unique_ptr<io::FrameSource> inner, const std::string& path) : inner_(std::move(inner)) {
    if (path.empty()) return;
    io::checkNoPartialRecording(path);
    path_ = path;
    target_ = io::outputTarget(path);
    writer_ = std::make_unique<io::PlusSequenceWriter>(target_ + ".partial", inner_->tools());
  }
  const std::vector<std::string>& tools() const override { return inner_->tools(); }
  bool next(io::Frame& frame) override {
    try {
      if (!inner_->next(frame)) return false;
    } catch (const io::InputError&) {
      // A live source fails this way only before its first frame: the
      // recording holds nothing, and its .partial must not block the next run.
      if (writer_ && writer_->framesWritten() == 0) {
        writer_.reset();
        std::remove((target_ + ".partial").c_str());
      }
      throw;
    }
    if (writer_) {
      writer_->write(frame);
      if (Clock::now() - last_flush_ >= std::chrono::seconds(1)) {
        writer_->flush();
        last_flush_ = Clock::now();
      }
    }
    return true;
  }
  std::vector<std::string> warnings() const override { return inner_->warnings(); }
  std::string describe() const override { return inner_->describe(); }
  void close() {
    if (!writer_) return;
    writer_->close();
    writer_.reset();
    const std::string partial = target_ + ".partial";
    if (std::rename(partial.c_str(), target_.c_str()) != 0)
      io::throwInputError(path_, 0, "cannot rename " + partial + " to it: " + std::strerror(errno));
  }
  const io::FrameSource& inner() const { return *inner_; }

 private:
  std::unique_ptr<io::FrameSource> inner_;
  std::string path_, target_;  ///< the --record path as given, and where it is written
  std::unique_ptr<io::PlusSequenceWriter> writer_;
  Clock::time_point last_flush_ = Clock::now();
};

}  // namespace

cal::SettingProblems LiveCalibrationSettings::check() const {
  cal::SettingProblems p;
  if (target_samples < 3) p.push_back({"target_samples", "must be at least 3"});
  if (!(target_coverage_deg >= 0.0)) p.push_back({"target_coverage_deg", "must be >= 0"});
  if (!(target_rms_mm > 0.0)) p.push_back({"target_rms_mm", "must be > 0"});
  if (!(time_limit_s >= 0.0)) p.push_back({"time_limit_s", "must be >= 0"});
  if (!(min_pose_change_deg >= 0.0)) p.push_back({"min_pose_change_deg", "must be >= 0"});
  if (!(min_pose_change_mm >= 0.0)) p.push_back({"min_pose_change_mm", "must be >= 0"});
  if (progress_every < 1) p.push_back({"progress_every", "must be at least 1", "progress interval"});
  return p;
}

PivotCollector::PivotCollector(double min_change_deg, double min_change_mm)
    : min_change_rad_(min_change_deg * kPi / 180.0), min_change_mm_(min_change_mm) {}

bool PivotCollector::offer(const cal::PivotSample& sample) {
  if (sample.status != PoseStatus::kOk) return false;
  if (!samples_.empty()) {
    const cal::PivotSample& last = samples_.back();
    const bool turned = rotationAngle(last.rotation, sample.rotation) >= min_change_rad_;
    const bool moved = (last.position - sample.position).norm() >= min_change_mm_;
    if (!turned && !moved) return false;
  }
  samples_.push_back(sample);
  return true;
}

bool targetsMet(const cal::PivotResult& result, std::size_t samples, const LiveCalibrationSettings& settings) {
  return result.solved && samples >= static_cast<std::size_t>(settings.target_samples) &&
         result.coverage_deg.minCoeff() >= settings.target_coverage_deg &&
         result.rms_error_mm <= settings.target_rms_mm;
}

std::string progressLine(const cal::PivotResult& result, std::size_t samples, std::int64_t frames,
                         const LiveCalibrationSettings& settings, const cal::PivotOptions& options) {
  std::string line = "pivotal calibrate: " + std::to_string(samples) + "/" + std::to_string(settings.target_samples) +
                     " samples (" + std::to_string(frames) + " frames)";
  if (!result.solved) return line + " | no fit yet: " + result.refusal;
  line += " | coverage";
  for (int k = 0; k < 3; ++k) line += " " + fixed(result.coverage_deg(k), 0);
  line += " deg (advice " + fixed(options.advised_span_deg, 0) + " = ±" + fixed(options.advised_span_deg / 2, 0) +
          " each way; target " + fixed(settings.target_coverage_deg, 0) + ")";
  line += " | RMS " + fixed(result.rms_error_mm, 3) + " mm (target " + fixed(settings.target_rms_mm, 2) + ")";
  if (result.coverage_deg.minCoeff() < settings.target_coverage_deg) line += " | pivot it further";
  return line;
}

TiltAdvice tiltAdvice(const cal::PivotResult& fit, const Eigen::Matrix3d& rotation, const std::string& frame,
                      const LiveCalibrationSettings& settings) {
  TiltAdvice a;
  if (!fit.solved) return a;
  a.solved = true;
  Eigen::Index k = 0;
  a.least_coverage_deg = fit.coverage_deg.minCoeff(&k);
  a.needed = a.least_coverage_deg < settings.target_coverage_deg;
  a.least_covered_sensor = fit.coverage_directions.col(k).normalized();
  const double length = fit.tip_offset_mm.norm();
  const Eigen::Vector3d shaft = length > 0.0 ? Eigen::Vector3d(fit.tip_offset_mm / length) : Eigen::Vector3d::UnitZ();
  Eigen::Vector3d axis = shaft.cross(a.least_covered_sensor);
  if (axis.norm() < 0.2) {
    // The least covered direction is the shaft: the pointer was hardly
    // tilted; tilt about the next least covered direction across the shaft.
    const Eigen::Index next = k == 0 ? 1 : 0;
    axis = shaft.cross(fit.coverage_directions.col(next));
    if (axis.norm() < 1e-6) axis = shaft.unitOrthogonal();
  }
  a.tilt_axis_sensor = axis.normalized();
  a.top_direction = (rotation * a.tilt_axis_sensor.cross(shaft)).normalized();
  if (a.needed)
    a.text = "tilt next: move the pointer's top along ±(" + fixed(a.top_direction, 2, ", ") + ") in the " + frame +
             " frame and back, keeping the tip in the divot (least coverage " + fixed(a.least_coverage_deg, 0) +
             " deg of " + fixed(settings.target_coverage_deg, 0) + ")";
  return a;
}

LiveCalibrationOutcome runLiveCalibration(const CalibrationInput& input, const cal::PivotOptions& options,
                                          const LiveCalibrationSettings& settings, std::ostream& progress) {
  cal::requireValid(settings.check(), "live calibration settings");
  LiveCalibrationOutcome out;
  CalibrationRun& run = out.run;
  io::SourceSpec spec = input.source;
  spec.live_tools = {input.tool};
  if (!input.reference.empty()) spec.live_tools.push_back(input.reference);
  if (settings.time_limit_s > 0 && (spec.duration_s <= 0 || spec.duration_s > settings.time_limit_s))
    spec.duration_s = settings.time_limit_s;
  auto source = io::openSource(spec, &run.format_note);
  run.source_description = source->describe();
  auto tee_owner = std::make_unique<RecordingTee>(std::move(source), settings.record_path);
  RecordingTee* tee = tee_owner.get();
  io::ToolStream stream(std::move(tee_owner), input.tool, input.reference);
  run.tool_pose_name = stream.toolPoseName();
  run.frame = stream.frameName();
  run.tool_name = io::toolPart(run.tool_pose_name);
  run.tip_radius_mm = input.tip_radius_mm;

  PivotCollector collector(settings.min_pose_change_deg, settings.min_pose_change_mm);
  io::TrackedPose pose;
  while (stream.next(pose)) {
    ++out.frames_received;
    if (settings.on_frame) settings.on_frame(out.frames_received);
    if (settings.on_pose) settings.on_pose(run.tool_pose_name, pose);
    const cal::PivotSample s = pivotSample(pose);
    if (s.status != PoseStatus::kOk) ++out.frames_unusable;
    if (!collector.offer(s)) continue;
    const std::size_t n = collector.samples().size();
    if (n % static_cast<std::size_t>(settings.progress_every) != 0) continue;
    const cal::PivotResult fit = cal::calibratePivot(collector.samples(), options);
    const TiltAdvice tilt = tiltAdvice(fit, s.rotation, run.frame, settings);
    progress << progressLine(fit, n, out.frames_received, settings, options)
             << (tilt.text.empty() ? "" : " | " + tilt.text) << "\n"
             << std::flush;
    if (settings.on_fit && fit.solved) settings.on_fit(run.tool_pose_name, fit);
    if (targetsMet(fit, n, settings)) {
      out.targets_met = true;
      out.stop_reason = "targets met";
      break;
    }
  }
  if (out.stop_reason.empty()) {
    const auto* live = dynamic_cast<const io::IgtlSource*>(&tee->inner());
    out.stop_reason = live != nullptr && !live->endReason().empty() ? live->endReason() : "source ended";
    if (live != nullptr) out.live_failure = live->failure();
    if (out.stop_reason == "duration") out.stop_reason = "time limit";
  }
  tee->close();
  run.samples = collector.samples();
  run.source_warnings = stream.source().warnings();
  run.source_warnings.push_back("live: " + std::to_string(out.frames_received) + " frames received, " +
                                std::to_string(run.samples.size()) + " accepted as samples, " +
                                std::to_string(out.frames_unusable) +
                                " without a usable pose; stopped: " + out.stop_reason);
  run.result = cal::calibratePivot(run.samples, options);
  if (settings.on_fit && run.result.solved) settings.on_fit(run.tool_pose_name, run.result);
  if (!out.targets_met) out.targets_met = targetsMet(run.result, run.samples.size(), settings);
  return out;
}

}  // namespace pivotal::pipeline
