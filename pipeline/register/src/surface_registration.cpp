// Robust point-to-plane ICP of a sweep to a mesh (see surface_registration.h).
// Parameters of each Gauss-Newton step: a small rotation ω about the current
// weighted centroid c of the transformed sweep and a translation t, acting as
// q -> q + ω × (q - c) + t. The Jacobian of e_i is [((q_i - c) × n_i)ᵀ, n_iᵀ]
// with n_i the signed-distance gradient at the closest point (Low 2004,
// "Linear least-squares optimization for point-to-plane ICP").
#include "pivotal/register/surface_registration.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <utility>

#include "morton.h"
#include "pivotal/cal/numbers.h"
#include "surface_icp.h"

namespace pivotal::pipeline {

const char* toString(RobustKernel kernel) { return cal::nameIn(kRobustKernelNames, kernel); }

std::optional<RobustKernel> parseRobustKernel(std::string_view name) { return cal::valueIn(kRobustKernelNames, name); }

cal::SettingProblems SurfaceRegistrationSettings::check() const {
  cal::SettingProblems p;
  if (max_iterations < 1) p.push_back({"max_iterations", "must be at least 1"});
  if (!(min_rotation_change_deg >= 0.0)) p.push_back({"min_rotation_change_deg", "must be >= 0"});
  if (!(min_translation_change_mm >= 0.0)) p.push_back({"min_translation_change_mm", "must be >= 0"});
  if (!(tip_radius_mm >= 0.0) || !std::isfinite(tip_radius_mm))
    p.push_back({"tip_radius_mm", "must be finite and >= 0"});
  if (toString(kernel)[0] == '\0') p.push_back({"kernel", "must be tukey or huber"});
  if (!(kernel_width > 0.0)) p.push_back({"kernel_width", "must be > 0"});
  if (!(min_scale_mm > 0.0)) p.push_back({"min_scale_mm", "must be > 0"});
  if (!(anneal_start_mm >= 0.0)) p.push_back({"anneal_start_mm", "must be >= 0"});
  if (!(anneal_factor > 0.0 && anneal_factor < 1.0)) p.push_back({"anneal_factor", "must be in (0, 1)"});
  if (!(trim_fraction >= 0.0 && trim_fraction < 0.9)) p.push_back({"trim_fraction", "must be in [0, 0.9)"});
  if (levels.empty()) p.push_back({"levels", "must name at least one level"});
  for (const int n : levels)
    if (n < 0 || (n > 0 && n < 6)) {
      p.push_back({"levels", "must be 0 (all points) or at least 6 points each"});
      break;
    }
  if (!(landmark_sigma_mm > 0.0)) p.push_back({"landmark_sigma_mm", "must be > 0"});
  if (!(landmark_weight >= 0.0)) p.push_back({"landmark_weight", "must be >= 0"});
  if (!(weak_ratio > 0.0 && weak_ratio < 1.0)) p.push_back({"weak_ratio", "must be in (0, 1)"});
  return p;
}

namespace detail {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(
      std::min<double>(static_cast<double>(v.size() - 1), std::floor(q * static_cast<double>(v.size() - 1) + 0.5)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

}  // namespace

IcpState::IcpState(const MeshIndex& mesh, const std::vector<Eigen::Vector3d>& points,
                   const SurfaceRegistrationSettings& settings, const std::vector<LandmarkPair>& landmarks)
    : mesh_(mesh), points_(points), s_(settings), landmarks_(landmarks), open_(!mesh.closed()) {}

namespace {

// Puts r.track in the order of `subset`: a point that r.track_subset holds
// too keeps what was learnt of it (a finer level starts at the pose the
// coarser one ended at, so its points there are where they were), the
// others start with nothing.
void carryTrack(Residuals& r, const std::vector<std::size_t>& subset) {
  TrackedQueries carried;
  const std::size_t n = subset.size();
  carried.owner = r.track.owner;
  carried.point.assign(n, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  constexpr std::uint32_t kNoTriangle = std::numeric_limits<std::uint32_t>::max();
  carried.triangle.assign(n, kNoTriangle);
  carried.runner_up.assign(n, {kNoTriangle, kNoTriangle, kNoTriangle});
  carried.clearance.assign(n, 0.0);
  const TrackedQueries& old = r.track;
  if (old.point.size() == r.track_subset.size() && old.triangle.size() == r.track_subset.size() &&
      old.runner_up.size() == r.track_subset.size() && old.clearance.size() == r.track_subset.size()) {
    std::size_t top = 0;
    for (const std::size_t i : r.track_subset) top = std::max(top, i + 1);
    for (const std::size_t i : subset) top = std::max(top, i + 1);
    std::vector<std::size_t> at(top, std::numeric_limits<std::size_t>::max());
    for (std::size_t j = 0; j < r.track_subset.size(); ++j) at[r.track_subset[j]] = j;
    for (std::size_t j = 0; j < n; ++j) {
      const std::size_t k = at[subset[j]];
      if (k == std::numeric_limits<std::size_t>::max()) continue;
      carried.point[j] = old.point[k];
      carried.triangle[j] = old.triangle[k];
      carried.runner_up[j] = old.runner_up[k];
      carried.clearance[j] = old.clearance[k];
    }
  }
  r.track = std::move(carried);
  r.track_subset = subset;
}

}  // namespace

void IcpState::evaluate(const Eigen::Isometry3d& T, const std::vector<std::size_t>& subset,
                        const std::vector<double>* bounds, bool hints, Residuals& r, double scale_floor,
                        BatchOrder order, double track_spare_mm) const {
  r.query.resize(subset.size());
  for (std::size_t j = 0; j < subset.size(); ++j) r.query[j] = T * points_[subset[j]];
  static const std::vector<double> kNone;
  if (track_spare_mm >= 0.0) {
    if (r.track_subset != subset) carryTrack(r, subset);
    (void)mesh_.closestTracked(r.query, bounds ? *bounds : kNone, track_spare_mm, r.closest, r.track, s_.threads, order,
                               !hints);
  } else if (hints)
    mesh_.closestWithHints(r.query, bounds ? *bounds : kNone, r.closest, s_.threads, order);
  else
    mesh_.closest(r.query, bounds ? *bounds : kNone, r.closest, s_.threads, order);
  r.e.assign(subset.size(), std::numeric_limits<double>::quiet_NaN());
  r.w.assign(subset.size(), 0.0);
  std::vector<double> abs_e;
  abs_e.reserve(subset.size());
  for (std::size_t j = 0; j < subset.size(); ++j) {
    const ClosestPoint& c = r.closest[j];
    if (!c.found()) continue;
    r.e[j] = c.signed_distance - s_.tip_radius_mm;
    if (s_.reject_boundary && open_ && c.on_boundary) continue;
    abs_e.push_back(std::abs(r.e[j]));
  }
  r.candidates = abs_e.size();
  r.scale = std::max(s_.min_scale_mm, 1.4826 * quantile(abs_e, 0.5));
  r.kernel_scale = std::max(r.scale, scale_floor);
  // Trimming: the worst trim_fraction, but never a residual within 3 robust
  // scales (the Gaussian core stays whole, so the covariance below holds).
  const double trim = s_.trim_fraction > 0.0 && !abs_e.empty() && r.kernel_scale <= r.scale
                          ? std::max(quantile(abs_e, 1.0 - s_.trim_fraction), 3.0 * r.scale)
                          : std::numeric_limits<double>::infinity();
  const double width = s_.kernel_width * r.kernel_scale;
  const bool tukey = s_.kernel == RobustKernel::kTukey;
  for (std::size_t j = 0; j < subset.size(); ++j) {
    const ClosestPoint& c = r.closest[j];
    if (!c.found() || (s_.reject_boundary && open_ && c.on_boundary)) continue;
    const double a = std::abs(r.e[j]);
    if (a > trim) continue;
    if (tukey) {
      if (a < width) {
        const double u = a / width;
        r.w[j] = (1.0 - u * u) * (1.0 - u * u);
      }
    } else {
      r.w[j] = a <= width ? 1.0 : width / a;
    }
  }
}

Normal IcpState::normalEquations(const Residuals& r) const {
  Normal n;
  double wsum = 0.0;
  for (std::size_t j = 0; j < r.w.size(); ++j) {
    if (r.w[j] <= 0.0) continue;
    n.centroid += r.w[j] * r.query[j];
    wsum += r.w[j];
  }
  n.weight_sum = wsum;
  if (wsum > 0.0) n.centroid /= wsum;
  double r2 = 0.0;
  for (std::size_t j = 0; j < r.w.size(); ++j) {
    if (r.w[j] <= 0.0) continue;
    const Eigen::Vector3d& g = r.closest[j].gradient;
    const Eigen::Vector3d d = r.query[j] - n.centroid;
    Vec6 J;
    J << d.cross(g), g;
    n.H.noalias() += r.w[j] * J * J.transpose();
    n.b.noalias() += r.w[j] * r.e[j] * J;
    r2 += r.w[j] * d.squaredNorm();
    ++n.used;
  }
  n.radius = wsum > 0.0 ? std::sqrt(r2 / wsum) : 1.0;
  if (!(n.radius > 0.0)) n.radius = 1.0;
  return n;
}

void IcpState::landmarkTerms(const Eigen::Isometry3d& T, const Eigen::Vector3d& c, Mat6& H, Vec6& b) const {
  H.setZero();
  b.setZero();
  const double base = s_.landmark_weight / (s_.landmark_sigma_mm * s_.landmark_sigma_mm);
  for (const auto& l : landmarks_) {
    const Eigen::Vector3d q = T * l.reference_mm;
    const Eigen::Vector3d res = q - l.model_mm;
    Eigen::Matrix<double, 3, 6> J;
    J << -skew(q - c), Eigen::Matrix3d::Identity();  // d(ω × (q - c))/dω = -[q - c]x
    const double w = base * l.weight;
    H.noalias() += w * J.transpose() * J;
    b.noalias() += w * J.transpose() * res;
  }
}

Mat6 IcpState::inverse(const Mat6& H, double radius) {
  // Invert in normalised units (rotation scaled by the radius) with a floor on
  // the eigenvalues: unconstrained directions get a huge, finite variance.
  Vec6 s;
  s << radius, radius, radius, 1.0, 1.0, 1.0;
  const Mat6 hn = s.cwiseInverse().asDiagonal() * H * s.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Mat6> eig(hn);
  const double top = std::max(eig.eigenvalues()(5), 1e-300);
  Vec6 inv;
  for (int k = 0; k < 6; ++k) inv(k) = 1.0 / std::max(eig.eigenvalues()(k), 1e-12 * top);
  const Mat6 in = eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
  return s.cwiseInverse().asDiagonal() * in * s.cwiseInverse().asDiagonal();
}

Vec6 IcpState::solve(const Mat6& H, const Vec6& b, double radius) {
  // Truncated solve: directions without information do not move.
  Vec6 s;
  s << radius, radius, radius, 1.0, 1.0, 1.0;
  const Mat6 hn = s.cwiseInverse().asDiagonal() * H * s.cwiseInverse().asDiagonal();
  const Vec6 bn = s.cwiseInverse().asDiagonal() * b;
  const Eigen::SelfAdjointEigenSolver<Mat6> eig(hn);
  const double top = eig.eigenvalues()(5);
  Vec6 un = Vec6::Zero();
  if (!(top > 0.0)) return un;
  for (int k = 0; k < 6; ++k) {
    const double lambda = eig.eigenvalues()(k);
    if (lambda > 1e-9 * top) un -= eig.eigenvectors().col(k) * (eig.eigenvectors().col(k).dot(bn) / lambda);
  }
  return s.cwiseInverse().asDiagonal() * un;
}

LevelOutcome IcpState::runLevel(Eigen::Isometry3d& T, const std::vector<std::size_t>& subset, int max_iterations,
                                Residuals& r, double anneal_start_mm) const {
  LevelOutcome out;
  // A finer level's first search needs no more than a few kernel widths:
  // farther points get no weight anyway (they are found again at the end).
  const double first_bound = anneal_start_mm < s_.anneal_start_mm ? 2.0 * s_.kernel_width * anneal_start_mm
                                                                  : std::numeric_limits<double>::infinity();
  std::vector<double> bounds(subset.size(), first_bound);
  bool bounded = std::isfinite(first_bound);
  bool hints = false;  // the first bound is a limit, the later ones hints
  const double min_rot = s_.min_rotation_change_deg * kPi / 180.0;
  // A coarse level only starts the next one, whose estimate differs from its
  // own by about its standard error: it stops once a step is below a tenth
  // of that (δᵀ H δ < 0.1², H the information). The finest level keeps the
  // settings' absolute limits.
  const bool coarse = subset.size() < points_.size();
  constexpr double kCoarseStep2 = 0.01;
  bool settled = false;  // the pose stopped moving under the wide kernel: annealing is over
                         // Each search looks `spare` beyond its answers, so that the next search,
                         // after a step that moves the points by less than half of that, keeps
                         // most triangles without a search (MeshIndex::closestTracked): the step
                         // just taken moved the points by `spare`, and the next one usually moves
                         // them by far less. None while the steps are large against the data's
                         // scale (the coarse level's first steps): a wide spare costs more than it
                         // saves. A finer level's first search takes a quarter of the coarser
  // level's scale, about its pose's error; the points it shares with the
  // coarser level keep what that one learnt (carryTrack).
  double spare = r.scale > 0.0 ? 0.25 * r.scale : -1.0;
  for (int it = 0; it < max_iterations; ++it) {
    // Annealed kernel: wide at first so that a wrong early correspondence is
    // not locked in, narrowing geometrically to the data's robust scale, or
    // at once when the pose has settled under the wide kernel.
    const double floor = settled ? 0.0 : anneal_start_mm * std::pow(s_.anneal_factor, it);
    evaluate(T, subset, bounded ? &bounds : nullptr, hints, r, floor, BatchOrder::kAsGiven, spare);
    const bool annealed = r.kernel_scale <= r.scale;
    const Normal n = normalEquations(r);
    if (n.used < 6) {
      out.failed = true;
      return out;
    }
    const double var = r.scale * r.scale;
    Mat6 H = n.H / var;
    Vec6 b = n.b / var;
    if (!landmarks_.empty()) {
      Mat6 Hl;
      Vec6 bl;
      landmarkTerms(T, n.centroid, Hl, bl);
      H += Hl;
      b += bl;
    }
    const Vec6 delta = solve(H, b, n.radius);
    const Eigen::Vector3d w = delta.head<3>(), t = delta.tail<3>();
    const double angle = w.norm();
    // Converged: the step is below the limits, so it is not taken, and r
    // already holds the residuals at T (no search again for a step smaller
    // than the limits asked for).
    const bool small =
        (angle < min_rot && t.norm() < s_.min_translation_change_mm) || (coarse && delta.dot(H * delta) < kCoarseStep2);
    if (annealed && small) {
      out.converged = true;
      out.last_step_mm = std::sqrt(std::max(0.0, delta.dot(n.H * delta)) / std::max(n.weight_sum, 1e-300));
      return out;
    }
    const Eigen::Matrix3d R =
        angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    step.linear() = R;
    step.translation() = n.centroid - R * n.centroid + t;
    T = step * T;
    ++out.iterations;
    // How far the step moved the points along their normals (RMS, linearised:
    // δᵀ Σ w J Jᵀ δ / Σ w): sliding along a weak direction does not count.
    out.last_step_mm = std::sqrt(std::max(0.0, delta.dot(n.H * delta)) / std::max(n.weight_sum, 1e-300));
    // Hints for the next search: a point that moved by m is at most its
    // previous distance + m from the surface (plus float slack), so the
    // search rarely needs to look farther (when it does, it does).
    bounds.resize(subset.size());
    double extent_move = 0.0;  // how far the step moved the farthest weighted point [mm]
    for (std::size_t j = 0; j < subset.size(); ++j) {
      const double move = angle * (r.query[j] - n.centroid).norm() + t.norm();
      if (r.w[j] > 0.0) extent_move = std::max(extent_move, move);
      bounds[j] =
          r.closest[j].found() ? r.closest[j].distance + 1.01 * move + 1e-6 : std::numeric_limits<double>::infinity();
    }
    bounded = hints = true;
    spare = extent_move <= 0.5 * r.scale ? extent_move : -1.0;  // see above
    // Settled under the wide kernel: the step moved no point of the sweep by
    // 5% of the kernel's scale. Narrowing further step by step would only
    // re-weight the same correspondences; the kernel goes to the data's
    // scale at the next step (which then converges in a few).
    if (!annealed && extent_move < 0.05 * r.kernel_scale) settled = true;
  }
  evaluate(T, subset, bounded ? &bounds : nullptr, hints, r, 0.0, BatchOrder::kAsGiven, spare);
  return out;
}

std::vector<std::size_t> spreadSubset(std::size_t total, int count) {
  std::vector<std::size_t> out;
  if (count <= 0 || static_cast<std::size_t>(count) >= total) {
    out.resize(total);
    std::iota(out.begin(), out.end(), std::size_t{0});
    return out;
  }
  out.reserve(static_cast<std::size_t>(count));
  for (int j = 0; j < count; ++j)
    out.push_back(static_cast<std::size_t>(static_cast<double>(j) * static_cast<double>(total) / count));
  return out;
}

// See surface_icp.h.
void mortonOrder(const std::vector<Eigen::Vector3d>& points, std::vector<std::size_t>& subset) {
  (void)sortByMorton(points, subset, false);
}

}  // namespace detail

namespace {

// Puts the residuals of `subset` (in its order) back into input order 0..n-1.
void toInputOrder(const std::vector<std::size_t>& subset, detail::Residuals& r) {
  r.track = {};  // of no use after the levels
  r.track_subset.clear();
  detail::Residuals out = r;
  for (std::size_t j = 0; j < subset.size(); ++j) {
    out.query[subset[j]] = r.query[j];
    out.closest[subset[j]] = r.closest[j];
    out.e[subset[j]] = r.e[j];
    out.w[subset[j]] = r.w[j];
  }
  r = std::move(out);
}

void validate(const std::vector<Eigen::Vector3d>& points, const SurfaceRegistrationSettings& settings) {
  cal::requireValid(settings.check(), "surface registration");
  if (points.size() < 6)
    throw std::invalid_argument("surface registration: " + std::to_string(points.size()) +
                                " sweep points (at least 6 needed)");
}

}  // namespace

namespace {

using detail::Mat6;
using detail::Vec6;

// Where the coarse-to-fine levels left off: the size of the last level's
// subset and the subset itself (in Morton order); `hopeless` when a coarse
// level ended with residuals no finer level can rescue.
struct LevelsDone {
  std::size_t last_count = 0;
  std::vector<std::size_t> last_subset;
  bool hopeless = false;
};

std::string millimetres(double v) {
  char text[64];
  std::snprintf(text, sizeof text, v < 0.01 ? "%.2g mm" : v < 100.0 ? "%.2f mm" : "%.0f mm", v);
  return text;
}

std::string scaleFailure(double scale, double limit, const SurfaceRegistrationSettings& settings) {
  return "the residuals' robust scale is " + millimetres(scale) + ", far above the " + millimetres(limit) +
         " a sweep that touched the surface gives (2 x (anneal_start_mm " + millimetres(settings.anneal_start_mm) +
         " + tip radius " + millimetres(settings.tip_radius_mm) +
         ")): the sweep does not lie on this mesh (wrong mesh, wrong units, or not a sweep of it)";
}

// Runs the levels from T (updated in place); r holds the last level's residuals.
LevelsDone runLevels(const detail::IcpState& icp, const std::vector<Eigen::Vector3d>& points,
                     const SurfaceRegistrationSettings& settings, Eigen::Isometry3d& T, detail::Residuals& r,
                     SurfaceRegistrationResult& res) {
  LevelsDone done;
  bool converged = false, first_level = true;
  const double limit = maxResidualScaleMm(settings);
  for (const int level : settings.levels) {
    auto subset = detail::spreadSubset(points.size(), level);
    if (subset.size() == done.last_count) continue;  // the same level again
    // Work bound: a finer level costs more, and from residuals far above
    // what a sweep on the surface gives it cannot recover; stop here (10^6
    // points of noise then cost two coarse levels, not 40 full searches).
    if (!first_level && r.scale > limit) {
      done.hopeless = true;
      res.failure = scaleFailure(r.scale, limit, settings) + "; stopped after " + std::to_string(done.last_count) +
                    "-point level";
      converged = false;
      break;
    }
    done.last_count = subset.size();
    detail::mortonOrder(points, subset);
    // The first level anneals from anneal_start_mm, the finer ones from 4x
    // the scale the previous one ended with.
    const auto outcome =
        icp.runLevel(T, subset, settings.max_iterations, r,
                     first_level ? settings.anneal_start_mm : std::min(settings.anneal_start_mm, 4.0 * r.scale));
    first_level = false;
    res.iterations += outcome.iterations;
    res.last_step_mm = outcome.last_step_mm;
    converged = outcome.converged;
    done.last_subset = std::move(subset);
    if (outcome.failed) {
      res.warnings.push_back("fewer than 6 sweep points have a usable correspondence: registration stopped");
      converged = false;
      break;
    }
  }
  res.converged = converged;
  return done;
}

// The residuals of the whole sweep at the final transform, in input order.
void wholeSweepResiduals(const detail::IcpState& icp, const MeshIndex& mesh, std::size_t count,
                         const SurfaceRegistrationSettings& settings, const Eigen::Isometry3d& T,
                         const LevelsDone& levels, detail::Residuals& r) {
  const auto all = detail::spreadSubset(count, 0);
  if (levels.last_count != all.size()) {
    icp.evaluate(T, all, nullptr, false, r, 0.0, BatchOrder::kSpatial);  // input order
    return;
  }
  toInputOrder(levels.last_subset, r);
  // The finest level was the whole sweep, evaluated at T already: only the
  // points its bounded search did not reach need an unbounded one (they
  // keep weight 0: they lie beyond the kernel).
  for (std::size_t j = 0; j < all.size(); ++j) {
    if (r.closest[j].found()) continue;
    r.closest[j] = mesh.closest(r.query[j]);
    if (r.closest[j].found()) r.e[j] = r.closest[j].signed_distance - settings.tip_radius_mm;
  }
}

// Distance statistics over the inliers (non-zero weight).
void distanceStatistics(const detail::Residuals& r, std::size_t count, SurfaceRegistrationResult& res) {
  res.signed_distance_mm = r.e;
  res.inlier.assign(count, 0);
  res.robust_scale_mm = r.scale;
  std::vector<double> abs_e;
  double sum2 = 0.0, sum = 0.0, sum_signed = 0.0;
  for (std::size_t j = 0; j < count; ++j) {
    if (r.w[j] <= 0.0) continue;
    res.inlier[j] = 1;
    abs_e.push_back(std::abs(r.e[j]));
    sum2 += r.e[j] * r.e[j];
    sum += std::abs(r.e[j]);
    sum_signed += r.e[j];
  }
  res.points_used = abs_e.size();
  res.inlier_fraction = static_cast<double>(res.points_used) / static_cast<double>(count);
  if (!abs_e.empty()) {
    const auto n = static_cast<double>(abs_e.size());
    res.rms_mm = std::sqrt(sum2 / n);
    res.mean_mm = sum / n;
    res.signed_mean_mm = sum_signed / n;
    res.median_mm = detail::quantile(abs_e, 0.5);
    res.p95_mm = detail::quantile(abs_e, 0.95);
    res.max_mm = *std::max_element(abs_e.begin(), abs_e.end());
  }
}

// Correlated errors: tracker noise is correlated from frame to frame, and
// a mesh or calibration error is shared by neighbouring points, so the
// residuals of consecutive sweep points (input order, the digitizing
// order) are not independent, and σ² (Σ w J Jᵀ)⁻¹ would be optimistic. As
// for digitized landmarks (landmark_stats.cpp), the sweep's information
// is scaled by the effective fraction of independent points (1 − ρ)/(1 + ρ)
// (AR(1)), ρ the lag-1 autocorrelation of the weighted residuals √w e.
double lagOneAutocorrelation(const detail::Residuals& r, std::size_t count, std::size_t used) {
  double lag0 = 0.0, lag1 = 0.0;
  std::size_t pairs = 0;
  for (std::size_t j = 0; j < count; ++j) {
    if (r.w[j] <= 0.0) continue;
    lag0 += r.w[j] * r.e[j] * r.e[j];
    if (j + 1 < count && r.w[j + 1] > 0.0) {
      lag1 += std::sqrt(r.w[j] * r.w[j + 1]) * r.e[j] * r.e[j + 1];
      ++pairs;
    }
  }
  return lag0 > 0.0 && pairs > 0
             ? std::clamp((lag1 / static_cast<double>(pairs)) / (lag0 / static_cast<double>(used)), 0.0, 0.99)
             : 0.0;
}

// Covariance σ² (Σ w J Jᵀ)⁻¹ / f with σ the robust scale (1.4826·MAD,
// which is the noise σ for Gaussian residuals whatever the outliers) and
// f the fraction of independent points (lagOneAutocorrelation); joint:
// (f Σ w J Jᵀ / σ² + Σ J_lᵀ J_l / σ_l²)⁻¹. Directions without information
// get a huge (floored-eigenvalue) variance rather than infinity.
// Σ w J Jᵀ rather than Huber's sandwich (Σ ψ' J Jᵀ)⁻¹ (Σ ψ² J Jᵀ)
// (Σ ψ' J Jᵀ)⁻¹: for Gaussian noise and Tukey's 4.685 the two differ by
// 1/E[w] = 1.093 against E[ψ²]/E[ψ']² = 1.052, yet over 1000 seeded
// sweeps (test_surface_registration, PIVOTAL_TEST_SCALE=5) this one gives
// a mean NEES of 5.91 ± 0.11 for 6: the 4% is within what is measured.
// Also the weak directions of the sweep's own information.
void covarianceAndWeakDirections(const detail::IcpState& icp, const detail::Residuals& r, std::size_t count,
                                 const Eigen::Isometry3d& T, const std::vector<LandmarkPair>& landmarks,
                                 const SurfaceRegistrationSettings& settings, SurfaceRegistrationResult& res) {
  const detail::Normal ne = icp.normalEquations(r);
  res.centroid_model_mm = ne.centroid;
  if (ne.used < 6) return;
  const double var = r.scale * r.scale;
  const double rho = lagOneAutocorrelation(r, count, ne.used);
  const double independent = (1.0 - rho) / (1.0 + rho);
  res.residual_autocorrelation = rho;
  res.effective_points = independent * static_cast<double>(ne.used);
  Mat6 H = independent * ne.H / var;
  if (!landmarks.empty()) {
    Mat6 Hl;
    Vec6 bl;
    icp.landmarkTerms(T, ne.centroid, Hl, bl);
    H += Hl;
    for (int k = 0; k < 3; ++k) {
      res.landmark_share_rotation[k] = H(k, k) > 0.0 ? Hl(k, k) / H(k, k) : 0.0;
      res.landmark_share_translation[k] = H(k + 3, k + 3) > 0.0 ? Hl(k + 3, k + 3) / H(k + 3, k + 3) : 0.0;
    }
  }
  const double dof = static_cast<double>(ne.used) / std::max(1.0, static_cast<double>(ne.used) - 6.0);
  res.covariance_at_centroid = dof * detail::IcpState::inverse(H, ne.radius);
  // Re-express: change of the translation column = t_c + ω × (t - c).
  Mat6 A = Mat6::Identity();
  A.bottomLeftCorner<3, 3>() = -detail::skew(Eigen::Vector3d(T.translation() - ne.centroid));
  res.covariance = A * res.covariance_at_centroid * A.transpose();
  res.weak_directions = describeWeakDirections(ne.H / std::max(ne.weight_sum, 1e-300), ne.centroid, ne.radius,
                                               settings.weak_ratio, &res.information_eigenvalues);
}

// How far each paired landmark lies from its model counterpart at T.
void landmarkResiduals(const Eigen::Isometry3d& T, const std::vector<LandmarkPair>& landmarks,
                       SurfaceRegistrationResult& res) {
  for (const auto& l : landmarks) res.landmark_residual_mm.push_back((T * l.reference_mm - l.model_mm).norm());
  if (!landmarks.empty()) {
    double s2 = 0.0;
    for (const double d : res.landmark_residual_mm) s2 += d * d;
    res.landmark_rms_mm = std::sqrt(s2 / static_cast<double>(landmarks.size()));
  }
}

void surfaceWarnings(const SurfaceRegistrationSettings& settings, std::size_t landmark_count,
                     SurfaceRegistrationResult& res) {
  if (!res.converged && res.warnings.empty())
    res.warnings.push_back("surface registration did not converge in " + std::to_string(settings.max_iterations) +
                           " iterations on the finest level");
  if (res.inlier_fraction < 0.5)
    res.warnings.push_back("only " + std::to_string(static_cast<int>(std::lround(100.0 * res.inlier_fraction))) +
                           "% of the sweep points fit the surface: check the initial transform and the mesh");
  if (!res.weak_directions.empty()) {
    std::string w = "the sweep does not constrain all six degrees of freedom; weak: ";
    for (std::size_t k = 0; k < res.weak_directions.size(); ++k) w += (k ? "; " : "") + res.weak_directions[k];
    if (landmark_count < 3) w += " (digitize more of the surface, or add landmarks)";
    res.warnings.push_back(w);
  }
}

}  // namespace

double maxResidualScaleMm(const SurfaceRegistrationSettings& settings) {
  return 2.0 * (settings.anneal_start_mm + settings.tip_radius_mm);
}

SurfaceRegistrationResult registerSurface(const MeshIndex& mesh, const std::vector<Eigen::Vector3d>& points_reference,
                                          const Eigen::Matrix4d& initial, const SurfaceRegistrationSettings& settings,
                                          const std::vector<LandmarkPair>& landmarks) {
  validate(points_reference, settings);
  SurfaceRegistrationResult res;
  res.init = "given";
  const detail::IcpState icp(mesh, points_reference, settings, landmarks);
  Eigen::Isometry3d T(initial);
  detail::Residuals r;
  const LevelsDone levels = runLevels(icp, points_reference, settings, T, r, res);
  res.model_from_reference = T.matrix();
  if (levels.hopeless) {
    // The whole sweep is not searched: the statistics are the coarse level's.
    res.robust_scale_mm = r.scale;
    double sum2 = 0.0;
    for (std::size_t j = 0; j < r.w.size(); ++j)
      if (r.w[j] > 0.0) {
        ++res.points_used;
        sum2 += r.e[j] * r.e[j];
      }
    if (res.points_used > 0) res.rms_mm = std::sqrt(sum2 / static_cast<double>(res.points_used));
    res.inlier_fraction = r.w.empty() ? 0.0 : static_cast<double>(res.points_used) / static_cast<double>(r.w.size());
    return res;
  }
  // The whole sweep at the final transform: statistics, covariance, weak directions.
  const std::size_t count = points_reference.size();
  wholeSweepResiduals(icp, mesh, count, settings, T, levels, r);
  distanceStatistics(r, count, res);
  covarianceAndWeakDirections(icp, r, count, T, landmarks, settings, res);
  landmarkResiduals(T, landmarks, res);
  surfaceWarnings(settings, landmarks.size(), res);
  if (res.robust_scale_mm > maxResidualScaleMm(settings))
    res.failure = scaleFailure(res.robust_scale_mm, maxResidualScaleMm(settings), settings);
  else if (!res.converged && res.last_step_mm > std::max(0.01, res.robust_scale_mm))
    // Still moving the points across the surface by more than the residual
    // scale: not settled, not an answer. Steps below it are jitter at the
    // noise (robust weights switching at the edge of a patch, a patch
    // sliding along its weak directions, which are reported): a result,
    // with the warning that it did not converge.
    res.failure = "the ICP did not converge in " + std::to_string(settings.max_iterations) +
                  " iterations on the finest level: its last step still moved the points " +
                  millimetres(res.last_step_mm) + ", more than the residual scale " + millimetres(res.robust_scale_mm) +
                  " (raise --max-iterations, or start closer: landmarks or --init)";
  return res;
}

}  // namespace pivotal::pipeline
