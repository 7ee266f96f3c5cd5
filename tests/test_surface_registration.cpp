// Surface registration against known transforms: simulated sweeps (session
// simulator) over the procedural phantom and the real LegoPhantom.stl, and
// sampled sweeps over meshes built here (a plane, a cylinder) for the
// degenerate cases. Accuracy, robustness to lift-offs and off-mesh points,
// convergence basin, uncertainty consistency (NEES), tip radius, joint
// landmarks and the global start.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "pivotal/register/landmark_registration.h"
#include "pivotal/register/mesh_index.h"
#include "pivotal/register/surface_registration.h"
#include "surface_test_util.h"
#include "test_util.h"

namespace pivotal::pipeline {
namespace {

using test::errorVector;
using test::sessionSweep;
using test::transformError;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

const io::Mesh& phantom() {
  static const io::Mesh mesh = makePhantomMesh(60, 72);
  return mesh;
}
const MeshIndex& phantomIndex() {
  static const MeshIndex index(phantom());
  return index;
}

// The truth moved by `angle_deg` about a random axis and `shift_mm` in a random direction.
Eigen::Matrix4d perturbed(const Eigen::Isometry3d& truth, double angle_deg, double shift_mm, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  const double ax = g(rng), ay = g(rng), az = g(rng);
  const double tx = g(rng), ty = g(rng), tz = g(rng);
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = Eigen::AngleAxisd(angle_deg * kDeg, Eigen::Vector3d(ax, ay, az).normalized()).toRotationMatrix();
  d.translation() = shift_mm * Eigen::Vector3d(tx, ty, tz).normalized();
  // Rotate about the phantom's centre, as an initial guess would be off.
  const Eigen::Isometry3d about = Eigen::Translation3d(Eigen::Vector3d(0, 0, 0)) * d;
  return (about * truth).matrix();
}

io::Mesh planeMesh(int n, double size) {
  return test::heightFieldMesh(n, size, [](double, double) { return 0.0; });
}

io::Mesh cylinderMesh(double radius, double length, int segments, int rings) {
  io::Mesh m;
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double a = 2.0 * 3.14159265358979323846 * s / segments;
      m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), length * r / rings);
    }
  auto id = [segments](int r, int s) { return r * segments + (s % segments); };
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      m.triangles.emplace_back(id(r, s), id(r, s + 1), id(r + 1, s + 1));
      m.triangles.emplace_back(id(r, s), id(r + 1, s + 1), id(r + 1, s));
    }
  return m;
}

// A noisy sweep over the square [lo, hi]² of the plane z = 0, in the reference frame.
std::vector<Eigen::Vector3d> planarSweep(const Eigen::Isometry3d& truth, int count, double lo, double hi, double sigma,
                                         std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(lo, hi);
  std::normal_distribution<double> g(0.0, sigma);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < count; ++i) {
    const double x = u(rng), y = u(rng), nz = g(rng);
    pts.push_back(truth.inverse() * Eigen::Vector3d(x, y, nz));
  }
  return pts;
}

SurfaceRegistrationSettings defaults() { return {}; }

TEST(SurfaceRegistration, SettingsAreChecked) {
  SurfaceRegistrationSettings s;
  EXPECT_TRUE(s.check().empty());
  EXPECT_FALSE(pipeline::parseRobustKernel("cauchy").has_value());
  s.kernel = static_cast<pipeline::RobustKernel>(7);  // no such kernel
  EXPECT_NE(cal::describe(s.check()).find("kernel"), std::string::npos);
  s = {};
  s.levels = {3};
  EXPECT_FALSE(s.check().empty());
  s = {};
  s.tip_radius_mm = -1.0;
  EXPECT_FALSE(s.check().empty());
  EXPECT_THROW(registerSurface(phantomIndex(), {Eigen::Vector3d::Zero()}, Eigen::Matrix4d::Identity(), defaults()),
               std::invalid_argument);
}

