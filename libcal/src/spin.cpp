#include "pivotal/cal/spin.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

#include "pivot_methods.h"
#include "pivotal/cal/numbers.h"

namespace pivotal::cal {
namespace {

constexpr double kDeg = kPi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Two unit vectors completing `v` to an orthonormal basis (columns).
Eigen::Matrix<double, 3, 2> tangentBasis(const Eigen::Vector3d& v) {
  Eigen::Matrix<double, 3, 2> u;
  u.col(0) = v.unitOrthogonal();
  u.col(1) = v.cross(u.col(0));
  return u;
}

double angleBetween(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

// The axis fit over a set of rotations, with everything derived from it.
struct AxisFit {
  Eigen::Vector3d a = Eigen::Vector3d::UnitZ();  // sensor frame
  Eigen::Vector3d b = Eigen::Vector3d::UnitZ();  // tracker frame
  std::vector<double> tilt;                      // per rotation [rad]
  std::vector<double> spin;                      // per rotation, unwrapped [rad]
  double tilt_rms = 0.0;
  double tilt_max = 0.0;
  double spin_range = 0.0;
  double resultant = 1.0;
};

// min Σ|R_i a − b|² = 2n − 2 max bᵀ(Σ R_i)a: the top singular pair of ΣR_i.
// `orient` (non-zero) picks the sign with aᵀorient > 0; otherwise the
// largest component of a is positive.
AxisFit fitAxis(const std::vector<Eigen::Matrix3d>& rotations, const Eigen::Vector3d& orient) {
  AxisFit f;
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (const auto& r : rotations) m += r;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  f.a = svd.matrixV().col(0);
  f.b = svd.matrixU().col(0);
  double sign = 1.0;
  if (orient.squaredNorm() > 0.0) {
    sign = f.a.dot(orient) < 0.0 ? -1.0 : 1.0;
  } else {
    Eigen::Index k = 0;
    f.a.cwiseAbs().maxCoeff(&k);
    sign = f.a(k) < 0.0 ? -1.0 : 1.0;
  }
  f.a *= sign;
  f.b *= sign;
  const Eigen::Matrix<double, 3, 2> ua = tangentBasis(f.a);
  // The tracker-frame basis ⊥ b that the first rotation maps ua to, so that
  // the spin angle starts near 0.
  Eigen::Matrix<double, 3, 2> ub;
  ub.col(0) = (rotations.front() * ua.col(0) - f.b * f.b.dot(rotations.front() * ua.col(0))).normalized();
  ub.col(1) = f.b.cross(ub.col(0));
  double sum_sq = 0.0;
  double c_sum = 0.0;
  double s_sum = 0.0;
  double unwrapped = 0.0;
  double previous = 0.0;
  double lo = 0.0;
  double hi = 0.0;
  f.tilt.reserve(rotations.size());
  f.spin.reserve(rotations.size());
  for (std::size_t i = 0; i < rotations.size(); ++i) {
    const Eigen::Matrix3d& r = rotations[i];
    const double tilt = angleBetween(r * f.a, f.b);
    f.tilt.push_back(tilt);
    sum_sq += tilt * tilt;
    f.tilt_max = std::max(f.tilt_max, tilt);
    const Eigen::Matrix2d c = ub.transpose() * r * ua;
    const double theta = std::atan2(c(1, 0) - c(0, 1), c(0, 0) + c(1, 1));
    c_sum += std::cos(theta);
    s_sum += std::sin(theta);
    if (i == 0) {
      unwrapped = theta;
    } else {
      unwrapped += std::remainder(theta - previous, 2.0 * kPi);
    }
    previous = theta;
    lo = i == 0 ? unwrapped : std::min(lo, unwrapped);
    hi = i == 0 ? unwrapped : std::max(hi, unwrapped);
    f.spin.push_back(unwrapped);
  }
  const auto n = static_cast<double>(rotations.size());
  f.tilt_rms = std::sqrt(sum_sq / n);
  f.spin_range = hi - lo;
  f.resultant = std::hypot(c_sum, s_sum) / n;
  return f;
}

// Covariance of the axis [rad²] from the linearized model of the projected
// residuals: U_bᵀ(R_i a − b) ≈ C_i δa − δb + ε_i, C_i = U_bᵀ R_i U_a, with
// ε_i of per-axis variance σ² (the orientation noise about the axes ⊥ the
// shaft), σ² pooled from the residuals over 2n − 4 degrees of freedom. The
// covariance of δa is σ² S⁻¹ with S the Schur complement of δb in the
// information matrix, S = Σ C_iᵀC_i − (Σ C_i)ᵀ(Σ C_i)/n; with pure rotations
// C_i this is σ² I / (n (1 − ρ²)), ρ the resultant of the spin angles.
void axisCovariance(const std::vector<Eigen::Matrix3d>& rotations, const AxisFit& f, SpinResult& out) {
  const Eigen::Matrix<double, 3, 2> ua = tangentBasis(f.a);
  const Eigen::Matrix<double, 3, 2> ub = tangentBasis(f.b);
  Eigen::Matrix2d ctc = Eigen::Matrix2d::Zero();
  Eigen::Matrix2d c_sum = Eigen::Matrix2d::Zero();
  double rss = 0.0;
  for (const auto& r : rotations) {
    const Eigen::Matrix2d c = ub.transpose() * r * ua;
    ctc += c.transpose() * c;
    c_sum += c;
    rss += (ub.transpose() * (r * f.a)).squaredNorm();
  }
  const auto n = static_cast<double>(rotations.size());
  const double dof = std::max(1.0, 2.0 * n - 4.0);
  const double sigma2 = rss / dof;
  const Eigen::Matrix2d s = ctc - c_sum.transpose() * c_sum / n;
  const Eigen::Matrix2d cov2 = sigma2 * s.inverse();
  out.axis_covariance_rad2 = ua * cov2 * ua.transpose();
  out.orientation_noise_deg = std::sqrt(sigma2) / kDeg;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov2);
  out.axis_sd_deg = std::sqrt(std::max(0.0, eig.eigenvalues()(1))) / kDeg;
}

}  // namespace

SettingProblems SpinOptions::check() const {
  SettingProblems p;
  if (!(min_observable_deg > 0.0)) p.push_back({"min_observable_deg", "must be > 0"});
  if (!(min_spin_deg >= 0.0)) p.push_back({"min_spin_deg", "must be >= 0"});
  if (!(warn_spin_deg >= 0.0)) p.push_back({"warn_spin_deg", "must be >= 0"});
  if (!(max_tilt_rms_deg > 0.0)) p.push_back({"max_tilt_rms_deg", "must be > 0"});
  if (!(refuse_tilt_rms_deg >= max_tilt_rms_deg)) p.push_back({"refuse_tilt_rms_deg", "must be >= max_tilt_rms_deg"});
  if (!(max_tip_rms_mm > 0.0)) p.push_back({"max_tip_rms_mm", "must be > 0"});
  if (!(orthonormal_tolerance > 0.0 && orthonormal_tolerance < 0.5))
    p.push_back({"orthonormal_tolerance", "must be in (0, 0.5)"});
  return p;
}

Eigen::Matrix3d tipFrameRotation(const Eigen::Vector3d& axis) {
  const Eigen::Vector3d z = axis.normalized();
  // The sensor's x axis unless it lies within 20° of the shaft (either way).
  const Eigen::Vector3d ref =
      std::abs(z.x()) > std::cos(20.0 * kDeg) ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x = (ref - z * z.dot(ref)).normalized();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return r;
}

SpinResult calibrateSpin(const std::vector<PivotSample>& samples, const Eigen::Vector3d& tip_offset_mm,
                         const SpinOptions& options) {
  requireValid(options.check(), "spin calibration settings");
  SpinResult out;
  const std::size_t total = samples.size();
  out.samples_total = total;
  out.status.assign(total, PoseStatus::kOk);
  out.tilt_deg.assign(total, kNaN);
  out.spin_deg.assign(total, kNaN);
  const detail::UsablePoses poses =
      detail::usablePoses(samples, options.orthonormal_tolerance, out.status, out.samples_repeated);
  out.samples_used = poses.size();
  out.samples_invalid = total - poses.size() - out.samples_repeated;
  if (poses.size() < 3) {
    out.refusal = poses.size() == 0 && total == 0
                      ? "no poses to spin-calibrate"
                      : "only " + std::to_string(poses.size()) +
                            " usable poses; spin calibration needs at least 3 (20 or more are advised)";
    return out;
  }
  const bool has_tip = tip_offset_mm.squaredNorm() > 0.0;
  const AxisFit f = fitAxis(poses.rotations, has_tip ? tip_offset_mm : Eigen::Vector3d::Zero());
  for (std::size_t k = 0; k < poses.size(); ++k) {
    out.tilt_deg[poses.origin[k]] = f.tilt[k] / kDeg;
    out.spin_deg[poses.origin[k]] = f.spin[k] / kDeg;
  }
  out.axis_sensor = f.a;
  out.axis_tracker = f.b;
  out.tilt_rms_deg = f.tilt_rms / kDeg;
  out.tilt_max_deg = f.tilt_max / kDeg;
  out.spin_range_deg = f.spin_range / kDeg;
  out.spin_resultant = f.resultant;
  if (has_tip) {
    out.has_tip = true;
    out.axis_to_tip_offset_deg = angleBetween(f.a, tip_offset_mm) / kDeg;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < poses.size(); ++k) sum += poses.positions[k] + poses.rotations[k] * tip_offset_mm;
    out.tip_mean_mm = sum / static_cast<double>(poses.size());
    double ss = 0.0;
    for (std::size_t k = 0; k < poses.size(); ++k)
      ss += (poses.positions[k] + poses.rotations[k] * tip_offset_mm - out.tip_mean_mm).squaredNorm();
    out.tip_rms_mm = std::sqrt(ss / static_cast<double>(poses.size()));
  }

