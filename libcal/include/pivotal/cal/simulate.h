#pragma once
// Synthetic pivot recordings with known ground truth, for the tests, the
// benchmarks and `pivotal simulate pivot`.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "pivotal/cal/pivot.h"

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

}  // namespace pivotal::cal
