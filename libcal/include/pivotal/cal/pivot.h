#pragma once
// Pivot calibration: the tip offset p (sensor frame) and pivot point q
// (tracker frame) from poses of a pointer pivoting in a divot, with the
// quality report of the seed's step 6.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/cal/names.h"
#include "pivotal/cal/pose.h"
#include "pivotal/cal/settings_check.h"

namespace pivotal::cal {

/// One pose of the pointer's sensor: tracker_from_sensor = [R | x].
struct PivotSample {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< R_i
  Eigen::Vector3d position = Eigen::Vector3d::Zero();      ///< x_i [mm]
  double timestamp_s = 0.0;
  std::int64_t index = 0;               ///< frame index in the recording
  PoseStatus status = PoseStatus::kOk;  ///< as the source reported it
};

enum class PivotMethod {
  kRobust,        ///< LMedS/MSAC over minimal 3-pose sets, then least squares on the inliers
  kLeastSquares,  ///< one-step algebraic least squares (Eq. 3–7)
  kTwoStep,       ///< eliminate q through pose differences, then q from p
  kSphere,        ///< fit a sphere to the sensor positions, then p from q
};
/// The methods' names, as `--method` and the config's `method` spell them.
inline constexpr EnumName<PivotMethod> kPivotMethodNames[] = {{PivotMethod::kRobust, "robust"},
                                                              {PivotMethod::kLeastSquares, "lsq"},
                                                              {PivotMethod::kTwoStep, "two-step"},
                                                              {PivotMethod::kSphere, "sphere"}};
const char* toString(PivotMethod method);
std::optional<PivotMethod> parsePivotMethod(const std::string& name);

/// Settings of the calibration stage; the JSON config section `calibration`
/// maps field for field onto these.
struct PivotOptions {
  PivotMethod method = PivotMethod::kRobust;
  /// Inlier threshold on the residual distance |x + R p − q| [mm]; 0 derives it
  /// from a robust scale estimate of the residuals.
  double threshold_mm = 0.0;
  /// With a derived threshold: inliers lie within this many robust sigmas
  /// (per-axis σ from the median distance). 5.0 is past the 99.99 % point of
  /// an isotropic 3D Gaussian's distance; the margin covers orientation noise,
  /// which makes real residuals anisotropic (4.0 rejected 3.7 % of a clean
  /// real recording).
  double threshold_sigmas = 5.0;
  /// Smallest derived threshold [mm], so that a near-perfect simulation does
  /// not reject its own rounding noise.
  double min_threshold_mm = 0.05;
  int hypotheses = 200;                                  ///< minimal-set hypotheses tried by the robust method
  std::uint64_t seed = 1;                                ///< RNG seed of the robust method
  double orthonormal_tolerance = kOrthonormalTolerance;  ///< max|RᵀR − I| re-orthonormalized

  // Quality gates (a failed gate exits 1 and still writes the report).
  double max_rms_mm = 5.0;          ///< like PLUS's default maximum error
  double min_coverage_deg = 15.0;   ///< smallest coverage_deg entry allowed
  int recommended_samples = 20;     ///< fewer gives a warning (seed: ≥ 20 samples)
  double advised_span_deg = 90.0;   ///< the seed's ±45° each way, shown next to coverage
  double warn_coverage_deg = 60.0;  ///< coverage below this gives a warning with advice

  // Refusal: below this coverage a direction of p counts as unobservable.
  double min_observable_deg = 1.0;

  // Slip check: calibrate time-ordered chunks and compare their pivot points.
  int slip_chunks = 4;             ///< number of chunks (fewer when samples are few)
  double slip_tolerance_mm = 1.0;  ///< pivot shift that counts as a slip, if also > 4σ
  bool slip_gate = false;          ///< a detected slip fails the calibration

  /// Every setting out of range (empty when usable).
  [[nodiscard]] SettingProblems check() const;
};

/// Time-ordered chunk calibrations (a tip that slipped in the divot moves q).
struct SlipCheck {
  int chunks = 0;                             ///< chunks actually solved
  std::vector<Eigen::Vector3d> pivot_points;  ///< per chunk [mm]
  std::vector<double> shift_mm;               ///< |q_chunk − q|
  std::vector<double> shift_sigma;            ///< shift over its 1σ
  double max_shift_mm = 0.0;
  bool slipped = false;
};

/// Everything the calibration found. `solved` false means it refused, with the
/// reason in `refusal`; the statistics are then empty.
struct PivotResult {
  bool solved = false;
  std::string refusal;
  PivotMethod method = PivotMethod::kRobust;

  Eigen::Vector3d tip_offset_mm = Eigen::Vector3d::Zero();   ///< p, sensor frame
  Eigen::Vector3d pivot_point_mm = Eigen::Vector3d::Zero();  ///< q, tracker frame
  /// Covariance of b = [q; p] [mm²], accounting for position and orientation
  /// noise of the tracker (model-based sandwich; see pivot_quality.h).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  /// σ²(XᵀX)⁻¹ with a pooled isotropic σ²: kept for comparison only; biased
  /// once orientation noise is present.
  Eigen::Matrix<double, 6, 6> covariance_isotropic = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d tip_offset_sd_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d pivot_point_sd_mm = Eigen::Vector3d::Zero();
  /// Sensor-frame covariance of one sample's residual [mm²].
  Eigen::Matrix3d residual_covariance_sensor = Eigen::Matrix3d::Zero();

  // Per sample, in input order (residual NaN for unusable samples).
  std::vector<double> residual_mm;  ///< |x_i + R_i p − q|
  std::vector<char> inlier;         ///< used in the final fit
  std::vector<PoseStatus> status;   ///< after the rotation check

  std::size_t samples_total = 0;
  std::size_t samples_usable = 0;    ///< status OK after checks
  std::size_t samples_used = 0;      ///< inliers of the final fit
  std::size_t samples_rejected = 0;  ///< usable but rejected as outliers
  std::size_t samples_invalid = 0;   ///< not usable (source status, NaN, bad rotation)
  std::size_t samples_repeated = 0;  ///< usable but bit for bit the usable pose before (kRepeated): left out

  // Residual distances over the used samples [mm].
  double rms_error_mm = 0.0;
  double mean_error_mm = 0.0;
  double max_error_mm = 0.0;
  double threshold_mm = 0.0;  ///< inlier threshold applied (robust method)
  double scale_mm = 0.0;      ///< robust per-axis sigma of the residuals

  /// 2-norm condition number of the stacked design matrix X; cond(XᵀX) is its square.
  double condition_number = 0.0;
  /// Eigenvalues of A (ascending) and their sensor-frame directions (columns).
  Eigen::Vector3d coverage_eigenvalues = Eigen::Vector3d::Zero();
  Eigen::Matrix3d coverage_directions = Eigen::Matrix3d::Identity();
  /// Per direction of A: the full span of a uniform tilt that would give the
  /// same spread of rotation (so ±45° each way reads 90°).
  Eigen::Vector3d coverage_deg = Eigen::Vector3d::Zero();
  double rotation_span_deg = 0.0;  ///< largest rotation between two used poses

  SlipCheck slip;
  std::vector<std::string> warnings;
  std::vector<std::string> gate_failures;  ///< empty: every quality gate passed
  [[nodiscard]] bool passed() const { return solved && gate_failures.empty(); }
};

/// Calibrates from the samples in time order. Expected failures (too few
/// poses, one-axis rotation, no valid pose) come back as solved == false with
/// a reason; invalid options throw std::invalid_argument.
PivotResult calibratePivot(const std::vector<PivotSample>& samples, const PivotOptions& options = {});

}  // namespace pivotal::cal
