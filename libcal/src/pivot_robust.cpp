// Robust pivot calibration. Hypotheses come from minimal sets of 3 poses
// (9 equations, 6 unknowns), scored on a fixed random subset of samples:
// by the median squared residual (LMedS, breakdown 50 %) when no threshold is
// given, else by the truncated quadratic cost (MSAC). The best hypothesis then
// seeds an iteration of least squares on the inliers, with the threshold
// re-derived from the inliers' robust scale, until the inlier set settles.

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "pivot_methods.h"
#include "pivotal/cal/pivot_lsq.h"

namespace pivotal::cal::detail {
namespace {

// Median of the distance |r| of a 3D isotropic Gaussian with per-axis σ is
// 1.5382 σ (square root of the χ²₃ median, 2.366).
constexpr double kChi3MedianDistance = 1.5382;
constexpr std::size_t kScoringSubset = 4000;

double residual2(const SampleArrays& s, std::size_t i, const PivotFit& f) {
  return (s.positions[i] + s.rotations[i] * f.tip_offset - f.pivot_point).squaredNorm();
}

double medianOf(std::vector<double>& v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

RobustFit robustFit(const SampleArrays& s, const PivotOptions& options) {
  RobustFit out;
  const std::size_t n = s.count;
  if (n < 3) {
    out.failure = "fewer than 3 usable poses";
    return out;
  }
  std::mt19937_64 rng(options.seed);

  // Scoring subset: all samples when few, else a fixed random subset.
  std::vector<std::size_t> subset(n);
  std::iota(subset.begin(), subset.end(), std::size_t{0});
  if (n > kScoringSubset) {
    std::shuffle(subset.begin(), subset.end(), rng);
    subset.resize(kScoringSubset);
  }
  const bool fixed_threshold = options.threshold_mm > 0.0;
  const double t2 = options.threshold_mm * options.threshold_mm;

  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  std::vector<double> scratch(subset.size());
  double best_cost = std::numeric_limits<double>::infinity();
  PivotFit best;
  bool have_best = false;
  for (int h = 0; h < options.hypotheses; ++h) {
    std::size_t idx[3] = {pick(rng), pick(rng), pick(rng)};
    if (idx[0] == idx[1] || idx[0] == idx[2] || idx[1] == idx[2]) continue;
    PivotAccumulator acc;
    for (const std::size_t i : idx) acc.add(s.rotations[i], s.positions[i]);
    // A minimal set whose rotations nearly share an axis gives no usable
    // hypothesis.
    const auto sol = solve(acc, 1e-4);
    if (!sol) continue;
    const PivotFit f{sol->tip_offset, sol->pivot_point};
    double cost = 0.0;
    if (fixed_threshold) {
      for (const std::size_t i : subset) cost += std::min(residual2(s, i, f), t2);
    } else {
      for (std::size_t k = 0; k < subset.size(); ++k) scratch[k] = residual2(s, subset[k], f);
      cost = medianOf(scratch);
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = f;
      have_best = true;
    }
  }
  if (!have_best) {
    out.failure = "no minimal set of 3 poses had enough rotation between its poses";
    return out;
  }

  // Refinement on all samples.
  std::vector<double> r(n);
  std::vector<double> tmp;
  std::vector<char> inlier(n, 0);
  PivotFit fit = best;
  for (std::size_t i = 0; i < n; ++i) r[i] = std::sqrt(residual2(s, i, fit));
  tmp = r;
  double scale = medianOf(tmp) / kChi3MedianDistance;
  double threshold = 0.0;
  for (int iter = 0; iter < 50; ++iter) {
    threshold =
        fixed_threshold ? options.threshold_mm : std::max(options.min_threshold_mm, options.threshold_sigmas * scale);
    bool changed = false;
    std::size_t count = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const char in = r[i] <= threshold ? 1 : 0;
      changed = changed || in != inlier[i];
      inlier[i] = in;
      count += static_cast<std::size_t>(in);
    }
    if (count < 3) {
      out.failure = "fewer than 3 poses agree with any pivot point";
      return out;
    }
    if (!changed && iter > 0) break;
    const auto sol = solve(accumulate(s.rotations, s.positions, n, inlier.data()));
    if (!sol) {
      out.failure = "the poses that agree do not rotate enough to fix the tip offset";
      return out;
    }
    fit = PivotFit{sol->tip_offset, sol->pivot_point};
    tmp.clear();
    for (std::size_t i = 0; i < n; ++i) {
      r[i] = std::sqrt(residual2(s, i, fit));
      if (inlier[i] != 0) tmp.push_back(r[i]);
    }
    // Scale from the inliers of the current fit: outliers no longer inflate it.
    scale = medianOf(tmp) / kChi3MedianDistance;
  }
  out.fit = fit;
  out.inlier = std::move(inlier);
  out.threshold_mm = threshold;
  out.scale_mm = scale;
  return out;
}

}  // namespace pivotal::cal::detail
