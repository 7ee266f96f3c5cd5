// Global initialisation of the surface registration: principal axes of the
// sweep onto the principal axes of the mesh surface (area-weighted, exact
// second moments of the triangles), every proper rotation that maps axes to
// axes (4 sign choices, times 6 permutations when asked) as a candidate, each
// refined by a short ICP on a subset, scored by the RMS of its best residuals.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "pivotal/register/surface_registration.h"
#include "surface_icp.h"

namespace pivotal::pipeline {

namespace {

// Below this ratio of the sweep's to the mesh's spread along the longest
// axis, the global start warns that it is unreliable.
constexpr double kSmallPatchRatio = 0.4;

struct Moments {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // columns, ascending variance
  double longest_sd = 0.0;                             // standard deviation along the last axis [mm]
};

Moments fromCovariance(const Eigen::Vector3d& mean, const Eigen::Matrix3d& cov) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  return {mean, eig.eigenvectors(), std::sqrt(std::max(0.0, eig.eigenvalues()(2)))};
}

Moments pointMoments(const std::vector<Eigen::Vector3d>& pts) {
  Moments m;
  for (const auto& p : pts) m.mean += p;
  m.mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) c += (p - m.mean) * (p - m.mean).transpose();
  return fromCovariance(m.mean, c / static_cast<double>(pts.size()));
}

// Uniform density over each triangle: E[x] = (a+b+c)/3 and
// E[x xᵀ] = (a aᵀ + b bᵀ + c cᵀ + s sᵀ) / 12 with s = a + b + c.
Moments surfaceMoments(const io::Mesh& mesh) {
  Moments m;
  double area = 0.0;
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  const Eigen::Vector3d shift = mesh.vertices.front();  // de-meaned sums
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(t[0])] - shift;
    const Eigen::Vector3d b = mesh.vertices[static_cast<std::size_t>(t[1])] - shift;
    const Eigen::Vector3d c = mesh.vertices[static_cast<std::size_t>(t[2])] - shift;
    const double A = 0.5 * (b - a).cross(c - a).norm();
    const Eigen::Vector3d s = a + b + c;
    area += A;
    m.mean += A * s / 3.0;
    second += A * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose()) / 12.0;
  }
  if (!(area > 0.0)) throw std::invalid_argument("surface registration: the mesh has no area");
  m.mean /= area;
  const Eigen::Matrix3d cov = second / area - m.mean * m.mean.transpose();
  return fromCovariance(m.mean + shift, cov);
}

}  // namespace

SurfaceRegistrationResult registerSurfaceGlobal(const MeshIndex& index, const io::Mesh& mesh,
                                                const std::vector<Eigen::Vector3d>& points_reference,
                                                const SurfaceRegistrationSettings& settings,
                                                const GlobalInitSettings& global) {
  cal::requireValid(settings.check(), "surface registration");
  if (points_reference.size() < 6 || mesh.triangles.empty())
    throw std::invalid_argument("surface registration: too few sweep points or an empty mesh for a global start");
  const Moments sweep = pointMoments(points_reference);
  const Moments model = surfaceMoments(mesh);
  int perms[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
  const int nperm = global.permutations ? 6 : 1;

  SurfaceRegistrationSettings quick = settings;
  quick.min_rotation_change_deg = std::max(settings.min_rotation_change_deg, 0.01);
  quick.min_translation_change_mm = std::max(settings.min_translation_change_mm, 0.01);
  const detail::IcpState icp(index, points_reference, quick, {});
  auto subset = detail::spreadSubset(points_reference.size(), global.candidate_points);
  detail::mortonOrder(points_reference, subset);

  double best_score = std::numeric_limits<double>::infinity();
  Eigen::Isometry3d best = Eigen::Isometry3d::Identity();
  int candidates = 0;
  for (int p = 0; p < nperm; ++p)
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d D = Eigen::Matrix3d::Zero();
      for (int k = 0; k < 3; ++k) D(perms[p][k], k) = (signs >> k) & 1 ? -1.0 : 1.0;
      const Eigen::Matrix3d R = model.axes * D * sweep.axes.transpose();
      if (R.determinant() < 0.0) continue;  // reflections are not rigid
      ++candidates;
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = R;
      T.translation() = model.mean - R * sweep.mean;
      detail::Residuals r;
      const auto outcome = icp.runLevel(T, subset, global.candidate_iterations, r, quick.anneal_start_mm);
      if (outcome.failed) continue;
      std::vector<double> a;
      for (const double e : r.e)
        if (std::isfinite(e)) a.push_back(e * e);
      if (a.size() < 6) continue;
      const auto keep = static_cast<std::size_t>(std::max(6.0, global.score_fraction * static_cast<double>(a.size())));
      std::nth_element(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(std::min(keep, a.size()) - 1), a.end());
      double s = 0.0;
      for (std::size_t k = 0; k < std::min(keep, a.size()); ++k) s += a[k];
      const double score = std::sqrt(s / static_cast<double>(std::min(keep, a.size())));
      if (score < best_score) {
        best_score = score;
        best = T;
      }
    }
  SurfaceRegistrationResult res = registerSurface(index, points_reference, best.matrix(), settings);
  res.init = "global";
  res.warnings.insert(
      res.warnings.begin(),
      "global initialisation: best of " + std::to_string(candidates) +
          " principal-axis candidates; check the result (a symmetric model can fit in more than one pose)");
  // A patch's principal axes say little about the model's: on the
  // benchmark phantom (120 mm long) the start found 1 of 10 poses from a
  // 30 mm square patch, against 10 of 10 from one end of it (BENCHMARK.md,
  // "Global start"); the ratio there is about 0.25 against 0.5 and more.
  const double ratio = model.longest_sd > 0.0 ? sweep.longest_sd / model.longest_sd : 0.0;
  if (!(ratio >= kSmallPatchRatio)) {
    char what[512];
    std::snprintf(what, sizeof what,
                  "global initialisation: the sweep spreads %.1f mm along its longest axis against %.1f mm for "
                  "the mesh (standard deviations, ratio %.2f < %.2f): from a patch this small the principal-axis "
                  "start often lands in a wrong pose; start from landmarks or a given transform",
                  sweep.longest_sd, model.longest_sd, ratio, kSmallPatchRatio);
    res.warnings.insert(res.warnings.begin() + 1, what);
  }
  return res;
}

}  // namespace pivotal::pipeline