  // Refusals: the motion was not a spin about the shaft at all.
  if (out.tilt_rms_deg > options.refuse_tilt_rms_deg) {
    out.refusal = "the shaft tilted " + fixed(out.tilt_rms_deg, 1) +
                  "° RMS from its mean direction: these poses pivot, not spin; turn the pointer about its own "
                  "shaft with the tip in the divot, keeping the shaft still (or use --spin to find the spin in a "
                  "pivot recording)";
    return out;
  }
  if (out.spin_range_deg < options.min_observable_deg) {
    out.refusal = "the pointer turned only " + fixed(out.spin_range_deg, 1) +
                  "° about its shaft: the shaft's direction cannot be observed; turn it at least " +
                  fixed(options.min_spin_deg, 0) + "° (half a turn is best) with the tip in the divot";
    return out;
  }
  if (has_tip && out.axis_to_tip_offset_deg > 60.0 && out.axis_to_tip_offset_deg < 120.0) {
    out.refusal = "the poses turn about a sensor axis " + fixed(out.axis_to_tip_offset_deg, 0) +
                  "° from the tip offset: that is tilting about one axis (pivoting in a plane), not turning "
                  "about the shaft";
    return out;
  }
  axisCovariance(poses.rotations, f, out);
  out.solved = true;

  // Gates and warnings.
  if (out.spin_range_deg < options.min_spin_deg)
    out.gate_failures.push_back("spin range " + fixed(out.spin_range_deg, 0) + "° < " + fixed(options.min_spin_deg, 0) +
                                "°: turn the pointer further about its shaft");
  else if (out.spin_range_deg < options.warn_spin_deg)
    out.warnings.push_back("the pointer turned " + fixed(out.spin_range_deg, 0) +
                           "° about its shaft; about half a turn (180°) or more gives the best axis");
  if (out.tilt_rms_deg > options.max_tilt_rms_deg)
    out.gate_failures.push_back("the shaft wobbled " + fixed(out.tilt_rms_deg, 1) + "° RMS while spinning (gate " +
                                fixed(options.max_tilt_rms_deg, 1) + "°): keep the shaft still and turn it only");
  if (has_tip && out.tip_rms_mm > options.max_tip_rms_mm)
    out.gate_failures.push_back("the tip moved " + fixed(out.tip_rms_mm, 2) + " mm RMS while spinning (gate " +
                                fixed(options.max_tip_rms_mm, 2) +
                                " mm): the tip left the divot, or the tip offset is off across the shaft by about "
                                "that much");
  if (poses.size() < 20)
    out.warnings.push_back("only " + std::to_string(poses.size()) + " usable poses; 20 or more are advised");
  if (out.samples_repeated > 0)
    out.warnings.push_back(std::to_string(out.samples_repeated) +
                           " poses repeated the pose before them bit for bit and were left out");
  if (out.samples_invalid > 0)
    out.warnings.push_back(std::to_string(out.samples_invalid) + " frames had no usable pose");
  if (has_tip && out.axis_to_tip_offset_deg > 30.0 && out.axis_to_tip_offset_deg <= 60.0)
    out.warnings.push_back("the shaft is " + fixed(out.axis_to_tip_offset_deg, 0) +
                           "° from the tip offset: the sensor sits well off the shaft's line; check that the "
                           "motion was a turn about the shaft");
  return out;
}

