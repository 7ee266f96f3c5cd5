#pragma once
// Synthetic pivot recordings with known ground truth, for the tests, the
// benchmarks and `pivotal simulate pivot`.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "pivotal/cal/pivot.h"
#include "pivotal/cal/time_offset.h"

namespace pivotal::cal {

/// How the simulated pointer moves about the divot.
enum class PivotMotion {
  kCone,     ///< tilts in all directions up to the cone angle (full rank)
  kOneAxis,  ///< tilts about one fixed axis only (tip offset unobservable along it)
  kStill,    ///< does not rotate at all
  kSpin,     ///< turns about its own shaft only (spin calibration), leaning `spin_lean_deg`
};

struct PivotSimOptions {
  int samples = 200;
  double rate_hz = 40.0;                                  ///< frame rate [Hz]
  double start_time_s = 100.0;                            ///< first timestamp [s]
  Eigen::Vector3d tip_offset_mm{-12.5, 3.0, -158.0};      ///< true p, sensor frame
  Eigen::Vector3d pivot_point_mm{140.0, -60.0, -1040.0};  ///< true q, tracker frame
  PivotMotion motion = PivotMotion::kCone;
  double cone_deg = 45.0;  ///< largest tilt from the upright pose [deg]
  double spin_deg = 20.0;  ///< turning about the shaft while pivoting, ± [deg]
  /// Spin segments (motion kSpin, or the `spin_samples` after the pivoting):
  /// the spin angle sweeps this full range there and back [deg].
  double spin_range_deg = 180.0;
  int spin_samples = 0;          ///< after the pivoting, this many frames of spinning (pivot, then spin)
  double spin_lean_deg = 5.0;    ///< the shaft's fixed lean from upright while spinning [deg]
  double spin_wobble_deg = 0.0;  ///< the shaft circles this far about its lean while spinning [deg]
  /// The true shaft direction in the sensor frame, from the sensor's end
  /// toward the tip (the tip frame's +Z); zero: along p (the sensor on the
  /// shaft's line). Spinning turns about it.
  Eigen::Vector3d shaft_direction{0.0, 0.0, 0.0};
  double position_noise_mm = 0.1;       ///< per-axis σ of position noise [mm]
  double orientation_noise_deg = 0.05;  ///< per-axis σ of orientation noise [deg]
  double outlier_fraction = 0.0;        ///< poses with the tip out of the divot
  double outlier_min_mm = 5.0;          ///< outlier displacement range [mm]
  double outlier_max_mm = 50.0;
  double invalid_fraction = 0.0;  ///< frames the tracker reports as invalid
  double slip_mm = 0.0;           ///< the divot point jumps by this much...
  double slip_at = 0.5;           ///< ...at this fraction of the recording
  std::uint64_t seed = 1;

  [[nodiscard]] SettingProblems check() const;  ///< every setting out of range (empty when usable)
};

struct PivotSimulation {
  std::vector<PivotSample> samples;  ///< what the tracker reports (noisy)
  std::vector<char> is_outlier;      ///< per sample
  Eigen::Vector3d tip_offset_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d pivot_point_mm = Eigen::Vector3d::Zero();   ///< before any slip
  Eigen::Vector3d shaft_direction = Eigen::Vector3d::Zero();  ///< true shaft direction (unit, toward the tip)
  std::size_t spin_first = 0;  ///< index of the first spinning frame (samples.size() when none)
};

/// Deterministic for a given seed. Throws std::invalid_argument on bad options.
PivotSimulation simulatePivot(const PivotSimOptions& options);

/// A pivot recording made against a moving reference: two tools, the pointer
/// pivoting in a divot fixed to the reference while the reference sways and
/// turns, each stream with tracker noise, and the reference's timestamps off
/// by a known offset.
struct ReferencedPivotSimOptions {
  double duration_s = 30.0;
  double rate_hz = 30.0;  ///< both tools, one frame each per period [Hz]
  double start_time_s = 100.0;
  Eigen::Vector3d tip_offset_mm{-12.5, 3.0, -158.0};             ///< true p, pointer's sensor frame
  Eigen::Vector3d divot_mm{80.0, 40.0, 120.0};                   ///< the divot, reference frame
  Eigen::Vector3d reference_position_mm{100.0, -50.0, -1000.0};  ///< the reference's mean position, tracker frame
  double cone_deg = 35.0;                                        ///< the pointer's tilt about the divot, up to [deg]
  double circle_s = 8.0;                                         ///< one circle of the divot takes this long [s]
  double sway_deg = 8.0;  ///< the reference's rotation about each axis, amplitude [deg]
  double sway_mm = 15.0;  ///< ... and its translation along each axis [mm]
  /// 0: the reference sways as a sum of incommensurate sines (periods 2.3–9.7 s);
  /// > 0: one sine of this period on every axis (periodic motion).
  double sway_period_s = 0.0;
  /// The divot is fixed to the reference (true), or to the tracker (false: the
  /// two tools share no motion).
  bool divot_on_reference = true;
  /// The truth δ: the reference pose the source stamps t was measured at t + δ,
  /// so adding δ to the reference's timestamps corrects them [s].
  double reference_time_offset_s = 0.0;
  double position_noise_mm = 0.1;       ///< per-axis σ, both tools [mm]
  double orientation_noise_deg = 0.05;  ///< per-axis σ, both tools [deg]
  double invalid_fraction = 0.0;        ///< frames of each tool reported invalid
  std::uint64_t seed = 1;

  [[nodiscard]] SettingProblems check() const;
};

struct ReferencedPivotSimulation {
  std::vector<TimedPose> tool;       ///< tracker_from_tool, stamped by the source
  std::vector<TimedPose> reference;  ///< tracker_from_reference, same stamps
};

/// Deterministic for a given seed. Throws std::invalid_argument on bad options.
ReferencedPivotSimulation simulateReferencedPivot(const ReferencedPivotSimOptions& options);

}  // namespace pivotal::cal
