#pragma once
// Scenes of the registration benchmarks: the procedural phantom, a noisy
// sweep over part of it in a known pose (reference frame), a dense sampling
// of the mesh with exact normals (the target cloud other libraries get), and
// the error measures every row reports. Eigen only: the Open3D translation
// unit includes it too.

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <random>
#include <utility>
#include <vector>

#include "pivotal/io/mesh_io.h"
#include "simulate_mesh.h"

namespace pivotal::bench {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Scene {
  io::Mesh mesh;
  std::vector<Eigen::Vector3d> sweep;                          ///< reference frame, noisy
  std::vector<Eigen::Vector3d> sweep_clean;                    ///< reference frame, on the surface
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();     ///< model_from_reference
  std::vector<Eigen::Vector3d> target_points, target_normals;  ///< model frame
};

/// Which part of the surface a sweep covers, by the point and its outward
/// normal (model frame).
using SideFilter = std::function<bool(const Eigen::Vector3d& point, const Eigen::Vector3d& normal)>;
inline bool upperSide(const Eigen::Vector3d&, const Eigen::Vector3d& n) { return n.z() > 0.2; }
inline bool wholeSurface(const Eigen::Vector3d&, const Eigen::Vector3d&) { return true; }

/// `sweep_points` on the side `keep` of the mesh with 0.1 mm noise per axis,
/// in the pose `truth`; `target_points` uniform over the whole mesh.
inline Scene makeScene(io::Mesh mesh, const Eigen::Isometry3d& truth, std::size_t sweep_points,
                       std::size_t target_points, std::uint64_t seed, const SideFilter& keep = upperSide,
                       double sigma_mm = 0.1) {
  Scene s;
  s.mesh = std::move(mesh);
  s.truth = truth;
  const pipeline::detail::MeshGeometry geo(s.mesh);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, sigma_mm);
  const Eigen::Isometry3d reference_from_model = s.truth.inverse();
  while (s.sweep.size() < sweep_points) {
    const auto p = geo.sample(rng);
    if (!keep(p.point, p.normal)) continue;
    const double nx = g(rng), ny = g(rng), nz = g(rng);
    s.sweep_clean.push_back(reference_from_model * p.point);
    s.sweep.push_back(reference_from_model * (p.point + Eigen::Vector3d(nx, ny, nz)));
  }
  for (std::size_t i = 0; i < target_points; ++i) {
    const auto p = geo.sample(rng);
    s.target_points.push_back(p.point);
    s.target_normals.push_back(p.normal);
  }
  return s;
}

/// The pose of the ICP benchmarks: about 46° and a tracker-like 950 mm away.
inline Eigen::Isometry3d benchPose() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(0.8, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(40.0, -25.0, -950.0);
  return t;
}

/// A rotation by `angle_deg` about a random axis and a shift of `shift_mm`
/// in a random direction (seeded).
inline Eigen::Isometry3d offset(double angle_deg, double shift_mm, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  const double ax = g(rng), ay = g(rng), az = g(rng), tx = g(rng), ty = g(rng), tz = g(rng);
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = Eigen::AngleAxisd(angle_deg * kDeg, Eigen::Vector3d(ax, ay, az).normalized()).toRotationMatrix();
  d.translation() = shift_mm * Eigen::Vector3d(tx, ty, tz).normalized();
  return d;
}

/// Rotation [deg] and translation at the sweep's centroid [mm] against the truth.
inline std::pair<double, double> errors(const Scene& s, const Eigen::Matrix4d& est) {
  const Eigen::Isometry3d e(est);
  const double rot = Eigen::AngleAxisd(e.linear() * s.truth.linear().transpose()).angle() / kDeg;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : s.sweep_clean) c += p;
  c /= static_cast<double>(s.sweep_clean.size());
  return {rot, (e * c - s.truth * c).norm()};
}

/// The success criterion of the success curves: 0.1° and 0.2 mm.
inline bool succeeded(const Scene& s, const Eigen::Matrix4d& est) {
  const auto [rot, tra] = errors(s, est);
  return rot < 0.1 && tra < 0.2;
}

}  // namespace pivotal::bench
