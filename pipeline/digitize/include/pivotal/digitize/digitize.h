#pragma once
// The digitizing stage (seed step 7): every usable pose becomes a tip point
// g = x + R p (Eq. 1), in the tracker frame or the reference's; landmarks are
// dwells of the tip, sweeps are filtered point streams.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "pivotal/calibrate/tip_stream.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/tool_file.h"

namespace pivotal::pipeline {

/// How landmarks are told apart from the rest of a recording.
enum class LandmarkTrigger { kDwell, kTriggerColumn, kTimeRanges, kFrameRanges };

struct LandmarkSettings {
  LandmarkTrigger trigger = LandmarkTrigger::kDwell;
  double dwell_tolerance_mm = 1.5;  ///< the tip stays within this of the dwell's running mean [mm]
  double min_dwell_s = 1.0;         ///< shortest dwell [s]
  int min_frames = 5;               ///< fewest usable frames in a landmark
  /// The pointer must pivot during a dwell, by at least this rotation away
  /// from the dwell's first pose [deg], as PLUS's landmark detection asks: a
  /// pointer lying still is not a landmark. 0 disables the rule.
  double min_pivot_deg = 10.0;
  double max_gap_s = 0.5;  ///< a longer run of unusable frames ends a dwell [s]
  /// One landmark per divot visit: consecutive dwells whose centres lie
  /// within this of the visit's centre, with the tip never further than this
  /// from it in between (it slid or wandered in its divot, it did not lift
  /// off or move on), are one landmark [mm]. Keep it below half the smallest
  /// spacing of the landmarks; 0 never merges (docs/digitize.md).
  double merge_distance_mm = 3.0;
  /// A dwell whose tip drifts faster than this (the mean of its last third
  /// moving away from the mean of its first third) is motion, a slow pass
  /// over the surface, not a landmark [mm/s]. Only with merging on.
  double max_drift_mm_s = 3.0;
  /// Two landmarks closer than this are reported as probably the same divot
  /// touched twice [mm]; 0: no check.
  double duplicate_distance_mm = 3.0;
  /// Robust mean: points farther than this many times the median distance
  /// from the coordinate-wise median are left out of the mean.
  double outlier_factor = 3.0;
  std::vector<std::pair<double, double>> ranges;  ///< [t0, t1] in s, or [a, b] frame indices (inclusive)
  std::vector<std::string> labels;                ///< in touch order
  /// The labels' model positions (model space, one per label; empty: labels
  /// in touch order only). With them a landmark touched again is recognised:
  /// from three landmarks on, each new one is mapped onto the model by the
  /// rigid fit of those before it, and when it lands near a label already
  /// captured (within retouch_distance_mm and half as far as the next label's
  /// position) it is that label touched again: the later touch replaces the
  /// earlier one, which is reported as a rejected dwell.
  std::vector<Eigen::Vector3d> model_positions;
  double retouch_distance_mm = 10.0;
  [[nodiscard]] cal::SettingProblems check() const;  ///< every setting out of range (empty when usable)
};

struct Landmark {
  std::string label;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  double spread_rms_mm = 0.0;  ///< RMS distance of the dwell's points from position_mm
  double spread_max_mm = 0.0;
  /// 1σ as the RMS 3D error, sqrt(trace(covariance)) [mm].
  double uncertainty_mm = 0.0;
  Eigen::Matrix3d covariance_mm2 = Eigen::Matrix3d::Zero();             ///< systematic + random
  Eigen::Matrix3d systematic_covariance_mm2 = Eigen::Matrix3d::Zero();  ///< from the tip offset alone
  double systematic_uncertainty_mm = 0.0;                               ///< sqrt(trace(systematic))
  double random_uncertainty_mm = 0.0;                                   ///< sqrt(trace(random)): spread / √n_eff
  double effective_samples = 0.0;  ///< n corrected for the autocorrelation of the spread
  double confidence = 0.0;         ///< heuristic rank in [0, 1], see docs/methods.md, "Digitized landmarks"
  double pivot_deg = 0.0;          ///< rotation range during the dwell
  std::int64_t frame_first = 0, frame_last = 0, frame_count = 0, frames_rejected = 0;
  double t_start_s = 0.0, t_end_s = 0.0;
};

/// A dwell that was not taken as a landmark, and why (reported, not written).
struct RejectedDwell {
  std::int64_t frame_first = 0, frame_last = 0;
  double t_start_s = 0.0, t_end_s = 0.0;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  double pivot_deg = 0.0;
  std::string reason;
};

/// What every digitizing run counts.
struct StreamCounts {
  std::int64_t frames = 0;
  std::int64_t invalid = 0;                    ///< the pointer's (or the reference's) pose unusable
  std::int64_t unpaired = 0;                   ///< no reference pose near enough in time
  double skew_max_s = 0.0, skew_mean_s = 0.0;  ///< pairing skew seen over the paired frames
};

/// Two landmarks closer than LandmarkSettings::duplicate_distance_mm.
struct LandmarkDuplicate {
  std::size_t first = 0, second = 0;  ///< indices into LandmarkResult::landmarks
  double distance_mm = 0.0;
};

struct LandmarkResult {
  std::vector<Landmark> landmarks;
  std::vector<RejectedDwell> rejected;
  std::vector<LandmarkDuplicate> duplicates;
  StreamCounts counts;
  bool label_mismatch = false;  ///< found a different number of landmarks than labels
  std::vector<std::string> warnings;
};

/// Landmark mode one pose at a time, so that a live capture can look at the
/// landmarks found so far. Keeps the usable poses in memory (about 100 bytes
/// a frame), which a landmark session of minutes fits.
class LandmarkDigitizer {
 public:
  /// Throws std::invalid_argument on bad settings.
  LandmarkDigitizer(const io::ToolCalibration& tool, const LandmarkSettings& s);
  ~LandmarkDigitizer();
  LandmarkDigitizer(const LandmarkDigitizer&) = delete;
  LandmarkDigitizer& operator=(const LandmarkDigitizer&) = delete;
  void add(const PairedPose& p);
  /// The landmarks in the poses so far. Throws std::invalid_argument in
  /// trigger mode when the source records no trigger.
  [[nodiscard]] LandmarkResult result() const;