TEST(SurfaceRegistration, NoisySweepOverPhantomIsAccurate) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const auto sweep = sessionSweep(phantom(), 0.1, 0.0, seed);
    std::mt19937_64 rng(seed);
    const auto r =
        registerSurface(phantomIndex(), sweep.points, perturbed(sweep.model_from_reference, 5.0, 5.0, rng), defaults());
    const auto [rot, tra] = transformError(r.model_from_reference, sweep.model_from_reference);
    EXPECT_TRUE(r.converged) << seed;
    EXPECT_LT(rot, 0.05) << seed;
    EXPECT_LT(tra, 0.1) << seed;
    // Residuals are the normal component of 0.1 mm isotropic noise.
    EXPECT_NEAR(r.rms_mm, 0.1, 0.03) << seed;
    EXPECT_GT(r.inlier_fraction, 0.85) << seed;
    EXPECT_LE(r.median_mm, r.p95_mm);
    EXPECT_LE(r.p95_mm, r.max_mm);
    EXPECT_LT(std::abs(r.signed_mean_mm), 0.02) << seed;
    EXPECT_TRUE(r.weak_directions.empty()) << r.weak_directions.front();
    EXPECT_EQ(r.signed_distance_mm.size(), sweep.points.size());
  }
}

// Issue 18, class 8: noise around the mesh is no sweep of it. It is refused
// from the coarse levels, so the work is bounded by their sizes, not the
// sweep's (10^6 points of noise took 217 s through every level before).
TEST(SurfaceRegistration, NoiseAroundTheMeshIsRefusedAfterTheCoarseLevels) {
  Eigen::Vector3d lo = phantom().vertices.front(), hi = lo;
  for (const Eigen::Vector3d& v : phantom().vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector3d> noise(static_cast<std::size_t>(test::scaled(200000, 20000)));
  for (Eigen::Vector3d& p : noise) p = lo + (hi - lo).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
  const SurfaceRegistrationSettings s = defaults();
  const auto r = registerSurface(phantomIndex(), noise, Eigen::Matrix4d::Identity(), s);
  EXPECT_GT(r.robust_scale_mm, maxResidualScaleMm(s));
  EXPECT_NE(r.failure.find("far above the 6.00 mm a sweep that touched the surface gives"), std::string::npos)
      << r.failure;
  EXPECT_NE(r.failure.find("stopped after 1000-point level"), std::string::npos) << r.failure;
  EXPECT_LE(r.iterations, s.max_iterations);  // the first level only
  std::printf("noise: robust scale %.1f mm, RMS %.1f mm, %d iterations\n", r.robust_scale_mm, r.rms_mm, r.iterations);
}

TEST(SurfaceRegistration, NotConvergingIsAFailure) {
  const auto sweep = sessionSweep(phantom(), 0.1, 0.0, 4);
  std::mt19937_64 rng(4);
  SurfaceRegistrationSettings s = defaults();
  s.max_iterations = 2;
  s.levels = {0};
  const auto r = registerSurface(phantomIndex(), sweep.points, perturbed(sweep.model_from_reference, 5.0, 5.0, rng), s);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.failure.find("did not converge in 2 iterations"), std::string::npos) << r.failure;
  std::printf("2 iterations: last step %.3f mm, robust scale %.3f mm\n", r.last_step_mm, r.robust_scale_mm);
  // Converged with the defaults: no failure.
  EXPECT_TRUE(
      registerSurface(phantomIndex(), sweep.points, sweep.model_from_reference.matrix(), defaults()).failure.empty());
}

