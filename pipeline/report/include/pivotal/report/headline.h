#pragma once
// The answer a reviewer wants first, per subject: the accuracy at the
// targets, the calibration's tip 1σ and RMS, and a verdict against the
// study's goals. The subject's report opens with it, its run.json keeps it,
// and the study index tabulates it across subjects.

#include <limits>
#include <string>

#include "pivotal/report/subject_results.h"
#include "pivotal/report/truth_compare.h"

namespace pivotal::pipeline {

/// The study's stated accuracy goals (config `goals`); 0: no goal.
struct StudyGoals {
  double tre_mm = 0.0;              ///< predicted TRE at every target at most this (its RMS)
  double tip_sd_mm = 0.0;           ///< the tip offset's 1σ (length of the per-axis vector) at most this
  double calibration_rms_mm = 0.0;  ///< the pivot residual RMS at most this
  [[nodiscard]] bool any() const { return tre_mm > 0.0 || tip_sd_mm > 0.0 || calibration_rms_mm > 0.0; }
};

struct Headline {
  static constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  /// The worst predicted TRE (RMS, mm) over every registered session's
  /// targets, where it is (`session: target`), and its 95 % radius (the
  /// isotropic approximation: RMS·√(χ²₃(0.95)/3) = 1.614·RMS).
  double tre_mm = kNone;
  double tre95_mm = kNone;
  std::string tre_where;
  double true_tre_mm = kNone;  ///< the largest true target error RMS of a session (simulated data only)
  double tip_sd_mm = kNone;    ///< |1σ of p| of the calibration
  double calibration_rms_mm = kNone;
  /// "pass" (every figure meets its goal), "fail" (one misses),
  /// "incomplete" (none misses, but a figure a goal needs is missing), or
  /// "no goals".
  std::string verdict = "no goals";
  std::string reason;  ///< for "fail" and "incomplete": the first figure that missed or is missing
};

/// The targets are each registration's own predicted-TRE targets (its
/// --targets; else the model landmarks, or the mesh's centroid and
/// bounding-box corners); a surface registration that has none is evaluated
/// at the registered sweep's centroid and bounding-box corners, from its
/// transform covariance.
Headline headlineOf(const SubjectResults& results, const TruthComparison* truth, const StudyGoals& goals);

/// The 95 % radius of a 3D error with this RMS, isotropic approximation.
inline constexpr double kTre95PerRms = 1.6140;

}  // namespace pivotal::pipeline
