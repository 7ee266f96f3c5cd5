#include "pivotal/cal/pivot.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "pivot_methods.h"
#include "pivotal/cal/numbers.h"
#include "pivotal/cal/pivot_lsq.h"
#include "pivotal/cal/pivot_quality.h"

namespace pivotal::cal {
namespace {

std::string fmtDirection(const Eigen::Vector3d& v) {
  // Sign chosen so the largest component is positive: a direction, not an arrow.
  Eigen::Index k = 0;
  v.cwiseAbs().maxCoeff(&k);
  const Eigen::Vector3d d = v(k) < 0 ? Eigen::Vector3d(-v) : v;
  return "(" + fixed(d, 2, ", ") + ")";
}

// Advice for a direction of p that saw little rotation, in the words a
// technician acts on. The eigenvector is the axis the rotations were mostly
// about; if it is the shaft, the pointer was hardly tilted at all.
std::string coverageAdvice(const Eigen::Vector3d& direction, const Eigen::Vector3d& tip_offset, double coverage_deg,
                           double advised_deg) {
  const double half = coverage_deg / 2.0;
  const double along_shaft = tip_offset.norm() > 0 ? std::abs(direction.dot(tip_offset.normalized())) : 0.0;
  std::string what = along_shaft > 0.87 ? "the pointer was hardly tilted away from its shaft axis"
                                        : "the pointer was tilted mostly in one plane";
  return what + ": the tip offset along sensor direction " + fmtDirection(direction) +
         " saw rotation equivalent to only ±" + fixed(half, 0) + "°; pivot it further, about ±" +
         fixed(advised_deg / 2.0, 0) +
         "° each way (forward/back and left/right; turning about the shaft is not needed)";
}

}  // namespace

const char* toString(PivotMethod method) {
  const char* name = nameIn(kPivotMethodNames, method);
  return name[0] != '\0' ? name : "unknown";
}

std::optional<PivotMethod> parsePivotMethod(const std::string& name) { return valueIn(kPivotMethodNames, name); }

SettingProblems PivotOptions::check() const {
  SettingProblems p;
  if (!(threshold_mm >= 0.0)) p.push_back({"threshold_mm", "must be >= 0 (0: derived from the data)"});
  if (!(threshold_sigmas > 0.0)) p.push_back({"threshold_sigmas", "must be > 0"});
  if (!(min_threshold_mm >= 0.0)) p.push_back({"min_threshold_mm", "must be >= 0"});
  if (hypotheses < 1) p.push_back({"hypotheses", "must be >= 1"});
  if (!(orthonormal_tolerance > 0.0 && orthonormal_tolerance < 0.5))
    p.push_back({"orthonormal_tolerance", "must be in (0, 0.5)"});
  if (!(max_rms_mm > 0.0)) p.push_back({"max_rms_mm", "must be > 0"});
  if (!(min_coverage_deg >= 0.0)) p.push_back({"min_coverage_deg", "must be >= 0"});
  if (recommended_samples < 0) p.push_back({"recommended_samples", "must be >= 0"});
  if (!(advised_span_deg >= 0.0)) p.push_back({"advised_span_deg", "must be >= 0"});
  if (!(warn_coverage_deg >= 0.0)) p.push_back({"warn_coverage_deg", "must be >= 0"});
  if (!(min_observable_deg > 0.0)) p.push_back({"min_observable_deg", "must be > 0"});
  if (slip_chunks < 0) p.push_back({"slip_chunks", "must be >= 0"});
  if (!(slip_tolerance_mm > 0.0)) p.push_back({"slip_tolerance_mm", "must be > 0"});
  if (nameIn(kPivotMethodNames, method)[0] == '\0') p.push_back({"method", "must be robust, lsq, two-step or sphere"});
  return p;
}

namespace detail {

UsablePoses usablePoses(const std::vector<PivotSample>& samples, double orthonormal_tolerance,
                        std::vector<PoseStatus>& status, std::size_t& repeated) {
  const std::size_t total = samples.size();
  UsablePoses u;
  u.rotations.reserve(total);
  u.positions.reserve(total);
  u.origin.reserve(total);
  // A pose equal bit for bit to the usable one before it is the same
  // measurement sent again (trackers and recorders re-send their last pose
  // when they have no new one): counting it again would shrink the
  // uncertainty as if it were new data, so it is left out.
  const PivotSample* last = nullptr;
  for (std::size_t i = 0; i < total; ++i) {
    PoseStatus st = samples[i].status;
    Eigen::Matrix3d r = samples[i].rotation;
    if (st == PoseStatus::kOk && !samples[i].position.allFinite()) st = PoseStatus::kNonFinite;
    if (st == PoseStatus::kOk) st = sanitizeRotation(r, orthonormal_tolerance);
    if (st == PoseStatus::kOk && last != nullptr && samples[i].rotation == last->rotation &&
        samples[i].position == last->position)
      st = PoseStatus::kRepeated;
    status[i] = st;
    if (st == PoseStatus::kRepeated) ++repeated;
    if (st != PoseStatus::kOk) continue;
    last = &samples[i];
    u.rotations.push_back(r);
    u.positions.push_back(samples[i].position);
    u.origin.push_back(i);
  }
  return u;
}

}  // namespace detail

namespace {

// Too few usable poses: the refusal, else "".
std::string tooFewPoses(std::size_t total, std::size_t usable) {
  if (usable == 0)
    return total == 0 ? "no poses in the recording"
                      : "no usable pose: all " + std::to_string(total) +
                            " frames are invalid (source status not OK, NaN, or bad rotation)";
  if (usable < 3)
    return "only " + std::to_string(usable) +
           " usable poses; pivot calibration needs at least 3 (the protocol asks for 20 or more)";
  return {};
}

// Observability over all usable poses: rotation about one axis only leaves
// the tip offset along that axis unobservable. Sets the refusal (and the
// coverage that explains it) and returns false when so.
bool observable(const SampleArrays& arrays, const PivotOptions& options, PivotResult& result) {
  const PivotAccumulator all = accumulate(arrays.rotations, arrays.positions, arrays.count);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(all.coverageMatrix());
  const Eigen::Vector3d cov_deg = coverageDegrees(eig.eigenvalues(), arrays.count);
  if (cov_deg(0) >= options.min_observable_deg && cov_deg(0) >= 0.01 * cov_deg(2)) return true;
  result.coverage_eigenvalues = eig.eigenvalues();
  result.coverage_directions = eig.eigenvectors();
  result.coverage_deg = cov_deg;
  result.refusal = cov_deg(2) < options.min_observable_deg
                       ? "the pointer hardly rotated (largest coverage " + fixed(cov_deg(2), 2) +
                             "°): the tip offset cannot be observed; pivot it about ±45° each way"
                       : "rotation about one axis only: the tip offset along sensor direction " +
                             fmtDirection(eig.eigenvectors().col(0)) + " is not observed (coverage " +
                             fixed(cov_deg(0), 2) + "° against " + fixed(cov_deg(2), 1) +
                             "° about the others); tilt the pointer in a cone, not about one axis";
  return false;
}

// The fit by the chosen method; `used` marks the samples it keeps (the
// robust method's inliers). nullopt with result.refusal set when it fails.
std::optional<PivotFit> fitByMethod(const SampleArrays& arrays, const PivotOptions& options, std::vector<char>& used,
                                    PivotResult& result) {
  switch (options.method) {
    case PivotMethod::kLeastSquares: {
      const auto sol = solve(accumulate(arrays.rotations, arrays.positions, arrays.count));
      if (!sol) {
        result.refusal = "the least-squares system is singular";
        return std::nullopt;
      }
      return PivotFit{sol->tip_offset, sol->pivot_point};
    }
    case PivotMethod::kTwoStep: {
      const auto f = detail::twoStepFit(arrays);
      if (!f) result.refusal = "the two-step system is singular";
      return f;
    }
    case PivotMethod::kSphere: {
      const auto f = detail::sphereFit(arrays);
      if (!f) result.refusal = "the sphere fit failed (positions do not span a sphere)";
      return f;
    }
    case PivotMethod::kRobust: {
      detail::RobustFit rf = detail::robustFit(arrays, options);
      if (!rf.failure.empty()) {
        result.refusal = "robust calibration found no consensus: " + rf.failure;
        return std::nullopt;
      }
      used = std::move(rf.inlier);
      result.threshold_mm = rf.threshold_mm;
      result.scale_mm = rf.scale_mm;
      return rf.fit;
    }
  }
  return std::nullopt;
}

// Quality over the samples used: coverage, conditioning, covariance,
// residuals (per sample, by its index in the recording), span, slip check.
void quality(const detail::UsablePoses& poses, const std::vector<char>& used, const PivotFit& fit,
             const PivotOptions& options, PivotResult& result) {
  const SampleArrays arrays = poses.arrays();
  const std::size_t usable = poses.size();
  const PivotAccumulator sums = accumulate(arrays.rotations, arrays.positions, usable, used.data());
  {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(sums.coverageMatrix());
    result.coverage_eigenvalues = eig.eigenvalues();
    result.coverage_directions = eig.eigenvectors();
    result.coverage_deg = coverageDegrees(eig.eigenvalues(), sums.count());
  }
  result.condition_number = designConditionNumber(sums);
  const PivotCovariance cov = pivotCovariance(arrays, used.data(), fit);
  result.covariance = cov.sandwich;
  result.covariance_isotropic = cov.isotropic;
  result.residual_covariance_sensor = cov.residual_sensor;
  result.pivot_point_sd_mm = cov.sandwich.diagonal().head<3>().cwiseMax(0.0).cwiseSqrt();
  result.tip_offset_sd_mm = cov.sandwich.diagonal().tail<3>().cwiseMax(0.0).cwiseSqrt();

  std::vector<double> residuals;
  residualDistances(arrays, fit, residuals);
  double sum = 0.0;
  double sum2 = 0.0;
  double max = 0.0;
  std::size_t n_used = 0;
  for (std::size_t k = 0; k < usable; ++k) {
    result.residual_mm[poses.origin[k]] = residuals[k];
    result.inlier[poses.origin[k]] = used[k];
    if (used[k] == 0) continue;
    ++n_used;
    sum += residuals[k];
    sum2 += residuals[k] * residuals[k];
    max = std::max(max, residuals[k]);
  }
  result.samples_used = n_used;
  result.samples_rejected = usable - n_used;
  result.rms_error_mm = std::sqrt(sum2 / static_cast<double>(n_used));
  result.mean_error_mm = sum / static_cast<double>(n_used);
  result.max_error_mm = max;
  result.rotation_span_deg = rotationSpanDegrees(arrays, used.data());
  result.slip = slipCheck(arrays, used.data(), fit, options);
}

// Warnings, in words the user can act on.
void addWarnings(const PivotOptions& options, PivotResult& result) {
  if (result.samples_invalid > 0)
    result.warnings.push_back(std::to_string(result.samples_invalid) + " of " + std::to_string(result.samples_total) +
                              " frames had no usable pose and were skipped");
  if (result.samples_repeated > 0)
    result.warnings.push_back(std::to_string(result.samples_repeated) + " of " + std::to_string(result.samples_total) +
                              " poses repeat the pose before them bit for bit (a tracker or recorder re-sending its "
                              "last pose): each is counted once, so that the uncertainty is not understated");
  if (result.samples_used < static_cast<std::size_t>(options.recommended_samples))
    result.warnings.push_back("only " + std::to_string(result.samples_used) +
                              " poses were used; the protocol asks for at least " +
                              std::to_string(options.recommended_samples));
  if (result.coverage_deg(2) < options.warn_coverage_deg) {
    // Every direction is short of rotation: one message, not three.
    result.warnings.push_back("the pointer was hardly pivoted: rotation coverage is only " +
                              fixed(result.coverage_deg(0), 0) + "°/" + fixed(result.coverage_deg(1), 0) + "°/" +
                              fixed(result.coverage_deg(2), 0) +
                              "° (equivalent full tilt spans); pivot it further, about ±" +
                              fixed(options.advised_span_deg / 2.0, 0) + "° each way (forward/back and left/right)");
  } else {
    for (int k = 0; k < 3; ++k)
      if (result.coverage_deg(k) < options.warn_coverage_deg)
        result.warnings.push_back(coverageAdvice(result.coverage_directions.col(k), result.tip_offset_mm,
                                                 result.coverage_deg(k), options.advised_span_deg));
  }
  if (result.samples_rejected > 0 && options.method == PivotMethod::kRobust)
    result.warnings.push_back(std::to_string(result.samples_rejected) +
                              " poses were rejected as outliers (residual > " + fixed(result.threshold_mm, 2) + " mm)");
  if (result.slip.slipped)
    result.warnings.push_back(
        "the tip seems to have moved in the divot: the pivot point of one part of the recording is " +
        fixed(result.slip.max_shift_mm, 2) +
        " mm from the overall one; hold the tip firmly in the divot and record again");
}

// The quality gates (a failed gate exits 1 and still writes the report).
void applyGates(const PivotOptions& options, PivotResult& result) {
  if (!(result.rms_error_mm <= options.max_rms_mm))
    result.gate_failures.push_back("RMS error " + fixed(result.rms_error_mm, 2) + " mm exceeds the limit of " +
                                   fixed(options.max_rms_mm, 2) + " mm");
  if (!(result.coverage_deg(0) >= options.min_coverage_deg))
    result.gate_failures.push_back("rotation coverage " + fixed(result.coverage_deg(0), 1) +
                                   "° is below the minimum of " + fixed(options.min_coverage_deg, 1) + "°");
  if (options.slip_gate && result.slip.slipped)
    result.gate_failures.push_back("the tip slipped in the divot (shift " + fixed(result.slip.max_shift_mm, 2) +
                                   " mm)");
}

}  // namespace

PivotResult calibratePivot(const std::vector<PivotSample>& samples, const PivotOptions& options) {
  requireValid(options.check(), "pivot calibration settings");

  PivotResult result;
  result.method = options.method;
  const std::size_t total = samples.size();
  result.samples_total = total;
  result.status.resize(total);
  result.residual_mm.assign(total, std::numeric_limits<double>::quiet_NaN());
  result.inlier.assign(total, 0);

  const detail::UsablePoses poses =
      detail::usablePoses(samples, options.orthonormal_tolerance, result.status, result.samples_repeated);
  result.samples_usable = poses.size();
  result.samples_invalid = total - poses.size() - result.samples_repeated;
  result.refusal = tooFewPoses(total, poses.size());
  if (!result.refusal.empty() || !observable(poses.arrays(), options, result)) return result;

  std::vector<char> used(poses.size(), 1);
  const std::optional<PivotFit> fit = fitByMethod(poses.arrays(), options, used, result);
  if (!fit) return result;
  result.solved = true;
  result.tip_offset_mm = fit->tip_offset;
  result.pivot_point_mm = fit->pivot_point;
  quality(poses, used, *fit, options, result);
  addWarnings(options, result);
  applyGates(options, result);
  return result;
}

}  // namespace pivotal::cal