TEST(SurfaceRegistration, InputOrderDoesNotMatter) {
  // The same sweep in stroke order and shuffled: the same transform (the
  // coarse levels take other points, so within the convergence steps), and
  // every per-point output follows its point.
  const auto sweep = sessionSweep(phantom(), 0.1, 0.1, 21);
  std::mt19937_64 rng(21);
  const Eigen::Matrix4d start = perturbed(sweep.model_from_reference, 5.0, 5.0, rng);
  std::vector<std::size_t> order(sweep.points.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<Eigen::Vector3d> shuffled;
  for (const std::size_t i : order) shuffled.push_back(sweep.points[i]);
  const auto a = registerSurface(phantomIndex(), sweep.points, start, defaults());
  const auto b = registerSurface(phantomIndex(), shuffled, start, defaults());
  ASSERT_TRUE(a.converged);
  ASSERT_TRUE(b.converged);
  const auto [rot, tra] = transformError(a.model_from_reference, Eigen::Isometry3d(b.model_from_reference));
  EXPECT_LT(rot, 1e-3);
  EXPECT_LT(tra, 1e-3);
  EXPECT_LE(std::abs(static_cast<long>(a.points_used) - static_cast<long>(b.points_used)),
            static_cast<long>(order.size() / 1000));  // a point at the trimming edge may flip
  ASSERT_EQ(b.signed_distance_mm.size(), order.size());
  std::size_t inlier_differs = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const double da = a.signed_distance_mm[order[k]], db = b.signed_distance_mm[k];
    if (std::isnan(da) || std::isnan(db)) {
      EXPECT_EQ(std::isnan(da), std::isnan(db)) << k;
      continue;
    }
    EXPECT_NEAR(da, db, 1e-3) << k;
    inlier_differs += a.inlier[order[k]] != b.inlier[k];
  }
  EXPECT_LE(inlier_differs, order.size() / 1000);  // a point at the trimming edge may flip
  // The residual autocorrelation is taken in input order: the shuffle breaks
  // the frame-to-frame correlation of the stroke order.
  EXPECT_LT(b.residual_autocorrelation, 0.05);
  EXPECT_LE(b.residual_autocorrelation, a.residual_autocorrelation);
}

TEST(SurfaceRegistration, RealLegoPhantom) {
  PIVOTAL_REQUIRE_SHARED("plus/LegoPhantom.stl");
  const io::Mesh mesh = io::readMesh((test::sharedData() / "plus/LegoPhantom.stl").string());
  const MeshIndex index(mesh);
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    const auto sweep = sessionSweep(mesh, 0.1, 0.0, seed, 0.0, 60);  // the bricks need wide coverage
    std::mt19937_64 rng(seed);
    const auto r =
        registerSurface(index, sweep.points, perturbed(sweep.model_from_reference, 5.0, 5.0, rng), defaults());
    const auto [rot, tra] = transformError(r.model_from_reference, sweep.model_from_reference);
    EXPECT_LT(rot, 0.05) << seed;
    EXPECT_LT(tra, 0.1) << seed;
  }
}

TEST(SurfaceRegistration, LiftOffsAndOffMeshPointsDoNotPull) {
  for (std::uint64_t seed = 11; seed <= 13; ++seed) {
    const auto clean = sessionSweep(phantom(), 0.1, 0.0, seed);
    const auto dirty = sessionSweep(phantom(), 0.1, 0.2, seed);  // the same clean points + 20% outliers
    std::mt19937_64 rng(seed);
    const Eigen::Matrix4d start = perturbed(clean.model_from_reference, 5.0, 5.0, rng);
    const auto rc = registerSurface(phantomIndex(), clean.points, start, defaults());
    const auto rd = registerSurface(phantomIndex(), dirty.points, start, defaults());
    const auto [rot_c, tra_c] = transformError(rc.model_from_reference, clean.model_from_reference);
    const auto [rot_d, tra_d] = transformError(rd.model_from_reference, dirty.model_from_reference);
    EXPECT_LE(rot_d, std::max(2.0 * rot_c, rot_c + 0.01)) << seed << " clean " << rot_c;
    EXPECT_LE(tra_d, std::max(2.0 * tra_c, tra_c + 0.02)) << seed << " clean " << tra_c;
    // Most outliers are rejected, most clean points kept.
    std::size_t out_used = 0, out_far = 0, in_used = 0, in_total = 0;
    for (std::size_t i = 0; i < dirty.points.size(); ++i) {
      const bool far = std::abs(rd.signed_distance_mm[i]) > 1.0;
      if (dirty.outlier[i]) {
        out_far += far;
        out_used += far && rd.inlier[i];
      } else {
        ++in_total;
        in_used += rd.inlier[i];
      }
    }
    EXPECT_EQ(out_used, 0u) << "outliers more than 1 mm off the surface kept";
    EXPECT_GT(out_far, 0u);
    EXPECT_GT(static_cast<double>(in_used), 0.85 * static_cast<double>(in_total));
  }
}

