#pragma once
// Paired-point (landmark) registration of digitized landmarks onto model
// landmarks, matched by label, with an accuracy report: FRE, FLE estimated
// from it with a confidence interval, predicted TRE at targets
// (Fitzpatrick, West & Maurer 1998), the tip offset's systematic part,
// leave-one-out errors and the transform's covariance.
//
// Frames: digitized points are in the reference frame (tracker-side numbers
// as the tracker gives them); model points are in the model space (LPS, the
// numbers of a mesh file as written). model_from_reference maps the first
// onto the second: x_model = s R x_reference + t.

#include <Eigen/Core>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "pivotal/io/landmark_files.h"

namespace pivotal::pipeline {

/// A labelled point (digitized or model landmark), as the landmark files give it.
using io::LabeledPoint;

/// A registration that cannot be given: too few matched labels, (nearly)
/// collinear landmarks, duplicate or missing labels. The message says why.
class RegistrationRefused : public std::runtime_error {
 public:
  explicit RegistrationRefused(const std::string& what) : std::runtime_error(what) {}
};

struct LandmarkRegistrationOptions {
  bool allow_scale = false;  ///< similarity transform (reports its scale)
  /// FLE as RMS 3D error [mm]; NaN: estimated from FRE (FWM eq. 10).
  double fle_mm = std::numeric_limits<double>::quiet_NaN();
  /// Refuse when line_spread_ratio = sqrt((λ2+λ3)/λ1) of either landmark set
  /// (λ the eigenvalues of its scatter: RMS distance from the best-fit line
  /// over RMS spread along it) is below this.
  double collinearity_threshold = 0.05;
  /// Warn (weak rotation about the line) below this.
  double collinearity_warning = 0.2;
  /// Covariance of the tip offset [mm²] (tool file), shared by all landmarks.
  Eigen::Matrix3d tip_offset_covariance_mm2 = Eigen::Matrix3d::Zero();
  /// Or its RMS 3D size [mm] when no covariance is known (used when the
  /// covariance is zero).
  double tip_offset_sd_mm = 0.0;
  /// Where to predict TRE (model space); empty: the landmarks' centroid.
  std::vector<std::pair<std::string, Eigen::Vector3d>> targets;
  double confidence_level = 0.95;  ///< of the FLE interval
  /// Leave-one-out flag: family-wise false-alarm rate (Bonferroni over N).
  double loo_alpha = 0.01;
};

struct LandmarkResidual {
  std::string label;
  Eigen::Vector3d digitized_mm = Eigen::Vector3d::Zero();   ///< reference frame
  Eigen::Vector3d model_mm = Eigen::Vector3d::Zero();       ///< model space
  Eigen::Vector3d registered_mm = Eigen::Vector3d::Zero();  ///< digitized mapped to the model
  double residual_mm = 0.0;                                 ///< |registered − model|
  /// |T₋ₖ d_k − m_k| with T₋ₖ registered without landmark k; NaN when N = 3.
  double loo_error_mm = std::numeric_limits<double>::quiet_NaN();
  /// loo² / (FLE₋ₖ² + TRE₋ₖ²(m_k)), ~F(3, 3(N−1)−6) (χ²₃/3 when FLE is given) for an ordinary landmark.
  double loo_score = std::numeric_limits<double>::quiet_NaN();
  double loo_p_value = std::numeric_limits<double>::quiet_NaN();
  bool flagged = false;  ///< loo_p_value < loo_alpha / N
};

struct TargetTre {
  std::string target;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  ///< model space
  double tre_mm = 0.0;                                    ///< FWM eq. 46 (random, from FLE)
  double tre_with_tip_offset_mm = 0.0;                    ///< sqrt(tre² + tip_offset_tre²)
};

struct LandmarkRegistrationResult {
  Eigen::Matrix4d model_from_reference = Eigen::Matrix4d::Identity();
  double scale = 1.0;
  std::size_t count = 0;  ///< matched landmarks N
  double fre_rms_mm = 0.0;
  double fre_max_mm = 0.0;
  std::vector<LandmarkResidual> per_landmark;  ///< in the model file's order
  double fle_mm = 0.0;
  double fle_ci_low_mm = 0.0, fle_ci_high_mm = 0.0;  ///< NaN when FLE was given
  bool fle_estimated = true;
  int fle_dof = 0;  ///< 3N − 6 (3N − 7 with scale)
  std::vector<TargetTre> predicted_tre;
  double tip_offset_tre_mm = 0.0;  ///< the tip offset's error, common to all landmarks
  /// RMS of the digitized landmarks' own uncertainty_mm (NaN when unknown):
  /// compare with fle_mm; the rest is model-side localisation error.
  double digitized_uncertainty_rms_mm = std::numeric_limits<double>::quiet_NaN();
  double line_spread_ratio = 0.0;  ///< the smaller of the two sets'
  /// Covariance of [ω; δt] [rad, mm]: model_from_reference_est ≈ (I + [ω]×, δt) applied
  /// after the true one, i.e. R_est = exp([ω]×) R, t_est = t + δt (σ = FLE/√3 per axis).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d centroid_mm = Eigen::Vector3d::Zero();  ///< model landmarks' centroid
  /// SD of the translation of a point at the centroid (smallest there) [mm].
  Eigen::Vector3d translation_sd_at_centroid_mm = Eigen::Vector3d::Zero();
  double scale_sd = 0.0;  ///< with allow_scale
  std::vector<std::string> matched, unmatched_digitized, unmatched_model, warnings;

