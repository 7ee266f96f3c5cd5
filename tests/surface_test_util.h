#pragma once
// Sweeps with known truth for the surface registration tests: ball-tip
// centres from the session simulator (contact strokes and lift-offs) or
// sampled on analytic meshes, in the reference frame, with a seeded noise.

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "pivotal/io/mesh_io.h"
#include "pivotal/simulate/simulate_session.h"

namespace pivotal::test {

struct TruthSweep {
  std::vector<Eigen::Vector3d> points;  ///< reference frame [mm]
  std::vector<char> outlier;            ///< lift-off or off-mesh point
  Eigen::Isometry3d model_from_reference = Eigen::Isometry3d::Identity();
};

/// Contact frames of a simulated sweep session, with per-axis Gaussian noise
/// `sigma_mm`; `outlier_fraction` of the result are lift-off frames (then
/// random points around the mesh when lifts run short).
inline TruthSweep sessionSweep(const io::Mesh& mesh, double sigma_mm, double outlier_fraction, std::uint64_t seed,
                               double tip_radius_mm = 0.0, int strokes = 16) {
  pipeline::SessionSimOptions o;
  o.seed = seed;
  o.strokes = strokes;
  o.tip_radius_mm = tip_radius_mm;
  const auto sim = pipeline::simulateSweepSession(mesh, o);
  TruthSweep out;
  out.model_from_reference = o.model_from_reference;
  std::mt19937_64 rng(seed * 7919 + 17);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Vector3d> lifts;
  for (const auto& f : sim.frames) {
    if (f.phase == pipeline::SessionPhase::kContact) {
      const double nx = g(rng), ny = g(rng), nz = g(rng);
      out.points.push_back(f.tip_center_reference_mm + sigma_mm * Eigen::Vector3d(nx, ny, nz));
      out.outlier.push_back(0);
    } else if (f.phase == pipeline::SessionPhase::kLift) {
      lifts.push_back(f.tip_center_reference_mm);
    }
  }
  const auto clean = static_cast<double>(out.points.size());
  const auto wanted = static_cast<std::size_t>(std::lround(clean * outlier_fraction / (1.0 - outlier_fraction)));
  // Every other outlier is a lift-off frame (some of them still close to the
  // surface, as real ones), the rest random points in and around the mesh.
  const std::vector<Eigen::Vector3d>& far_lifts = lifts;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Vector3d lo = mesh.vertices.front(), hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const Eigen::Isometry3d reference_from_model = out.model_from_reference.inverse();
  for (std::size_t k = 0; k < wanted; ++k) {
    if (k < far_lifts.size() && k % 2 == 0) {
      out.points.push_back(far_lifts[(k * 7) % far_lifts.size()]);
    } else {
      const double a = u(rng), b = u(rng), c = u(rng);
      const Eigen::Vector3d m = 0.5 * (lo + hi) + 0.6 * (hi - lo).cwiseProduct(Eigen::Vector3d(a, b, c));
      out.points.push_back(reference_from_model * m);
    }
    out.outlier.push_back(1);
  }
  return out;
}

/// An open height-field patch z = height(x, y) over [0, size]², 2·n² triangles
/// wound with +z normals.
template <typename Height>
io::Mesh heightFieldMesh(int n, double size, Height height) {
  io::Mesh m;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      const double x = size * i / n, y = size * j / n;
      m.vertices.emplace_back(x, y, height(x, y));
    }
  auto id = [n](int i, int j) { return i * (n + 1) + j; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      m.triangles.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      m.triangles.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return m;
}

/// Rotation error [deg] and translation error [mm] of `estimate` against `truth`.
inline std::pair<double, double> transformError(const Eigen::Matrix4d& estimate, const Eigen::Isometry3d& truth) {
  const Eigen::Matrix3d dR = estimate.topLeftCorner<3, 3>() * truth.linear().transpose();
  const double angle = Eigen::AngleAxisd(dR).angle() * 180.0 / 3.14159265358979323846;
  return {angle, (estimate.topRightCorner<3, 1>() - truth.translation()).norm()};
}

/// Left-perturbation error vector [rotation vector rad; translation column mm].
inline Eigen::Matrix<double, 6, 1> errorVector(const Eigen::Matrix4d& estimate, const Eigen::Isometry3d& truth) {
  const Eigen::AngleAxisd aa(Eigen::Matrix3d(estimate.topLeftCorner<3, 3>() * truth.linear().transpose()));
  Eigen::Matrix<double, 6, 1> e;
  e << aa.angle() * aa.axis(), estimate.topRightCorner<3, 1>() - truth.translation();
  return e;
}

}  // namespace pivotal::test