TEST(SurfaceRegistration, ConvergesFromStartsWithin15DegAnd15mm) {
  const int trials = test::scaled(40, 20);
  int ok = 0;
  for (int k = 0; k < trials; ++k) {
    const auto seed = static_cast<std::uint64_t>(100 + k);
    const auto sweep = sessionSweep(phantom(), 0.1, 0.1, seed);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double angle = 15.0 * u(rng);
    const double shift = 15.0 * u(rng);
    const auto r = registerSurface(phantomIndex(), sweep.points,
                                   perturbed(sweep.model_from_reference, angle, shift, rng), defaults());
    const auto [rot, tra] = transformError(r.model_from_reference, sweep.model_from_reference);
    ok += rot < 0.1 && tra < 0.2;
  }
  EXPECT_GE(ok, static_cast<int>(std::ceil(0.95 * trials))) << ok << " of " << trials;
}

TEST(SurfaceRegistration, LandmarkInitAlwaysConverges) {
  // Six landmarks at the phantom's extreme vertices along ±x, ±y, ±z,
  // digitized with 1 mm FLE (RMS 3D; several times a tracked pointer's),
  // registered by Umeyama; the ICP started there must succeed every time.
  std::vector<LabeledPoint> model;
  for (int axis = 0; axis < 3; ++axis)
    for (const double sign : {-1.0, 1.0}) {
      const auto it = std::max_element(
          phantom().vertices.begin(), phantom().vertices.end(),
          [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return sign * a[axis] < sign * b[axis]; });
      model.push_back({"L" + std::to_string(model.size() + 1), *it});
    }
  const int trials = test::scaled(30, 20);
  int ok = 0;
  for (int k = 0; k < trials; ++k) {
    const auto seed = static_cast<std::uint64_t>(700 + k);
    const auto sweep = sessionSweep(phantom(), 0.1, 0.1, seed);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0 / std::sqrt(3.0));
    std::vector<LabeledPoint> digitized = model;
    for (auto& p : digitized) {
      const double a = g(rng), b = g(rng), c = g(rng);
      p.position_mm = sweep.model_from_reference.inverse() * (p.position_mm + Eigen::Vector3d(a, b, c));
    }
    const auto lm = registerLandmarks(digitized, model);
    const auto r = registerSurface(phantomIndex(), sweep.points, lm.model_from_reference, defaults());
    const auto [rot, tra] = transformError(r.model_from_reference, sweep.model_from_reference);
    ok += rot < 0.1 && tra < 0.2;
  }
  EXPECT_EQ(ok, trials);
}

// NEES = εᵀ Σ⁻¹ ε of the reported covariance Σ over `trials` seeded sweeps
// (0.2 mm noise per axis, AR(1) from point to point with coefficient `rho`),
// and the per-axis mean z² = ε_i²/Σ_ii.
struct Nees {
  double mean = 0.0;
  Eigen::Matrix<double, 6, 1> z2 = Eigen::Matrix<double, 6, 1>::Zero();
  double autocorrelation = 0.0;  // mean reported ρ
  // Against the Cramér–Rao bound (independent noise only): the mean of
  // ωᵀ C⁻¹ ω over the sweeps, ω the rotation error and C the rotation block
  // of the bound σ² (Σ J Jᵀ)⁻¹ at the true pose (3 for an efficient
  // estimator); the RMS rotation error over the RMS the bound allows; and the
  // reported rotation variance (trace) over the bound's.
  double crb_z = 0.0;
  double crb_rms_ratio = 0.0;
  double reported_over_crb = 0.0;
};

