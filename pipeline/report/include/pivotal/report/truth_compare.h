#pragma once
// For simulated data: a subject's results against the simulator's truth
// files its config names, so that the report and the demo can show the true
// error next to the estimated one. truthJson writes it as truth.json
// (docs/outputs.md, "truth.json").

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/report/subject_results.h"

namespace pivotal::pipeline {

/// What "within tolerance" means, as truth.json and the report say it.
inline constexpr const char* kTruthTolerance = "true error <= 3 x estimated 1-sigma (RMS 3D) + 0.05 mm";

struct CalibrationTruth {
  std::string truth_file;
  /// False when the truth file or a solved calibration is missing; the
  /// figures below are then not set.
  bool available = false;
  double tip_offset_error_mm = 0.0, tip_offset_estimated_sd_mm = 0.0;  ///< |p - p_true|, |1σ of p|
  double pivot_point_error_mm = 0.0, pivot_point_estimated_sd_mm = 0.0;
  long long outliers_true = 0;      ///< outlier frames the simulator planted
  long long outliers_rejected = 0;  ///< of those, rejected by the calibration
  long long inliers_rejected = 0;   ///< good frames rejected
  bool within_tolerance = false;
};

struct LandmarkTruth {
  std::string label;
  double error_mm = 0.0;         ///< |digitized - true ball centre|
  double estimated_sd_mm = 0.0;  ///< the landmark's 1σ
  bool within_tolerance = false;
};

struct LandmarksTruth {
  std::vector<LandmarkTruth> landmarks;
  std::size_t matched = 0;   ///< digitized landmarks with a true one of their label
  std::size_t expected = 0;  ///< true landmarks
  double rms_error_mm = 0.0, rms_estimated_sd_mm = 0.0;
  bool within_tolerance = false;
};

struct SweepTruth {
  std::size_t points_compared = 0;  ///< points of a frame the simulator knows the contact of
  double rms_error_mm = 0.0, p95_error_mm = 0.0, max_error_mm = 0.0;
};

struct TargetTruth {
  std::string target;
  double true_error_mm = 0.0;  ///< |estimated - true model_from_reference| at the true landmark
};

struct RegistrationTruth {
  double rotation_error_deg = 0.0, translation_error_mm = 0.0;  ///< NaN for a refused registration
  std::vector<TargetTruth> true_tre;
  std::optional<double> true_tre_rms_mm;  ///< when the truth has landmarks
};

struct SessionTruth {
  std::string name, truth_file;
  bool available = false;                         ///< the truth file was read; false: nothing below is set
  std::optional<LandmarksTruth> landmarks;        ///< a landmarks session
  std::optional<SweepTruth> sweep;                ///< a sweep session
  std::optional<RegistrationTruth> registration;  ///< the session was registered
};

struct TruthComparison {
  std::optional<CalibrationTruth> calibration;  ///< when the calibration has a truth file
  std::vector<SessionTruth> sessions;           ///< those with a truth file, in config order
  bool all_within_tolerance = false;
  /// The session's comparison, or null when it has no truth file.
  [[nodiscard]] const SessionTruth* session(const std::string& name) const;
};

/// The results against the truth files (read from disk: they are inputs);
/// nullopt when no truth file is named.
std::optional<TruthComparison> compareWithTruth(const SubjectResults& results);

/// truth.json.
std::string truthJson(const TruthComparison& comparison);

/// One line for the run summary ("true tip error 0.026 mm (est. 1-sigma 0.043); ...").
std::string truthSummary(const TruthComparison& comparison);

}  // namespace pivotal::pipeline
