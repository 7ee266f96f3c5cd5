#pragma once
// Spin calibration: the shaft's direction in the sensor frame from poses of
// the pointer turned about its own shaft with the tip in the divot, and the
// tip frame (StylusTip → Stylus) that the direction and the tip offset give.
//
// Pivoting finds where the tip is (p), not which way the shaft points. A
// spin about the shaft is a rotation about one sensor-frame axis a: every
// pose maps it to the same tracker direction b, R_i a = b. The fit is the
// least-squares one, min Σ|R_i a − b|² over unit a and b, which is
// max bᵀ(Σ R_i) a: a and b are the top right and left singular vectors of
// M = Σ R_i (see docs/methods.md, "Spin calibration").

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "pivotal/cal/pivot.h"
#include "pivotal/cal/settings_check.h"

namespace pivotal::cal {

struct SpinOptions {
  /// Refusal: a spin range below this leaves the axis unobservable [deg].
  double min_observable_deg = 10.0;
  /// Gate: the spin range must reach this [deg] (turn it at least a sixth of a turn).
  double min_spin_deg = 60.0;
  /// Warning below this spin range [deg] (about half a turn gives the best axis).
  double warn_spin_deg = 150.0;
  /// Gate: RMS tilt of the shaft from its mean direction while spinning
  /// [deg]: a shaft that wobbles more is pivoting, not spinning.
  double max_tilt_rms_deg = 3.0;
  /// Refusal: an RMS tilt above this is pivoting, not a spin at all [deg].
  double refuse_tilt_rms_deg = 10.0;
  /// Gate, with a tip offset: RMS distance of the tip from its mean while
  /// spinning [mm] (the tip left the divot, or p is off across the shaft).
  double max_tip_rms_mm = 2.0;
  double orthonormal_tolerance = kOrthonormalTolerance;

  [[nodiscard]] SettingProblems check() const;
};

struct SpinResult {
  bool solved = false;
  std::string refusal;

  /// The shaft's direction in the sensor frame, unit: the tip frame's +Z,
  /// pointing from the sensor's end of the shaft toward the tip (aᵀp > 0
  /// when a tip offset was given).
  Eigen::Vector3d axis_sensor = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d axis_tracker = Eigen::Vector3d::UnitZ();  ///< b = R_i a, the same direction in the tracker frame
  /// Covariance of the axis [rad²], sensor frame, rank 2 (in the plane ⊥ a).
  Eigen::Matrix3d axis_covariance_rad2 = Eigen::Matrix3d::Zero();
  double axis_sd_deg = 0.0;  ///< 1σ of the direction along its least certain tangent [deg]
  /// Per-axis σ of the orientation noise about axes ⊥ the shaft, from the residuals [deg].
  double orientation_noise_deg = 0.0;

  double spin_range_deg = 0.0;  ///< max − min of the (unwrapped, time-ordered) spin angle
  double spin_resultant = 1.0;  ///< |mean of e^{iθ}| over the spin angles (1: no spin)
  double tilt_rms_deg = 0.0;    ///< RMS angle between R_i a and b
  double tilt_max_deg = 0.0;
  /// With a tip offset: the tips x_i + R_i p while spinning.
  bool has_tip = false;
  Eigen::Vector3d tip_mean_mm = Eigen::Vector3d::Zero();
  double tip_rms_mm = 0.0;  ///< RMS distance of the tips from their mean
  /// Angle between the shaft and the tip offset p (0: the sensor sits on the shaft's line) [deg].
  double axis_to_tip_offset_deg = 0.0;

  std::vector<double> tilt_deg;    ///< per sample in the input (NaN: not used)
  std::vector<double> spin_deg;    ///< per sample, unwrapped spin angle (NaN: not used)
  std::vector<PoseStatus> status;  ///< after the rotation check
  std::size_t samples_total = 0;
  std::size_t samples_used = 0;
  std::size_t samples_invalid = 0;
  std::size_t samples_repeated = 0;

  std::vector<std::string> warnings;
  std::vector<std::string> gate_failures;
  [[nodiscard]] bool passed() const { return solved && gate_failures.empty(); }
};

/// Fits the shaft axis to the samples (time order). `tip_offset_mm`, when
/// given (non-zero), orients the axis (aᵀp > 0) and adds the tip check.
/// Expected failures (too few poses, too little spin, pivoting instead of
/// spinning) come back as solved == false with the reason.
SpinResult calibrateSpin(const std::vector<PivotSample>& samples, const Eigen::Vector3d& tip_offset_mm,
                         const SpinOptions& options = {});

/// The tip frame's rotation (columns X, Y, Z in the sensor frame) for a
/// shaft direction `axis` (+Z, toward the tip): X is the sensor's x axis
/// made perpendicular to Z, or its y axis when x lies within 20° of the
/// shaft; Y = Z × X. The rule PLUS and SlicerIGT follow.
Eigen::Matrix3d tipFrameRotation(const Eigen::Vector3d& axis);

/// Where in a recording the pointer spins about its shaft: the samples
/// [first, last] (indices into the input), found as the longest run of
/// time windows whose poses turn about one sensor axis.
struct SpinSegment {
  bool found = false;
  std::size_t first = 0;
  std::size_t last = 0;
  std::size_t windows = 0;  ///< windows in the run
  std::string reason;       ///< why none was found
};

/// Windows of `window_s` seconds (at least 8 samples), half overlapping; a
/// window spins when its fit tilts at most `options.max_tilt_rms_deg` RMS,
/// it turns at least `options.min_observable_deg`, and (with a tip offset)
/// its axis lies within 45° of the tip offset's line. Consecutive spinning
/// windows about one axis (within twice the tilt gate) form a run; the
/// longest run, grown pose by pose at both ends while the poses turn about
/// its axis (within 3× its RMS tilt), is the segment.
SpinSegment findSpinSegment(const std::vector<PivotSample>& samples, const Eigen::Vector3d& tip_offset_mm,
                            const SpinOptions& options = {}, double window_s = 2.0);

}  // namespace pivotal::cal