// The Cramér–Rao bound of the pose from the sweep's true (noise-free) points
// in the reference frame, with noise of σ per axis: the information of each
// point is J Jᵀ / σ² with J = [(q − c) × n; n] at its true position q on the
// mesh (normal n), c the centroid, in the ICP's own parameters (a rotation ω
// about c, then a translation). The rotation block of its inverse is the
// bound on the rotation error ω whatever point the translation is taken at.
Eigen::Matrix3d rotationBound(const std::vector<Eigen::Vector3d>& clean_reference, const Eigen::Isometry3d& truth,
                              double sigma) {
  std::vector<Eigen::Vector3d> q(clean_reference.size());
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < q.size(); ++i) c += q[i] = truth * clean_reference[i];
  c /= static_cast<double>(q.size());
  Eigen::Matrix<double, 6, 6> info = Eigen::Matrix<double, 6, 6>::Zero();
  for (const Eigen::Vector3d& p : q) {
    const Eigen::Vector3d n = phantomIndex().closest(p).normal;
    Eigen::Matrix<double, 6, 1> J;
    J << (p - c).cross(n), n;
    info += J * J.transpose() / (sigma * sigma);
  }
  return info.inverse().topLeftCorner<3, 3>();
}
Nees neesOverSeeds(int trials, double rho) {
  Nees out;
  double bound_trace = 0.0;
  for (int k = 0; k < trials; ++k) {
    const auto seed = static_cast<std::uint64_t>(500 + k);
    auto sweep = sessionSweep(phantom(), 0.0, 0.0, seed);
    const Eigen::Matrix3d bound =
        rho == 0.0 ? rotationBound(sweep.points, sweep.model_from_reference, 0.2) : Eigen::Matrix3d::Identity();
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < sweep.points.size(); ++i) {
      const double a = g(rng), b = g(rng), c = g(rng);
      const Eigen::Vector3d fresh = 0.2 * Eigen::Vector3d(a, b, c);
      n = i == 0 ? fresh : Eigen::Vector3d(rho * n + std::sqrt(1.0 - rho * rho) * fresh);
      sweep.points[i] += n;
    }
    const auto r =
        registerSurface(phantomIndex(), sweep.points, perturbed(sweep.model_from_reference, 3.0, 3.0, rng), defaults());
    const auto e = errorVector(r.model_from_reference, sweep.model_from_reference);
    out.mean += e.dot(r.covariance.ldlt().solve(e));
    out.z2 += e.cwiseAbs2().cwiseQuotient(r.covariance.diagonal());
    out.autocorrelation += r.residual_autocorrelation;
    const Eigen::Vector3d w = e.head<3>();
    out.crb_z += w.dot(bound.ldlt().solve(w));
    out.crb_rms_ratio += w.squaredNorm();  // sums, made ratios below
    bound_trace += bound.trace();
    out.reported_over_crb += r.covariance.topLeftCorner<3, 3>().trace();
  }
  out.mean /= trials;
  out.z2 /= trials;
  out.autocorrelation /= trials;
  out.crb_z /= trials;
  out.crb_rms_ratio = std::sqrt(out.crb_rms_ratio / bound_trace);
  out.reported_over_crb /= bound_trace;
  if (rho == 0.0)
    std::printf(
        "%d sweeps against the Cramér–Rao bound: mean wᵀC⁻¹w %.2f (3 if efficient), RMS rotation error %.5f deg, "
        "bound %.5f deg, ratio %.3f; reported rotation variance over the bound's %.3f\n",
        trials, out.crb_z, std::sqrt(out.crb_rms_ratio * out.crb_rms_ratio * bound_trace / trials) / kDeg,
        std::sqrt(bound_trace / trials) / kDeg, out.crb_rms_ratio, out.reported_over_crb);
  std::printf(
      "rho %.2f, %d sweeps: mean NEES %.2f (6 expected), per-axis mean z² %.2f %.2f %.2f %.2f %.2f %.2f, "
      "mean reported autocorrelation %.2f\n",
      rho, trials, out.mean, out.z2(0), out.z2(1), out.z2(2), out.z2(3), out.z2(4), out.z2(5), out.autocorrelation);
  return out;
}

// Tolerances: with a right Σ, trials·(mean NEES) is χ² with 6·trials degrees
// of freedom and trials·(mean z²_i) χ² with trials, so the means have standard
// deviations √(12/trials) and √(2/trials) (200 trials: 0.24 and 0.10). Bands
// of 3.5 of those (two-sided, about 5·10⁻⁴ each), widened by a model
// allowance of 8%: the covariance uses the IRLS weights (4% pessimistic
// against the robust sandwich for Gaussian noise) and a ρ clamped at 0 (a
// few % pessimistic on independent noise); an AR(1) process seen through
// the residuals of a curved sweep is only approximately AR(1).
void expectConsistent(const Nees& n, int trials) {
  const double nees_band = 3.5 * std::sqrt(12.0 / trials) + 0.08 * 6.0;
  const double axis_band = 3.5 * std::sqrt(2.0 / trials) + 0.08;
  EXPECT_GT(n.mean, 6.0 - nees_band) << "covariance too pessimistic";
  EXPECT_LT(n.mean, 6.0 + nees_band) << "covariance too optimistic";
  for (int i = 0; i < 6; ++i) {
    EXPECT_GT(n.z2(i), 1.0 - axis_band) << "axis " << i;
    EXPECT_LT(n.z2(i), 1.0 + axis_band) << "axis " << i;
  }
}

