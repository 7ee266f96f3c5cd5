#pragma once
// The BVH behind MeshIndex, one per library: Embree 3's rtcPointQuery
// (mesh_index_embree.cpp) and VTK's vtkStaticCellLocator (mesh_index_vtk.cpp).
// A search answers one question, the nearest triangle to a point within a
// radius, with the exact point on it from closestOnTriangle; MeshIndex adds
// the pseudo-normals, the signs and the bounded/hinted batch logic on top.
// No Embree or VTK header appears here.

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "pivotal/io/huge_pages.h"
#include "triangle_distance.h"

namespace pivotal::pipeline::detail {

/// The index's arrays: filled once, in huge pages when large.
template <class T>
using IndexVector = std::vector<T, io::detail::HugePageAllocator<T>>;

/// The mesh as the searches see it: vertices in double, shifted to the
/// bounding box centre (the float copies a BVH makes lose less so).
struct SearchMesh {
  IndexVector<Eigen::Vector3d> vertices;
  IndexVector<Eigen::Vector3i> triangles;
  /// Each triangle's corners again, inline: the per-candidate test reads one
  /// record instead of an index and then three vertices (two dependent cache
  /// misses per candidate on a large mesh).
  struct Corners {
    Eigen::Vector3d a, b, c;
    Eigen::Vector3d n;  ///< unit (b - a) x (c - a), zero for zero area, before any flip of the winding
  };
  IndexVector<Corners> corners;
  /// Length of the bounding box diagonal [mm]: the scale of float rounding.
  double extent = 1.0;
};

struct NearestTriangle {
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::uint32_t triangle = kNone;
  double d2 = std::numeric_limits<double>::infinity();  ///< squared distance to `hit.point`
  TriangleClosest hit;
  /// The runner-ups: the nearest other triangles the search measured, up to
  /// kRunnerUps of them, nearest first (kNone: none).
  static constexpr std::size_t kRunnerUps = 3;
  std::array<std::uint32_t, kRunnerUps> runner_up{kNone, kNone, kNone};
  /// [mm] Every triangle but this one and its runner-ups lies at least this
  /// far from the query (0: nothing known); see `spare`.
  double clearance = 0.0;
  [[nodiscard]] bool found() const { return triangle != kNone; }
};

class TriangleSearch {
 public:
  virtual ~TriangleSearch() = default;
  /// The nearest triangle to `q` (shifted frame) among those within `radius`
  /// (infinity: all). When the nearest triangle lies within `radius`, it is
  /// the answer (ties: either); when none does, the answer is not found or
  /// a triangle beyond `radius`, which the caller discards.
  /// `start` is a triangle the caller has already tested against `q` (its
  /// squared distance and point; none: not found), usually the answer of the
  /// previous query of a sweep: the answer is the nearer of it and what the
  /// search finds; a search may use it to bound its radius, or ignore it.
  /// `spare` [mm]: a search that can keeps looking `spare` beyond the best
  /// triangle so far, keeps the nearest others it measured as runner-ups,
  /// and sets the answer's clearance to the nearest of the rest it measured,
  /// or to what it did not look at (at most the best distance + spare, and
  /// at most `radius`); one that cannot leaves it 0.
  /// Safe to call from several threads at once.
  [[nodiscard]] virtual NearestTriangle nearest(const Eigen::Vector3d& q, double radius, const NearestTriangle& start,
                                                double spare) const = 0;
};

/// Exact point-triangle test against one triangle of `mesh`.
inline TriangleClosest closestOn(const SearchMesh& mesh, std::uint32_t triangle, const Eigen::Vector3d& q) {
  const SearchMesh::Corners& t = mesh.corners[triangle];
  return closestOnTriangle(q, t.a, t.b, t.c, t.n);
}

/// Build the search over `mesh`, which must outlive it. Throw
/// std::runtime_error when the library fails. makeEmbreeSearch exists only
/// in a build with Embree (PIVOTAL_HAVE_EMBREE).
std::unique_ptr<TriangleSearch> makeEmbreeSearch(const SearchMesh& mesh);
std::unique_ptr<TriangleSearch> makeVtkSearch(const SearchMesh& mesh);

}  // namespace pivotal::pipeline::detail