SpinSegment findSpinSegment(const std::vector<PivotSample>& samples, const Eigen::Vector3d& tip_offset_mm,
                            const SpinOptions& options, double window_s) {
  requireValid(options.check(), "spin calibration settings");
  SpinSegment seg;
  std::vector<PoseStatus> status(samples.size(), PoseStatus::kOk);
  std::size_t repeated = 0;
  const detail::UsablePoses poses = detail::usablePoses(samples, options.orthonormal_tolerance, status, repeated);
  const std::size_t n = poses.size();
  // The window in samples, from the median frame interval.
  std::vector<double> dt;
  dt.reserve(n);
  for (std::size_t k = 1; k < n; ++k)
    dt.push_back(samples[poses.origin[k]].timestamp_s - samples[poses.origin[k - 1]].timestamp_s);
  double median_dt = 0.0;
  if (!dt.empty()) {
    std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
    median_dt = dt[dt.size() / 2];
  }
  std::size_t w = 20;
  if (std::isfinite(median_dt) && median_dt > 0.0 && window_s > 0.0)
    w = static_cast<std::size_t>(std::llround(window_s / median_dt));
  w = std::max<std::size_t>(w, 8);
  if (n < w) {
    seg.reason = "only " + std::to_string(n) + " usable poses: too few to look for a spin";
    return seg;
  }
  // Each window: does it turn about one sensor axis, and which?
  struct Window {
    std::size_t start = 0;
    bool spins = false;
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  };
  std::vector<Window> windows;
  const std::size_t step = std::max<std::size_t>(1, w / 2);
  for (std::size_t start = 0;; start += step) {
    if (start + w > n) start = n - w;  // the last window ends at the last pose
    const std::vector<Eigen::Matrix3d> rotations(poses.rotations.begin() + static_cast<std::ptrdiff_t>(start),
                                                 poses.rotations.begin() + static_cast<std::ptrdiff_t>(start + w));
    const AxisFit f = fitAxis(rotations, Eigen::Vector3d::Zero());
    Window win;
    win.start = start;
    win.axis = f.a;
    win.spins = f.tilt_rms <= options.max_tilt_rms_deg * kDeg && f.spin_range >= options.min_observable_deg * kDeg;
    // Over a short time any smooth motion turns about one axis; when
    // pivoting, that axis lies across the shaft. With a tip offset, an axis
    // more than 45° from its line is not a spin about the shaft.
    if (tip_offset_mm.squaredNorm() > 0.0 && std::abs(f.a.dot(tip_offset_mm.normalized())) < std::cos(kPi / 4.0))
      win.spins = false;
    windows.push_back(win);
    if (start + w >= n) break;
  }
  // The longest run of spinning windows about one axis.
  const double same_axis = std::cos(2.0 * options.max_tilt_rms_deg * kDeg);
  std::size_t best_first = 0;
  std::size_t best_last = 0;
  std::size_t best_windows = 0;
  for (std::size_t i = 0; i < windows.size();) {
    if (!windows[i].spins) {
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    while (j < windows.size() && windows[j].spins && std::abs(windows[j].axis.dot(windows[i].axis)) >= same_axis) ++j;
    const std::size_t first = windows[i].start;
    const std::size_t last = windows[j - 1].start + w - 1;
    if (best_windows == 0 || last - first > best_last - best_first) {
      best_first = first;
      best_last = last;
      best_windows = j - i;
    }
    i = j;
  }
  if (best_windows > 0) {
    // Grow the run pose by pose while a pose still turns about the run's
    // axis: the windows' edges fall up to half a window inside the spin.
    const std::vector<Eigen::Matrix3d> run(poses.rotations.begin() + static_cast<std::ptrdiff_t>(best_first),
                                           poses.rotations.begin() + static_cast<std::ptrdiff_t>(best_last + 1));
    const AxisFit f = fitAxis(run, Eigen::Vector3d::Zero());
    const double limit = std::max(3.0 * f.tilt_rms, 0.5 * kDeg);
    const auto turnsAbout = [&](std::size_t k) { return angleBetween(poses.rotations[k] * f.a, f.b) <= limit; };
    while (best_first > 0 && turnsAbout(best_first - 1)) --best_first;
    while (best_last + 1 < n && turnsAbout(best_last + 1)) ++best_last;
  }
  if (best_windows == 0) {
    seg.reason = "no stretch of about " + fixed(window_s, 1) + " s in which the pointer turns about one axis (" +
                 std::to_string(n) + " usable poses looked at)";
    return seg;
  }
  seg.found = true;
  seg.first = poses.origin[best_first];
  seg.last = poses.origin[best_last];
  seg.windows = best_windows;
  return seg;
}

}  // namespace pivotal::cal