TEST(SurfaceRegistration, ReportedUncertaintyMatchesActualError) {
  // Independent noise. 40 sweeps gave per-axis ratios 0.88–1.50: sampling,
  // not a bias (rotation about y and translation along x move together
  // through the lever arm to the reference origin, so they stray together);
  // 1000 sweeps (PIVOTAL_TEST_SCALE=5) give 0.94–1.01 and a mean NEES of 5.91.
  const int trials = test::scaled(200, 100);
  const Nees n = neesOverSeeds(trials, 0.0);
  expectConsistent(n, trials);
  EXPECT_LT(n.autocorrelation, 0.05);
  // The rotation error against its Cramér–Rao bound: trials·(mean ωᵀC⁻¹ω) is
  // χ² with 3·trials degrees of freedom for an efficient estimator, so the
  // mean is 3 with a standard deviation of √(6/trials) (200 trials: 0.17).
  // Tukey's 4.685 is 95% efficient for Gaussian noise (variance 1/0.95 of
  // the bound, mean 3.16); a band of 3.5 standard deviations around [3, 3.16]
  // and 8% for the model (the bound is at the true normals, which is
  // linearised, and the tangential noise of a curved sweep adds a little).
  const double band = 3.5 * std::sqrt(6.0 / trials) + 0.08 * 3.0;
  EXPECT_GT(n.crb_z, 3.0 - band) << "better than the Cramér–Rao bound: the bound or the error is wrong";
  EXPECT_LT(n.crb_z, 3.0 / 0.95 + band) << "less efficient than the robust kernel should be";
  // The reported rotation covariance is the bound, give or take the same.
  EXPECT_NEAR(n.reported_over_crb, 1.0, 0.15);
}

TEST(SurfaceRegistration, CorrelatedNoiseWidensTheUncertainty) {
  // Tracker noise correlated from frame to frame (AR(1), ρ = 0.8 at 40 Hz):
  // about 9x fewer independent points than points. Without the correction
  // the mean NEES is about 6·9.
  const int trials = test::scaled(100, 60);
  const Nees n = neesOverSeeds(trials, 0.8);
  expectConsistent(n, trials);
  EXPECT_NEAR(n.autocorrelation, 0.8, 0.1);
}

TEST(SurfaceRegistration, TipRadiusIsAccountedFor) {
  const double radius = 1.5;
  const auto sweep = sessionSweep(phantom(), 0.0, 0.0, 3, radius);
  std::mt19937_64 rng(3);
  const Eigen::Matrix4d start = perturbed(sweep.model_from_reference, 4.0, 4.0, rng);
  SurfaceRegistrationSettings s;
  s.tip_radius_mm = radius;
  const auto r = registerSurface(phantomIndex(), sweep.points, start, s);
  const auto [rot, tra] = transformError(r.model_from_reference, sweep.model_from_reference);
  EXPECT_LT(rot, 1e-3);
  EXPECT_LT(tra, 1e-3);
  EXPECT_LT(r.rms_mm, 1e-3);
  // Not exactly 0 everywhere: where the surface is concave, a ball centre
  // placed one radius along one face's normal is nearer to the next face.
  EXPECT_LT(r.max_mm, 0.02);
  EXPECT_LT(r.median_mm, 1e-4);
  // Ignoring the radius leaves the sweep outside the surface and the transform off.
  const auto ignored = registerSurface(phantomIndex(), sweep.points, start, defaults());
  const auto [rot_i, tra_i] = transformError(ignored.model_from_reference, sweep.model_from_reference);
  EXPECT_GT(ignored.signed_mean_mm, 0.5);
  EXPECT_GT(tra_i, 0.3);
  std::printf("tip radius ignored: signed mean %.3f mm, rms %.3f mm, error %.3f deg %.3f mm\n", ignored.signed_mean_mm,
              ignored.rms_mm, rot_i, tra_i);
}

