#pragma once
// Mesh geometry the session simulators need: outward normals, area-weighted
// surface samples and ray casts against a subset of triangles. Brute force
// over a pre-filtered subset: the simulator casts a few thousand rays on
// meshes of tens of thousands of triangles, far below where a BVH pays off.

#include <Eigen/Geometry>
#include <optional>
#include <random>
#include <vector>

#include "pivotal/io/mesh_io.h"

namespace pivotal::pipeline::detail {

struct SurfacePoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< outward (by the mesh's winding and signed volume)
  std::size_t triangle = 0;
};

class MeshGeometry {
 public:
  explicit MeshGeometry(const io::Mesh& mesh);

  /// Area-weighted random point on the surface.
  SurfacePoint sample(std::mt19937_64& rng) const;
  /// Outward normal at the mesh vertex nearest to `point` (area-weighted mean
  /// of the triangles around it).
  [[nodiscard]] Eigen::Vector3d normalNear(const Eigen::Vector3d& point) const;
  /// Triangles whose bounding box meets the box [lo, hi].
  [[nodiscard]] std::vector<std::size_t> trianglesIn(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const;
  /// Nearest hit of the ray origin + t·dir (t in (0, max_t]) among `candidates`;
  /// the normal faces the ray's origin.
  [[nodiscard]] std::optional<SurfacePoint> cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                                 double max_t, const std::vector<std::size_t>& candidates) const;
  [[nodiscard]] const Eigen::Vector3d& centroid() const { return centroid_; }

 private:
  const io::Mesh& mesh_;
  std::vector<Eigen::Vector3d> tri_normal_;  // unit, outward
  std::vector<Eigen::Vector3d> vertex_normal_;
  std::vector<double> cumulative_area_;
  Eigen::Vector3d centroid_ = Eigen::Vector3d::Zero();
};

}  // namespace pivotal::pipeline::detail
