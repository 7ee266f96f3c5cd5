// Which of the six rigid degrees of freedom a sweep leaves unconstrained, in
// words. The information matrix of point-to-plane ICP at the sweep's centroid
// is normalised so that rotations and translations compare in mm (a rotation
// by θ moves points by about radius·θ); its eigenvectors with small
// eigenvalues are the weak directions. A weak subspace mixes rotations and
// translations arbitrarily when it has more than one dimension (a cylinder
// allows both sliding along and turning about its axis), so it is split into
// pure translations first and rotations (screw axes) next.
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <string>

#include "pivotal/cal/numbers.h"
#include "pivotal/register/surface_registration.h"

namespace pivotal::pipeline {

namespace {

// "x", "y", "z" within 10 degrees of an axis (either sign), else the vector.
std::string axisName(Eigen::Vector3d d) {
  d.normalize();
  for (int k = 0; k < 3; ++k)
    if (std::abs(d[k]) > std::cos(10.0 * kPi / 180.0)) return std::string(1, static_cast<char>('x' + k));
  if (d[(std::abs(d.x()) >= std::abs(d.y()) && std::abs(d.x()) >= std::abs(d.z())) ? 0
        : std::abs(d.y()) >= std::abs(d.z())                                       ? 1
                                                                                   : 2] < 0.0)
    d = -d;
  return "(" + fixed(d, 2, ", ") + ")";
}

}  // namespace

std::vector<std::string> describeWeakDirections(const Eigen::Matrix<double, 6, 6>& information,
                                                const Eigen::Vector3d& centroid, double radius_mm, double weak_ratio,
                                                Eigen::Matrix<double, 6, 1>* eigenvalues) {
  std::vector<std::string> out;
  const double L = radius_mm > 0.0 ? radius_mm : 1.0;
  Eigen::Matrix<double, 6, 1> s;
  s << L, L, L, 1.0, 1.0, 1.0;
  // Parameters u = [L ω; t]: H_n = S⁻¹ H S⁻¹.
  const Eigen::Matrix<double, 6, 6> hn = s.cwiseInverse().asDiagonal() * information * s.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(hn);
  if (eigenvalues) *eigenvalues = eig.eigenvalues();
  const double top = eig.eigenvalues()(5);
  if (!(top > 0.0)) {
    out.emplace_back("every direction (no information)");
    return out;
  }
  int k = 0;
  while (k < 6 && eig.eigenvalues()(k) < weak_ratio * top) ++k;
  if (k == 0) return out;
  const Eigen::MatrixXd weak = eig.eigenvectors().leftCols(k);  // 6 x k, orthonormal
  // Combinations of the weak vectors with (almost) no rotation are pure translations.
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(weak.topRows(3), Eigen::ComputeFullV);
  const Eigen::MatrixXd mix = weak * svd.matrixV();  // columns ordered by rotation content, descending
  Eigen::VectorXd rot_content = Eigen::VectorXd::Zero(k);
  for (int j = 0; j < std::min(k, 3); ++j) rot_content(j) = svd.singularValues()(j);
  std::vector<Eigen::Vector3d> translations;
  std::vector<Eigen::Matrix<double, 6, 1>> rotations;
  for (int j = 0; j < k; ++j) {
    if (rot_content(j) < 0.3)
      translations.push_back(mix.col(j).tail<3>().normalized());
    else
      rotations.push_back(mix.col(j));
  }
  if (translations.size() == 1) {
    out.push_back("translation along " + axisName(translations[0]));
  } else if (translations.size() == 2) {
    out.push_back("translation in the plane perpendicular to " + axisName(translations[0].cross(translations[1])));
  } else if (translations.size() >= 3) {
    out.emplace_back("translation in every direction");
  }
  if (rotations.size() >= 3) {
    out.push_back("rotation about every axis through (" + fixed(centroid, 1, ", ") + ") mm");
    return out;
  }
  for (const auto& u : rotations) {
    const Eigen::Vector3d w = u.head<3>() / L;
    Eigen::Vector3d b = u.tail<3>();
    for (const auto& t : translations) b -= b.dot(t) * t;  // free anyway
    // Screw axis of the motion x -> x + w × (x - c) + b: through c + w × b / |w|².
    const Eigen::Vector3d through = centroid + w.cross(b) / w.squaredNorm();
    out.push_back("rotation about " + axisName(w) + " through (" + fixed(through, 1, ", ") + ") mm");
  }
  return out;
}

}  // namespace pivotal::pipeline