TEST(SurfaceRegistration, PlanarSweepWarnsWhichDirectionsAreWeak) {
  const io::Mesh plane = planeMesh(40, 100.0);
  const MeshIndex index(plane);
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(10, -20, 30);
  std::mt19937_64 rng(4);
  const auto pts = planarSweep(truth, 800, 25.0, 75.0, 0.05, rng);
  const auto r = registerSurface(index, pts, perturbed(truth, 2.0, 2.0, rng), defaults());
  ASSERT_EQ(r.weak_directions.size(), 2u);
  EXPECT_EQ(r.weak_directions[0], "translation in the plane perpendicular to z");
  EXPECT_EQ(r.weak_directions[1].rfind("rotation about z through", 0), 0u) << r.weak_directions[1];
  bool warned = false;
  for (const auto& w : r.warnings) warned |= w.find("does not constrain") != std::string::npos;
  EXPECT_TRUE(warned);
  // The constrained directions still come out: the plane is z = 0.
  for (std::size_t i = 0; i < pts.size(); i += 50)
    EXPECT_NEAR((Eigen::Isometry3d(r.model_from_reference) * pts[i]).z(), (truth * pts[i]).z(), 0.05);
  // Unconstrained directions get a large reported uncertainty.
  EXPECT_GT(std::sqrt(r.covariance_at_centroid(2, 2)), 1.0);  // rotation about z [rad]
}

TEST(SurfaceRegistration, CylinderSweepWarnsAboutItsAxis) {
  const io::Mesh tube = cylinderMesh(25.0, 200.0, 96, 40);
  const MeshIndex index(tube);
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.linear() = Eigen::AngleAxisd(-0.5, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(-5, 40, 12);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> a(0.0, 3.0), z(60.0, 140.0);
  std::normal_distribution<double> g(0.0, 0.05);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 800; ++i) {
    const double t = a(rng), h = z(rng), dr = g(rng);
    pts.push_back(truth.inverse() * Eigen::Vector3d((25.0 + dr) * std::cos(t), (25.0 + dr) * std::sin(t), h));
  }
  const auto r = registerSurface(index, pts, perturbed(truth, 1.0, 1.0, rng), defaults());
  ASSERT_EQ(r.weak_directions.size(), 2u) << r.weak_directions.front();
  EXPECT_EQ(r.weak_directions[0], "translation along z");
  EXPECT_EQ(r.weak_directions[1].rfind("rotation about z through (", 0), 0u) << r.weak_directions[1];
  // The axis passes through x = y = 0.
  double x = 99.0, y = 99.0;
  ASSERT_EQ(std::sscanf(r.weak_directions[1].c_str(), "rotation about z through (%lf, %lf", &x, &y), 2);
  EXPECT_NEAR(x, 0.0, 0.5);
  EXPECT_NEAR(y, 0.0, 0.5);
}

TEST(SurfaceRegistration, JointLandmarksConstrainAPlanarSweep) {
  const io::Mesh plane = planeMesh(40, 100.0);
  const MeshIndex index(plane);
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(-1, 2, 0.5).normalized()).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(3, 2, 1);
  std::mt19937_64 rng(6);
  const auto pts = planarSweep(truth, 1500, 20.0, 80.0, 0.1, rng);
  std::normal_distribution<double> g(0.0, 0.1);
  std::vector<LandmarkPair> lms;
  const Eigen::Vector3d corners[3] = {{10, 10, 0}, {90, 15, 0}, {40, 90, 0}};
  for (int k = 0; k < 3; ++k) {
    const double ex = g(rng), ey = g(rng), ez = g(rng);
    lms.push_back({"L" + std::to_string(k + 1), truth.inverse() * (corners[k] + 3.0 * Eigen::Vector3d(ex, ey, ez)),
                   corners[k], 1.0});
  }
  SurfaceRegistrationSettings s;
  s.landmark_sigma_mm = 0.3;
  const auto r = registerSurface(index, pts, perturbed(truth, 3.0, 3.0, rng), s, lms);
  const auto [rot, tra] = transformError(r.model_from_reference, truth);
  EXPECT_LT(rot, 1.0);
  EXPECT_LT(tra, 2.0);
  ASSERT_EQ(r.landmark_residual_mm.size(), 3u);
  EXPECT_GT(r.landmark_rms_mm, 0.0);
  // The plane pins rotation about x and y and translation along z; the
  // landmarks give the rest: both contribute to both blocks.
  EXPECT_GT(r.landmark_share_translation.x(), 0.99);
  EXPECT_GT(r.landmark_share_translation.y(), 0.99);
  EXPECT_LT(r.landmark_share_translation.z(), 0.05);
  EXPECT_GT(r.landmark_share_rotation.z(), 0.99);
  EXPECT_LT(r.landmark_share_rotation.x(), 0.05);
  // The joint covariance is finite in every direction.
  EXPECT_LT(std::sqrt(r.covariance_at_centroid(2, 2)) / kDeg, 5.0);
}

