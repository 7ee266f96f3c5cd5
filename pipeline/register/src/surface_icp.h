#pragma once
// The pieces of the robust point-to-plane ICP that registerSurface and the
// global initialisation share: correspondences and robust weights on a
// subset of the sweep, the 6x6 normal equations, one coarse-to-fine level.

#include <Eigen/Geometry>
#include <vector>

#include "pivotal/register/mesh_index.h"
#include "pivotal/register/surface_registration.h"

namespace pivotal::pipeline::detail {

struct Residuals {
  std::vector<Eigen::Vector3d> query;  ///< transformed subset points (model frame)
  std::vector<ClosestPoint> closest;
  std::vector<double> e;      ///< signed distance - tip radius (NaN: no correspondence)
  std::vector<double> w;      ///< robust weight (0: not used)
  double scale = 0.0;         ///< robust scale [mm]
  double kernel_scale = 0.0;  ///< scale the weights used: the robust scale or the annealing floor
  std::size_t candidates = 0;
  /// What the hinted searches of a level learnt for the next one
  /// (MeshIndex::closestTracked).
  TrackedQueries track;
  std::vector<std::size_t> track_subset;  ///< the sweep points `track` is of, in its order
};

struct Normal {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();  ///< Σ w J Jᵀ
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();  ///< Σ w e J
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();                   ///< weighted, model frame
  double radius = 1.0;  ///< weighted RMS distance from the centroid [mm]
  double weight_sum = 0.0;
  std::size_t used = 0;
};

struct LevelOutcome {
  int iterations = 0;
  bool converged = false;
  bool failed = false;  ///< fewer than 6 usable correspondences
  /// How far the last step moved the points along their surface normals
  /// (RMS over the weighted points, linearised) [mm].
  double last_step_mm = 0.0;
};

class IcpState {
 public:
  IcpState(const MeshIndex& mesh, const std::vector<Eigen::Vector3d>& points,
           const SurfaceRegistrationSettings& settings, const std::vector<LandmarkPair>& landmarks);

  /// Correspondences, residuals and weights of `subset` under T. `bounds`
  /// (one per subset point; null: unbounded) are limits beyond which nothing
  /// is found, or with `hints` where each search starts (MeshIndex::
  /// closestWithHints: the answer is the closest point either way). `order`:
  /// the levels' subsets are in Morton order already (mortonOrder); any other
  /// subset lets the mesh index sort its queries. `track_spare_mm` >= 0
  /// (with `hints`): ask through r.track (MeshIndex::closestTracked) with
  /// that spare.
  void evaluate(const Eigen::Isometry3d& T, const std::vector<std::size_t>& subset, const std::vector<double>* bounds,
                bool hints, Residuals& r, double scale_floor = 0.0, BatchOrder order = BatchOrder::kAsGiven,
                double track_spare_mm = -1.0) const;
  [[nodiscard]] Normal normalEquations(const Residuals& r) const;
  void landmarkTerms(const Eigen::Isometry3d& T, const Eigen::Vector3d& c, Eigen::Matrix<double, 6, 6>& H,
                     Eigen::Matrix<double, 6, 1>& b) const;
  /// Gauss-Newton steps on `subset` from T (updated); r holds the residuals at the end.
  LevelOutcome runLevel(Eigen::Isometry3d& T, const std::vector<std::size_t>& subset, int max_iterations, Residuals& r,
                        double anneal_start_mm) const;

  static Eigen::Matrix<double, 6, 6> inverse(const Eigen::Matrix<double, 6, 6>& H, double radius);
  static Eigen::Matrix<double, 6, 1> solve(const Eigen::Matrix<double, 6, 6>& H, const Eigen::Matrix<double, 6, 1>& b,
                                           double radius);

 private:
  const MeshIndex& mesh_;
  const std::vector<Eigen::Vector3d>& points_;
  const SurfaceRegistrationSettings& s_;
  std::vector<LandmarkPair> landmarks_;  // a copy: callers may pass a temporary
  bool open_;
};

/// `count` indices spread evenly over 0..total-1 (all of them for 0 or count >= total).
std::vector<std::size_t> spreadSubset(std::size_t total, int count);

/// Reorders `subset` by the Morton code of its points (a Z-order curve
/// through their bounding box). A level searches its points in this order,
/// so consecutive queries meet the same triangles and read them from cache:
/// a cloud in arbitrary order (resampled, merged, or simulated at random)
/// otherwise costs a cache miss per candidate triangle, and the ICP on the
/// 20k-point benchmark sweep ran ~1.3x slower. Only the order of the sums
/// changes: the set of points and every answer are the same.
void mortonOrder(const std::vector<Eigen::Vector3d>& points, std::vector<std::size_t>& subset);

}  // namespace pivotal::pipeline::detail
