#pragma once
// Which digitized landmark is which model landmark, from geometry alone: for
// landmarks whose labels are missing, generic (L1, L2, ...), in the wrong
// order, or with extra and missing points on either side. Rigid motion keeps
// the distances between landmarks, so a digitized triangle can only be a
// model triangle with the same three side lengths (within the noise); each
// such pair of triangles proposes a transform, every other landmark is then
// paired with its nearest partner under it, and the assignments are ranked by
// how many landmarks they pair and how well. The best one is reported with
// the second best (the best one that pairs some landmark differently) and
// the gap between them; a layout too symmetric to tell the two apart (a
// square, a regular polygon) is flagged ambiguous, naming the alternatives.
// Eigen only in this header.

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pivotal/cal/names.h"

namespace pivotal::pipeline {

/// How digitized landmarks find their model landmarks in a registration:
/// by label (the default), or by geometry alone (`auto`: labels missing,
/// generic, in the wrong order, or extra and missing points).
enum class LandmarkMatchMode { kLabels, kAuto };
inline constexpr cal::EnumName<LandmarkMatchMode> kLandmarkMatchModeNames[] = {{LandmarkMatchMode::kLabels, "labels"},
                                                                               {LandmarkMatchMode::kAuto, "auto"}};
const char* toString(LandmarkMatchMode mode);

struct LandmarkMatchSettings {
  /// The localisation error expected of each landmark (RMS 3D) [mm]: sets the
  /// tolerance on distances between landmarks (4 σ of a distance between two
  /// points, σ = FLE·sqrt(2/3)), the radius within which a landmark finds its
  /// partner (4 FLE), and the noise the ambiguity test expects.
  double fle_mm = 1.0;
  /// Ambiguous when the second-best assignment pairs as many landmarks and
  /// fits within the noise: its sum of squared residuals over σ² is below
  /// the quantile of χ²(3N − 6) at this level, σ² per axis the larger of
  /// FLE²/3 and the best assignment's own residual variance.
  double ambiguity_confidence = 0.999;

  [[nodiscard]] std::string check() const;  ///< empty when usable
};

struct LandmarkAssignment {
  /// (digitized index, model index), in model order.
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  double rms_mm = 0.0;      ///< RMS residual of the pairs after a rigid fit
  double sum_sq_mm2 = 0.0;  ///< Σ residual²
  Eigen::Matrix4d model_from_reference = Eigen::Matrix4d::Identity();
};

struct LandmarkMatch {
  LandmarkAssignment best;
  /// The best assignment that pairs some landmark differently from `best`
  /// (not one that only leaves some of its pairs out), when there is one.
  std::optional<LandmarkAssignment> second;
  double gap_mm = 0.0;  ///< second.rms_mm − best.rms_mm (infinity without a second)
  bool ambiguous = false;
  /// When ambiguous: which landmarks the two assignments pair differently.
  std::string ambiguity;
  std::vector<std::size_t> unmatched_digitized, unmatched_model;  ///< indices
  std::size_t hypotheses = 0;                                     ///< triangle pairs tried (for the benchmark)
};

/// Matches by geometry. Throws RegistrationRefused (landmark_registration.h)
/// when fewer than 3 landmarks can be paired or either set is (nearly)
/// collinear, and std::invalid_argument on bad settings. `names_digitized` and
/// `names_model`, when given, name the landmarks in the ambiguity message.
LandmarkMatch matchLandmarks(const std::vector<Eigen::Vector3d>& digitized, const std::vector<Eigen::Vector3d>& model,
                             const LandmarkMatchSettings& settings = {},
                             const std::vector<std::string>& names_digitized = {},
                             const std::vector<std::string>& names_model = {});

}  // namespace pivotal::pipeline
