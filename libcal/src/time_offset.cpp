#include "pivotal/cal/time_offset.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>

#include "pivotal/cal/pivot_lsq.h"

namespace pivotal::cal {

SettingProblems TimeOffsetOptions::check() const {
  SettingProblems p;
  if (!(range_s > 0.0 && range_s <= 60.0)) p.push_back({"range_s", "must be in (0, 60] s", "time offset range"});
  if (!(max_gap_s > 0.0)) p.push_back({"max_gap_s", "must be > 0 s"});
  if (!(max_rms_mm > 0.0)) p.push_back({"max_rms_mm", "must be > 0 mm"});
  if (!(block_s > 0.0)) p.push_back({"block_s", "must be > 0 s"});
  if (min_samples < 8) p.push_back({"min_samples", "must be >= 8"});
  if (!(min_motion_ratio >= 1.0)) p.push_back({"min_motion_ratio", "must be >= 1"});
  if (!(ambiguity_chi2 >= 0.0)) p.push_back({"ambiguity_chi2", "must be >= 0"});
  if (!(ambiguity_fraction >= 0.0 && ambiguity_fraction < 1.0))
    p.push_back({"ambiguity_fraction", "must be in [0, 1)"});
  if (!(max_sd_fraction > 0.0)) p.push_back({"max_sd_fraction", "must be > 0"});
  return p;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The kernel's σ is 0.8 frame periods (its noise ripple with the fraction of a
// frame is then 0.4 %), and never below 40 ms: the cost's slope in δ picks up
// the roughness of the resampled noise, whose variance grows as 1/σ³, and a
// 40 ms kernel takes 0.3 % off a reference motion of 0.4 Hz.
constexpr double kMinKernelS = 0.04;

// The reference's usable poses, resampled at any time with a Gaussian kernel.
class Resampler {
 public:
  Resampler(const std::vector<TimedPose>& poses, double max_gap_s, bool linear) : max_gap_(max_gap_s), linear_(linear) {
    for (const TimedPose& p : poses) {
      if (p.status != PoseStatus::kOk || !std::isfinite(p.timestamp_s)) continue;
      if (!t_.empty() && p.timestamp_s <= t_.back()) continue;  // time order; a repeated stamp adds nothing
      t_.push_back(p.timestamp_s);
      q_.emplace_back(p.pose.linear());
      x_.push_back(p.pose.translation());
    }
    std::vector<double> dt;
    for (std::size_t i = 1; i < t_.size(); ++i) dt.push_back(t_[i] - t_[i - 1]);
    if (!dt.empty()) {
      std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
      period_ = dt[dt.size() / 2];
    }
    sigma_ = linear_ ? 0.8 * period_ : std::max(0.8 * period_, kMinKernelS);
  }
  [[nodiscard]] double period() const { return period_; }
  [[nodiscard]] double sigma() const { return sigma_; }
  [[nodiscard]] std::size_t size() const { return t_.size(); }

  // tracker_from_reference at source time tau; false when no two samples
  // within max_gap bracket it, or tau lies within the kernel's window of an end.
  bool covered(double tau) const {
    std::size_t a = 0, lo = 0, hi = 0;
    return window(tau, a, lo, hi);
  }
  bool at(double tau, Eigen::Matrix3d& rotation, Eigen::Vector3d& position) const {
    std::size_t a = 0, lo = 0, hi = 0;
    if (!window(tau, a, lo, hi)) return false;
    if (linear_) {
      const std::size_t b = std::min(a + 1, t_.size() - 1);
      const double u = b > a ? (tau - t_[a]) / (t_[b] - t_[a]) : 0.0;
      rotation = q_[a].slerp(u, q_[b]).toRotationMatrix();
      position = (1.0 - u) * x_[a] + u * x_[b];
      return true;
    }
    const Eigen::Quaterniond& q0 = q_[a];
    Eigen::Vector4d qs = Eigen::Vector4d::Zero();
    Eigen::Vector3d xs = Eigen::Vector3d::Zero();
    double ws = 0.0;
    const double inv = 1.0 / (2.0 * sigma_ * sigma_);
    for (std::size_t k = lo; k <= hi; ++k) {
      const double d = t_[k] - tau;
      const double w = std::exp(-d * d * inv);
      const Eigen::Quaterniond& q = q_[k];
      qs += (q.dot(q0) < 0.0 ? -w : w) * q.coeffs();
      xs += w * (x_[k] - x_[a]);
      ws += w;
    }
    Eigen::Quaterniond mean;
    mean.coeffs() = qs.normalized();
    rotation = mean.toRotationMatrix();
    position = x_[a] + xs / ws;
    return true;
  }

 private:
  // The samples [lo, hi] of the kernel's window around tau and the one at or before it (a).
  bool window(double tau, std::size_t& a, std::size_t& lo, std::size_t& hi) const {
    if (t_.size() < 2 || !(sigma_ > 0.0)) return false;
    const auto it = std::lower_bound(t_.begin(), t_.end(), tau);
    if (it == t_.end()) return false;
    const std::size_t b = static_cast<std::size_t>(it - t_.begin());
    if (t_[b] != tau && b == 0) return false;
    a = t_[b] == tau ? b : b - 1;
    if (t_[b] - t_[a] > max_gap_) return false;
    const double window = 3.0 * sigma_;
    lo = a;
    while (lo > 0 && tau - t_[lo - 1] <= window && t_[lo] - t_[lo - 1] <= max_gap_) --lo;
    hi = b;
    while (hi + 1 < t_.size() && t_[hi + 1] - tau <= window && t_[hi + 1] - t_[hi] <= max_gap_) ++hi;
    // Not within three kernel widths of either end, where the mean would lean
    // to one side (a dropout inside leans it a little, for a few samples).
    return tau - t_.front() >= window && t_.back() - tau >= window;
  }

  double max_gap_;
  bool linear_;
  double period_ = 0.0;
  double sigma_ = 0.0;
  std::vector<double> t_;
  std::vector<Eigen::Quaterniond> q_;
  std::vector<Eigen::Vector3d> x_;
};

struct ToolPose {
  double t = 0.0;
  Eigen::Matrix3d rotation;
  Eigen::Vector3d position;
};

// The pivot fit of the pointer in the reference's frame at one offset.
struct Fit {
  bool ok = false;
  double ssr = std::numeric_limits<double>::infinity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
};

class Problem {
 public:
  Problem(const std::vector<ToolPose>& tool, const Resampler& ref) : tool_(tool), ref_(ref) {}

  // Relative pose of sample i at offset delta (reference_from_tool).
  bool relative(std::size_t i, double delta, Eigen::Matrix3d& r, Eigen::Vector3d& x) const {
    Eigen::Matrix3d fr;
    Eigen::Vector3d fx;
    if (!ref_.at(tool_[i].t - delta, fr, fx)) return false;
    r = fr.transpose() * tool_[i].rotation;
    x = fr.transpose() * (tool_[i].position - fx);
    return true;
  }

  Fit fit(const std::vector<std::size_t>& use, double delta) {
    ++evaluations;
    Fit f;
    rs_.resize(use.size());
    xs_.resize(use.size());
    PivotAccumulator acc;
    for (std::size_t k = 0; k < use.size(); ++k) {
      if (!relative(use[k], delta, rs_[k], xs_[k])) return f;
      acc.add(rs_[k], xs_[k]);
    }
    const auto s = solve(acc);
    if (!s) return f;
    f.ok = true;
    f.p = s->tip_offset;
    f.q = s->pivot_point;
    f.ssr = 0.0;
    for (std::size_t k = 0; k < use.size(); ++k) f.ssr += (rs_[k] * f.p + xs_[k] - f.q).squaredNorm();
    return f;
  }

  int evaluations = 0;

 private:
  const std::vector<ToolPose>& tool_;
  const Resampler& ref_;
  std::vector<Eigen::Matrix3d> rs_;
  std::vector<Eigen::Vector3d> xs_;
};

std::string ms(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f ms", s * 1e3);
  return buf;
}
std::string mm(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f mm", v);
  return buf;
}

}  // namespace

TimeOffsetResult estimateTimeOffset(const std::vector<TimedPose>& tool_poses,
                                    const std::vector<TimedPose>& reference_poses, const TimeOffsetOptions& o) {
  requireValid(o.check());
  TimeOffsetResult res;
  res.range_s = o.range_s;
  res.second_minimum_s = kNaN;
  res.second_minimum_chi2 = kNaN;
  const Resampler ref(reference_poses, o.max_gap_s, o.linear_resampling);
  res.reference_period_s = ref.period();
  if (ref.size() < 3 || !(ref.period() > 0.0)) {
    res.refusal = "the reference has fewer than 3 usable poses in time order";
    return res;
  }
  std::vector<ToolPose> tool;
  for (const TimedPose& p : tool_poses)
    if (p.status == PoseStatus::kOk && std::isfinite(p.timestamp_s))
      tool.push_back({p.timestamp_s, p.pose.linear(), p.pose.translation()});

  // The coarse grid: half a reference frame, at most range/20, at least range/500.
  const double step_wanted = std::clamp(0.5 * ref.period(), o.range_s / 500.0, o.range_s / 20.0);
  const int half = static_cast<int>(std::ceil(o.range_s / step_wanted));
  const double step = o.range_s / half;
  res.grid_step_s = step;
  std::vector<double> grid;
  for (int k = -half; k <= half; ++k) grid.push_back(k * step);

  // Pointer poses paired at every offset of the grid, so every δ sees the same samples.
  std::vector<std::size_t> use;
  {
    for (std::size_t i = 0; i < tool.size(); ++i) {
      bool all = true;
      for (double d : grid)
        if (!ref.covered(tool[i].t - d)) {
          all = false;
          break;
        }
      if (all) use.push_back(i);
    }
  }
  res.samples_used = static_cast<int>(use.size());
  if (res.samples_used < o.min_samples) {
    res.refusal = "only " + std::to_string(use.size()) +
                  " pointer poses have reference poses around them over the "
                  "whole search range ±" +
                  ms(o.range_s) + " (at least " + std::to_string(o.min_samples) +
                  " needed): the two streams share too little time";
    return res;
  }
  const double n = static_cast<double>(use.size());
  Problem prob(tool, ref);
  std::vector<double> ssr(grid.size());
  for (std::size_t k = 0; k < grid.size(); ++k) {
    ssr[k] = prob.fit(use, grid[k]).ssr;
    res.curve.push_back({grid[k], std::sqrt(ssr[k] / n)});
  }
  const std::size_t best = static_cast<std::size_t>(std::min_element(ssr.begin(), ssr.end()) - ssr.begin());
  if (!std::isfinite(ssr[best])) {
    res.refusal = "the pointer does not rotate relative to the reference at any offset (no pivot fit)";
    return res;
  }
  const Fit at_zero = prob.fit(use, 0.0);
  res.rms_at_zero_mm = std::sqrt(at_zero.ssr / n);
  const double best_rms = std::sqrt(ssr[best] / n);
  const double worst_rms = std::sqrt(*std::max_element(ssr.begin(), ssr.end()) / n);
  res.rms_at_estimate_mm = best_rms;
  if (best_rms > o.max_rms_mm) {
    res.refusal = "no offset in ±" + ms(o.range_s) + " holds the tip still in the reference's frame (best pivot RMS " +
                  mm(best_rms) + " at " + ms(grid[best]) + ", above " + mm(o.max_rms_mm) +
                  "): the pointer did not pivot in a divot fixed to the reference";
    return res;
  }
  if (worst_rms < o.min_motion_ratio * best_rms) {
    res.refusal = "the reference hardly moves: shifting it anywhere in ±" + ms(o.range_s) +
                  " changes the pivot RMS only from " + mm(best_rms) + " to " + mm(worst_rms) + " (less than " +
                  std::to_string(static_cast<int>(o.min_motion_ratio)) +
                  "×), so the data cannot tell the offset; move the reference during the recording";
    return res;
  }
  if (best == 0 || best + 1 == grid.size()) {
    res.refusal = "the best offset lies at the edge of the search range (" + ms(grid[best]) +
                  "): widen the range (--time-offset-range-s)";
    return res;
  }
  const double dof = std::max(1.0, 3.0 * n - 7.0);
  const double var = ssr[best] / dof;
  const double depth = *std::max_element(ssr.begin(), ssr.end()) - ssr[best];
  // Other valleys: local minima (the edges included) separated from the best
  // by a rise of at least the ambiguity threshold.
  const double threshold = std::max(o.ambiguity_chi2 * var, o.ambiguity_fraction * depth);
  for (std::size_t k = 0; k < grid.size(); ++k) {
    if (k == best) continue;
    const bool left_ok = k == 0 || ssr[k] < ssr[k - 1];
    const bool right_ok = k + 1 == grid.size() || ssr[k] <= ssr[k + 1];
    if (!left_ok || !right_ok) continue;
    const std::size_t a = std::min(k, best);
    const std::size_t b = std::max(k, best);
    const double barrier = *std::max_element(ssr.begin() + static_cast<std::ptrdiff_t>(a),
                                             ssr.begin() + static_cast<std::ptrdiff_t>(b) + 1);
    if (barrier - ssr[k] < threshold) continue;  // a ripple of the same valley
    const double chi2 = (ssr[k] - ssr[best]) / var;
    if (std::isnan(res.second_minimum_chi2) || chi2 < res.second_minimum_chi2) {
      res.second_minimum_s = grid[k];
      res.second_minimum_chi2 = chi2;
    }
  }
  if (!std::isnan(res.second_minimum_chi2) && res.second_minimum_chi2 * var < threshold) {
    res.refusal = "the cost has two minima, at " + ms(grid[best]) + " and " + ms(res.second_minimum_s) +
                  ", nearly as good as each other (periodic motion of the reference?): the offset is ambiguous";
    return res;
  }

  // Golden-section search between the best's neighbours.
  double lo = grid[best - 1];
  double hi = grid[best + 1];
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = hi - g * (hi - lo);
  double d = lo + g * (hi - lo);
  double fc = prob.fit(use, c).ssr;
  double fd = prob.fit(use, d).ssr;
  while (hi - lo > 1e-6) {
    if (fc < fd) {
      hi = d;
      d = c;
      fd = fc;
      c = hi - g * (hi - lo);
      fc = prob.fit(use, c).ssr;
    } else {
      lo = c;
      c = d;
      fc = fd;
      d = lo + g * (hi - lo);
      fd = prob.fit(use, d).ssr;
    }
  }
  const double delta = 0.5 * (lo + hi);
  const Fit f = prob.fit(use, delta);
  if (!f.ok) {
    res.refusal = "the pivot fit failed at the refined offset";
    return res;
  }
  res.reference_time_offset_s = delta;
  res.rms_at_estimate_mm = std::sqrt(f.ssr / n);

  // Sandwich over (p, q, δ): J_i = [R_i, −I, ∂r_i/∂δ]. The bread takes ∂r/∂δ
  // over ±h, h beyond the kernel, so that the reference's noise barely enters
  // it (the Hessian's noise terms cancel in expectation); the middle takes
  // the local slope the cost itself sees, noise included, summed over time
  // blocks so that residuals correlated by the kernel count as they are.
  const double h = std::max(3.0 * ref.sigma(), 0.05);
  const double h_local = 0.05 * ref.sigma();
  Eigen::Matrix<double, 7, 7> bread = Eigen::Matrix<double, 7, 7>::Zero();
  std::map<long, Eigen::Matrix<double, 7, 1>> scores;
  double speed2 = 0.0;
  int paired = 0;
  const double t0 = tool[use.front()].t;
  for (std::size_t i : use) {
    Eigen::Matrix3d r, rp, rm, rlp, rlm;
    Eigen::Vector3d x, xp, xm, xlp, xlm;
    if (!prob.relative(i, delta, r, x) || !prob.relative(i, delta + h, rp, xp) ||
        !prob.relative(i, delta - h, rm, xm) || !prob.relative(i, delta + h_local, rlp, xlp) ||
        !prob.relative(i, delta - h_local, rlm, xlm))
      continue;
    const Eigen::Vector3d deriv = ((rp * f.p + xp) - (rm * f.p + xm)) / (2.0 * h);
    const Eigen::Vector3d local = ((rlp * f.p + xlp) - (rlm * f.p + xlm)) / (2.0 * h_local);
    const Eigen::Vector3d resid = r * f.p + x - f.q;
    Eigen::Matrix<double, 3, 7> jac;
    jac.leftCols<3>() = r;
    jac.middleCols<3>(3) = -Eigen::Matrix3d::Identity();
    jac.col(6) = deriv;
    bread.noalias() += jac.transpose() * jac;
    jac.col(6) = local;
    auto [it, inserted] = scores.try_emplace(static_cast<long>(std::floor((tool[i].t - t0) / o.block_s)),
                                             Eigen::Matrix<double, 7, 1>::Zero());
    it->second.noalias() += jac.transpose() * resid;
    speed2 += deriv.squaredNorm();
    ++paired;
  }
  res.blocks = static_cast<int>(scores.size());
  res.tip_speed_mm_s = paired > 0 ? std::sqrt(speed2 / paired) : 0.0;
  Eigen::Matrix<double, 7, 7> meat = Eigen::Matrix<double, 7, 7>::Zero();
  for (const auto& kv : scores) meat.noalias() += kv.second * kv.second.transpose();
  const double blocks = static_cast<double>(scores.size());
  if (blocks > 1.0) meat *= blocks / (blocks - 1.0);
  const Eigen::LDLT<Eigen::Matrix<double, 7, 7>> ldlt(bread);
  double sd = kNaN;
  if (ldlt.info() == Eigen::Success && res.blocks >= 2) {
    const Eigen::Matrix<double, 7, 7> inv = ldlt.solve(Eigen::Matrix<double, 7, 7>::Identity());
    const double v = (inv * meat * inv)(6, 6);
    if (v >= 0.0) sd = std::sqrt(v);
  }
  res.evaluations = prob.evaluations;
  if (!std::isfinite(sd)) {
    res.refusal = "the offset's uncertainty could not be computed (too few time blocks or a singular fit)";
    return res;
  }
  res.sd_s = sd;
  if (sd > o.max_sd_fraction * o.range_s) {
    res.refusal = "the cost is too flat: the offset's 1σ is " + ms(sd) + ", more than " +
                  std::to_string(static_cast<int>(o.max_sd_fraction * 100)) + " % of the search range";
    return res;
  }
  res.estimated = true;
  return res;
}

}  // namespace pivotal::cal