  [[nodiscard]] Eigen::Vector3d rotationSdRad() const;    ///< about model x, y, z
  [[nodiscard]] Eigen::Vector3d translationSdMm() const;  ///< of t
};

/// "ASIS-L " and "asis-l" match: surrounding spaces trimmed, case ignored.
std::string normalizedLabel(const std::string& label);

/// Registers by label (Eigen::umeyama, reflection-safe). Throws
/// RegistrationRefused for < 3 matches, (near-)collinear sets, duplicate or
/// empty labels; std::invalid_argument for bad options.
LandmarkRegistrationResult registerLandmarks(const std::vector<LabeledPoint>& digitized_in_reference,
                                             const std::vector<LabeledPoint>& model,
                                             const LandmarkRegistrationOptions& options = {});

/// A landmark left out because leave-one-out flagged it.
struct LandmarkExclusion {
  std::string label;
  double loo_error_mm = 0.0;  ///< its leave-one-out error when it was dropped
  double loo_p_value = 0.0;
};

/// Registration with and without the landmarks leave-one-out flags.
struct OutlierExclusion {
  LandmarkRegistrationResult all;           ///< every matched landmark
  LandmarkRegistrationResult kept;          ///< after the exclusions (equal to `all` when none)
  std::vector<LandmarkExclusion> excluded;  ///< in the order they were dropped
};

/// Drops flagged landmarks one at a time (the one with the smallest
/// leave-one-out p-value first), registering again after each, until none is
/// flagged or three landmarks are left. Never silent: `kept.warnings` names
/// each exclusion and its leave-one-out error. Throws as registerLandmarks.
OutlierExclusion registerLandmarksExcludingOutliers(const std::vector<LabeledPoint>& digitized_in_reference,
                                                    const std::vector<LabeledPoint>& model,
                                                    const LandmarkRegistrationOptions& options = {});

/// FWM 1998 eq. 46: TRE²(r) ≈ FLE²/N (1 + 1/3 Σ_k d_k²/f_k²), with d_k the
/// distance of r from principal axis k of the (model) landmarks and f_k the
/// RMS distance of the landmarks from that axis. With `with_scale` the
/// scale's variance adds FLE²/3 · |r − c|² / Σ|m_i − c|².
double predictedTre(const std::vector<Eigen::Vector3d>& model_points, const Eigen::Vector3d& target, double fle_mm,
                    bool with_scale = false);

/// sqrt((λ2+λ3)/λ1) of the scatter of `points` (0 for coincident points).
double lineSpreadRatio(const std::vector<Eigen::Vector3d>& points);

}  // namespace pivotal::pipeline