TEST(SurfaceRegistration, GlobalStartOnAFullSweep) {
  // Points over the whole phantom, in an arbitrary pose: no initial guess.
  std::mt19937_64 rng(8);
  std::uniform_int_distribution<std::size_t> v(0, phantom().vertices.size() - 1);
  int ok = 0;
  const int trials = 4;
  for (int k = 0; k < trials; ++k) {
    Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
    std::normal_distribution<double> g(0.0, 1.0);
    const double ax = g(rng), ay = g(rng), az = g(rng);
    truth.linear() =
        Eigen::AngleAxisd(2.5 * (k + 1) / trials, Eigen::Vector3d(ax, ay, az).normalized()).toRotationMatrix();
    truth.translation() = Eigen::Vector3d(100.0 * k, -50, 20);
    std::vector<Eigen::Vector3d> pts;
    for (int i = 0; i < 1500; ++i) {
      const Eigen::Vector3d p = phantom().vertices[v(rng)];
      const double nx = g(rng), ny = g(rng), nz = g(rng);
      pts.push_back(truth.inverse() * (p + 0.1 * Eigen::Vector3d(nx, ny, nz)));
    }
    const auto r = registerSurfaceGlobal(phantomIndex(), phantom(), pts, defaults());
    const auto [rot, tra] = transformError(r.model_from_reference, truth);
    EXPECT_EQ(r.init, "global");
    ok += rot < 0.1 && tra < 0.2;
  }
  EXPECT_EQ(ok, trials);
}

TEST(SurfaceRegistration, GlobalStartWarnsOnASmallPatch) {
  // Vertices of the phantom (120 x 84 x 60 mm) in three regions: the whole
  // surface and the end beyond x = 30 mm, where the start is reliable, and a
  // 30 mm square of the top, where it is not (BENCHMARK.md, "Global start").
  const auto region = [](double x_min, double half, bool top) {
    std::vector<Eigen::Vector3d> pts;
    for (const auto& v : phantom().vertices)
      if (v.x() >= x_min && (half <= 0.0 || (std::abs(v.x()) < half && std::abs(v.y()) < half)) &&
          (!top || v.z() > 0.0))
        pts.push_back(v);
    return pts;
  };
  const auto patchWarning = [](const SurfaceRegistrationResult& r) {
    for (const auto& w : r.warnings)
      if (w.find("from a patch this small") != std::string::npos) return true;
    return false;
  };
  const auto whole = region(-1e9, 0.0, false), end = region(30.0, 0.0, false), patch = region(-1e9, 15.0, true);
  ASSERT_GT(patch.size(), 20u);
  EXPECT_FALSE(patchWarning(registerSurfaceGlobal(phantomIndex(), phantom(), whole, defaults())));
  EXPECT_FALSE(patchWarning(registerSurfaceGlobal(phantomIndex(), phantom(), end, defaults())));
  const auto r = registerSurfaceGlobal(phantomIndex(), phantom(), patch, defaults());
  EXPECT_TRUE(patchWarning(r));
  EXPECT_EQ(r.warnings.front().rfind("global initialisation: best of", 0), 0u);
}

}  // namespace
}  // namespace pivotal::pipeline
