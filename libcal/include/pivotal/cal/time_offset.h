#pragma once
// Estimating the time offset between the pointer's and the reference's pose
// streams from a pivot recording made while the reference moved.
//
// Sign convention (as `--reference-time-offset-s` and PLUS's
// LocalTimeOffsetSec): corrected time = source time + offset. The estimate δ
// is the offset to add to the reference's timestamps, the pointer's left as
// they are: the pointer pose at time t belongs with the reference pose the
// source stamped t − δ. A reference whose clock runs late (its poses stamped
// 40 ms after they were measured) gives δ = −0.040 s.
//
// Cost: for each δ every usable pointer pose T_i (tracker_from_tool, at t_i)
// is expressed in the reference's frame, M_i(δ) = F(t_i − δ)⁻¹ T_i, with F the
// reference's tracker_from_reference resampled at that time, and the one-step
// least-squares pivot fit M_i p = q (tip still in the reference's frame) is
// solved; the cost is its residual sum of squares. The reference is resampled
// with a Gaussian kernel (σ = 0.8 of its median frame period; the rotation a
// normalized weighted quaternion mean) rather than linearly: linear
// interpolation averages two noisy samples halfway between frames and none at
// a frame, so its noise, and the cost, ripple with the fraction of a frame in
// δ and pull the minimum towards half frames (2–10 times the kernel's error,
// BENCHMARK.md); the kernel's ripple is 0.4 %, and its σ is at least 40 ms.

#include <string>
#include <vector>

#include "pivotal/cal/pose.h"
#include "pivotal/cal/settings_check.h"

namespace pivotal::cal {

/// One pose of a stream with its source timestamp.
struct TimedPose {
  double timestamp_s = 0.0;
  Pose pose = Pose::Identity();  ///< tracker_from_tool or tracker_from_reference
  PoseStatus status = PoseStatus::kOk;
};

struct TimeOffsetOptions {
  double range_s = 0.5;     ///< search δ in [−range, +range] [s]
  double max_gap_s = 0.1;   ///< reference samples further apart than this do not bracket a time [s]
  double max_rms_mm = 5.0;  ///< best pivot RMS above this: the tip is not still in the reference's frame [mm]
  double block_s = 1.0;     ///< time blocks of the uncertainty's sandwich [s]
  int min_samples = 20;     ///< fewer pointer poses usable over the whole range: refused
  /// The reference must move: shifting it by the whole range must move the
  /// tip (in the reference's frame) by at least this many times the best RMS.
  double min_motion_ratio = 3.0;
  /// Another local minimum of the cost within this many residual variances
  /// (ΔSSR / σ̂², a χ²₁-like figure) of the best makes the estimate ambiguous.
  double ambiguity_chi2 = 25.0;
  /// ...or within this fraction of the cost's whole rise over the range (a
  /// long recording's noise alone can exceed a fixed χ²).
  double ambiguity_fraction = 0.1;
  /// The estimate's 1σ above this fraction of the range: the cost is too flat.
  double max_sd_fraction = 0.1;
  /// Resample the reference linearly (slerp for the rotation) between the two
  /// samples that bracket a time, as digitize pairs, instead of the kernel:
  /// only to measure what the kernel buys (BENCHMARK.md).
  bool linear_resampling = false;

  [[nodiscard]] SettingProblems check() const;
};

/// The cost at one δ of the coarse grid.
struct TimeOffsetCostPoint {
  double offset_s = 0.0;
  double rms_mm = 0.0;  ///< √(SSR / n) of the pivot fit
};

struct TimeOffsetResult {
  bool estimated = false;
  std::string refusal;                 ///< why no estimate (empty when estimated)
  double reference_time_offset_s = 0;  ///< δ, to add to the reference's timestamps [s]
  /// 1σ of δ: Gauss–Newton sandwich over (p, q, δ), its middle summed over
  /// time blocks of `block_s`, so correlated and anisotropic residuals count [s].
  double sd_s = 0.0;
  double rms_at_estimate_mm = 0.0;  ///< pivot RMS at δ
  double rms_at_zero_mm = 0.0;      ///< pivot RMS at δ = 0 (no correction)
  /// RMS tip displacement (reference frame) per second of offset: how much the
  /// offset matters, the reference's motion as the tip sees it [mm/s].
  double tip_speed_mm_s = 0.0;
  /// Second-best local minimum of the coarse grid (NaN when there is none),
  /// and its ΔSSR / σ̂² above the best.
  double second_minimum_s = 0.0;
  double second_minimum_chi2 = 0.0;
  double grid_step_s = 0.0;
  double range_s = 0.0;
  double reference_period_s = 0.0;         ///< median frame period of the reference
  int samples_used = 0;                    ///< pointer poses paired over the whole range
  int blocks = 0;                          ///< time blocks of the sandwich
  int evaluations = 0;                     ///< cost evaluations
  std::vector<TimeOffsetCostPoint> curve;  ///< the coarse grid
};

/// Estimates δ (see the file comment). Refuses, with the reason, when the data
/// cannot tell: too few paired poses, a reference that hardly moves, no pivot
/// at any offset, a cost flat or with two near-equal minima (periodic
/// motion), or the optimum at the edge of the range. Throws
/// std::invalid_argument on bad options.
TimeOffsetResult estimateTimeOffset(const std::vector<TimedPose>& tool, const std::vector<TimedPose>& reference,
                                    const TimeOffsetOptions& options = {});

}  // namespace pivotal::cal