 private:
  struct State;
  std::unique_ptr<State> d_;
};

/// Reads the whole stream and finds the landmarks (a loop over LandmarkDigitizer).
LandmarkResult digitizeLandmarks(TipStream& stream, const io::ToolCalibration& tool, const LandmarkSettings& s);

struct SweepSettings {
  double min_spacing_mm = 0.5;    ///< a point closer than this to the last kept point is dropped [mm]
  double max_speed_mm_s = 300.0;  ///< faster tip motion (blur, lag) is dropped [mm/s]; 0: no limit
  double dwell_radius_mm = 1.0;   ///< dwell suppression: the tip staying within this radius ... [mm]
  double dwell_time_s = 0.5;      ///< ... for longer than this keeps no more points until it leaves [s]; 0: off
  [[nodiscard]] cal::SettingProblems check() const;  ///< every setting out of range (empty when usable)
};

struct SweepResult {
  std::vector<io::CloudPoint> points;
  StreamCounts counts;
  std::int64_t dropped_spacing = 0, dropped_speed = 0, dropped_dwell = 0;
  double speed_rms_mm_s = 0.0;  ///< tip speed over the usable frames
  double skew_error_mm = 0.0;   ///< speed_rms × skew_mean: what the pairing skew may cost
  std::vector<std::string> warnings;
};

/// Sweep mode one pose at a time; memory grows with the kept points only.
class SweepDigitizer {
 public:
  /// Throws std::invalid_argument on bad settings.
  SweepDigitizer(const io::ToolCalibration& tool, const SweepSettings& s);
  void add(const PairedPose& p) { add(&p, 1); }
  /// `n` consecutive poses, as n calls of add(p) but cheaper per pose (see
  /// digitizeSweep).
  void add(const PairedPose* poses, std::size_t n);
  /// The cloud and statistics so far (a copy).
  [[nodiscard]] SweepResult result() const;
  /// Moves the cloud out; the digitizer is spent afterwards.
  [[nodiscard]] SweepResult take();

 private:
  /// What the filters carry from frame to frame.
  struct State {
    StreamCounts counts;
    std::int64_t dropped_spacing = 0, dropped_speed = 0, dropped_dwell = 0;
    Eigen::Vector3d prev = Eigen::Vector3d::Zero();    ///< tip at the last usable frame
    Eigen::Vector3d kept = Eigen::Vector3d::Zero();    ///< the last kept point
    Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  ///< where the current dwell started
    double t_prev = 0.0, t_anchor = 0.0, skew_sum = 0.0, speed2_sum = 0.0;
    bool has_prev = false, has_kept = false;
    std::int64_t ok = 0, speeds = 0;
  };
  void finish(SweepResult& r) const;

  SweepSettings s_;
  Eigen::Vector3d tip_mm_;
  double spacing2_ = 0.0, radius2_ = 0.0, max_speed2_ = 0.0;
  State st_;
  std::vector<io::CloudPoint> points_;
};

/// Streams the poses into a cloud (a loop over SweepDigitizer).
SweepResult digitizeSweep(TipStream& stream, const io::ToolCalibration& tool, const SweepSettings& s);

}  // namespace pivotal::pipeline
