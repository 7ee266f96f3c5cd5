#pragma once
// Exact closest points on a triangle mesh: the correspondence search of the
// surface registration and every point-to-mesh distance pivotal reports.
// The answer is on the triangles (face, edge or vertex), never snapped to the
// nearest vertex. The BVH is Embree 3's (rtcPointQuery), hidden behind a pimpl
// so that no Embree header reaches the users of this one.
//
// Signed distance: positive on the side the surface normal points to,
// negative behind it. The sign comes from the angle-weighted pseudo-normal of
// the feature the closest point lies on (Bærentzen & Aanæs 2005: the face
// normal inside a face, the mean of the two face normals on an edge, the
// angle-weighted vertex normal at a vertex), which gives the correct inside /
// outside answer for a closed, consistently wound mesh. Normals point
// outward: when the closed mesh's signed volume is negative (inward winding)
// every normal is flipped. On an open mesh (a surface patch) there is no
// inside: the sign says which side of the patch, by its winding, and a point
// whose closest point lies on a boundary edge or vertex is flagged
// `on_boundary` (it lies beyond the patch, off the mesh).

#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "pivotal/io/mesh_io.h"

namespace pivotal::pipeline {

struct ClosestPoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   ///< closest point on the surface [mm]
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< unit outward normal of its triangle
  /// Unit gradient of the signed distance at the query: (query - point) /
  /// distance, oriented by the sign; the pseudo-normal when distance is 0.
  Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
  double distance = std::numeric_limits<double>::infinity();  ///< unsigned [mm]
  double signed_distance = std::numeric_limits<double>::infinity();  ///< [mm], see the header comment
  std::int64_t triangle = -1;  ///< index into the mesh's triangles; -1 when nothing lies within the bound
  bool on_boundary = false;    ///< closest point on an open boundary edge or vertex
  [[nodiscard]] bool found() const { return triangle >= 0; }
};

class MeshIndex {
 public:
  /// Builds the BVH (copies what it needs; `mesh` may go away afterwards).
  /// Throws std::invalid_argument for a mesh without triangles or with
  /// indices out of range.
  explicit MeshIndex(const io::Mesh& mesh);
  ~MeshIndex();
  MeshIndex(MeshIndex&&) noexcept;
  MeshIndex& operator=(MeshIndex&&) noexcept;
  MeshIndex(const MeshIndex&) = delete;
  MeshIndex& operator=(const MeshIndex&) = delete;

  /// Closest point to `query` within `max_distance` [mm] (not found beyond
  /// it; infinity: unbounded). A non-finite query is never found.
  [[nodiscard]] ClosestPoint closest(const Eigen::Vector3d& query,
                                     double max_distance = std::numeric_limits<double>::infinity()) const;

  /// Batch query, run in parallel over `threads` threads (0: all cores).
  /// `max_distance` empty: unbounded; else one bound per query (a bound from
  /// the previous correspondence makes the search cheap: a point that moved
  /// by m cannot be farther than its previous distance + m).
  void closest(const std::vector<Eigen::Vector3d>& queries, const std::vector<double>& max_distance,
               std::vector<ClosestPoint>& out, int threads = 0) const;

  [[nodiscard]] std::size_t triangleCount() const;
  /// Every edge shared by exactly two triangles.
  [[nodiscard]] bool closed() const;
  /// Normals were flipped because the closed mesh winds inward.
  [[nodiscard]] bool flippedWinding() const;
  /// Triangle vertex positions [mm] and outward unit normal.
  [[nodiscard]] Eigen::Vector3d vertex(std::size_t triangle, int corner) const;
  [[nodiscard]] Eigen::Vector3d faceNormal(std::size_t triangle) const;
  [[nodiscard]] double triangleArea(std::size_t triangle) const;
  /// Which BVH library answers the queries ("embree 3").
  static const char* backend();

  struct Impl;  ///< defined in mesh_index.cpp only

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace pivotal::pipeline
