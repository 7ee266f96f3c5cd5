#pragma once
// Live pivot calibration: collects samples from a live source while the user
// pivots, shows progress, stops by itself once the targets are met, and
// produces the same CalibrationRun (tool.json, report) as offline calibration.

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "pivotal/calibrate/calibration.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::pipeline {

/// Settings of a live calibration; every target must hold before it stops by
/// itself (the time limit and Ctrl-C stop it regardless).
struct LiveCalibrationSettings {
  int target_samples = 40;            ///< accepted samples (the seed asks for >= 20)
  double target_coverage_deg = 60.0;  ///< smallest coverage_deg entry (±45° each way reads about 90°)
  double target_rms_mm = 1.0;         ///< [mm] RMS residual of the current fit
  double time_limit_s = 120.0;        ///< [s] stop collecting after this long; 0: no limit
  double min_pose_change_deg = 3.0;   ///< [deg] accept a pose rotated this much from the last accepted one...
  double min_pose_change_mm = 5.0;    ///< [mm] ...or moved this much
  int progress_every = 10;            ///< refit and report every this many accepted samples
  std::string record_path;            ///< every received frame goes here (.igs.mha); empty: no recording

  [[nodiscard]] cal::SettingProblems check() const;  ///< every setting out of range (empty when usable)
  /// Called after every received frame with the count so far (the CLI's
  /// test hook raises a signal from here).
  std::function<void(std::int64_t)> on_frame;
  /// Called with every pose of the tool (usable or not) and its pose name
  /// (e.g. StylusToTracker): a live publisher sends the pointer from here.
  std::function<void(const std::string&, const io::TrackedPose&)> on_pose;
  /// Called with every solved fit the progress lines report, and the final
  /// one when it is solved: a live publisher sends the tip offset from here.
  std::function<void(const std::string&, const cal::PivotResult&)> on_fit;
};

/// Accepts a pose only when it differs enough from the last accepted one, so
/// that a pointer held still does not fill the fit with one pose.
class PivotCollector {
 public:
  explicit PivotCollector(double min_change_deg, double min_change_mm);
  /// True when `sample` (status OK) was accepted.
  bool offer(const cal::PivotSample& sample);
  [[nodiscard]] const std::vector<cal::PivotSample>& samples() const { return samples_; }

 private:
  double min_change_rad_;
  double min_change_mm_;
  std::vector<cal::PivotSample> samples_;
};

/// True when `result` meets every target of `settings` with `samples` accepted.
bool targetsMet(const cal::PivotResult& result, std::size_t samples, const LiveCalibrationSettings& settings);

/// Which way to tilt next: the direction of the tip offset that has seen the
/// least rotation (coverage_deg's smallest entry) grows only by rotations
/// about axes across it, so the advice is the tilt about the axis across both
/// it and the shaft (turning about the shaft adds nothing to the long
/// component of p). The pointer's top then moves along `top_direction`.
struct TiltAdvice {
  bool solved = false;  ///< a fit exists to advise from
  bool needed = false;  ///< its least coverage is below the target
  double least_coverage_deg = 0.0;
  Eigen::Vector3d least_covered_sensor = Eigen::Vector3d::Zero();  ///< unit, sensor frame
  Eigen::Vector3d tilt_axis_sensor = Eigen::Vector3d::Zero();      ///< unit, sensor frame
  /// Unit, in the frame of `rotation` (the tracker's or the reference's):
  /// move the top this way and back (the sign does not matter).
  Eigen::Vector3d top_direction = Eigen::Vector3d::Zero();
  std::string text;  ///< for a person; empty when not needed
};

/// The advice for `fit` with the pointer now at `rotation` (frame_from_sensor;
/// `frame` names that frame in the text).
TiltAdvice tiltAdvice(const cal::PivotResult& fit, const Eigen::Matrix3d& rotation, const std::string& frame,
                      const LiveCalibrationSettings& settings);

/// One progress line: samples, coverage per direction against the ±45°
/// advice, the current RMS, and what is still missing.
std::string progressLine(const cal::PivotResult& result, std::size_t samples, std::int64_t frames,
                         const LiveCalibrationSettings& settings, const cal::PivotOptions& options);

struct LiveCalibrationOutcome {
  CalibrationRun run;
  std::string stop_reason;  ///< "targets met", "time limit", "stopped", "idle timeout", ...
  bool targets_met = false;
  std::int64_t frames_received = 0;  ///< frames of the primary tool (all recorded)
  std::int64_t frames_unusable = 0;  ///< frames whose pose was not OK (stale, invalid, ...)
  /// The server failed before the targets were met (io::IgtlSource::failure):
  /// the outputs hold what was collected, the run is not a success.
  std::string live_failure;
};

/// Runs a live calibration on `input.source` (an igtl:// address with its
/// live settings); progress lines go to `progress`. Throws io::InputError on
/// an unusable source.
LiveCalibrationOutcome runLiveCalibration(const CalibrationInput& input, const cal::PivotOptions& options,
                                          const LiveCalibrationSettings& settings, std::ostream& progress);

}  // namespace pivotal::pipeline
