#pragma once
// Exact closest points on a triangle mesh: the correspondence search of the
// surface registration and every point-to-mesh distance pivotal reports.
// The answer is on the triangles (face, edge or vertex), never snapped to the
// nearest vertex. Two BVH libraries can answer, chosen at run time: Embree 3's
// rtcPointQuery (the default, and the fast one) and VTK's
// vtkStaticCellLocator (the fallback, and the only one in a build without
// Embree). Both sit behind a pimpl, so no Embree or VTK header reaches the
// users of this one, and both return the same exact closest points: the
// distance to each candidate triangle is pivotal's own double-precision test.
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
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/cal/names.h"
#include "pivotal/io/mesh_io.h"

namespace pivotal::pipeline {

struct ClosestPoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   ///< closest point on the surface [mm]
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< unit outward normal of its triangle
  /// Unit gradient of the signed distance at the query: (query - point) /
  /// distance, oriented by the sign; the pseudo-normal when distance is 0.
  Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
  double distance = std::numeric_limits<double>::infinity();         ///< unsigned [mm]
  double signed_distance = std::numeric_limits<double>::infinity();  ///< [mm], see the header comment
  std::int64_t triangle = -1;  ///< index into the mesh's triangles; -1 when nothing lies within the bound
  bool on_boundary = false;    ///< closest point on an open boundary edge or vertex
  [[nodiscard]] bool found() const { return triangle >= 0; }
};

/// The BVH library behind a MeshIndex.
enum class MeshIndexBackend {
  kEmbree,  ///< Embree 3, rtcPointQuery
  kVtk,     ///< VTK 9, vtkStaticCellLocator::FindClosestPointWithinRadius
};

/// The backends' names, as `--mesh-index` and the config's `mesh_index` spell them.
inline constexpr cal::EnumName<MeshIndexBackend> kMeshIndexBackendNames[] = {{MeshIndexBackend::kEmbree, "embree"},
                                                                             {MeshIndexBackend::kVtk, "vtk"}};
/// "embree" or "vtk".
const char* meshIndexBackendName(MeshIndexBackend backend);
/// The backend named `name` ("embree", "vtk"); nullopt for any other name.
std::optional<MeshIndexBackend> parseMeshIndexBackend(const std::string& name);
/// Whether this build has the backend (VTK always; Embree when CMake found it).
bool meshIndexBackendAvailable(MeshIndexBackend backend);

struct MeshIndexOptions {
  /// Which library builds and searches the BVH; nullopt: Embree when this
  /// build has it, else VTK.
  std::optional<MeshIndexBackend> backend;
};

/// The order a batch query answers its queries in (the answers come back in
/// the queries' order either way, and are the same).
enum class BatchOrder {
  /// Sorted by position first (a Morton curve) when the batch is large
  /// (4096 queries or more): the queries that share triangles are answered
  /// together, which on a large mesh saves most of the cache misses. A
  /// sweep in stroke order was answered about 1.3x faster so, random order
  /// about 2x (BENCHMARK.md, "Closest points").
  kSpatial,
  /// As given: for a caller whose queries are in a spatial order already
  /// (the surface registration sorts each level's points once).
  kAsGiven,
};

/// What MeshIndex::closestTracked keeps of a batch between two asks: each
/// query's point, its answer, the runner-ups, and how far every other
/// triangle was from it.
/// Filled and read by one index only (another index's, or one of another
/// size, counts as empty).
struct TrackedQueries {
  const void* owner = nullptr;
  std::vector<Eigen::Vector3d> point;   ///< where each query was when last answered
  std::vector<std::uint32_t> triangle;  ///< its answer, in the index's own numbering
  /// The nearest other triangles the search measured (up to 3; 0xffffffff: none).
  std::vector<std::array<std::uint32_t, 3>> runner_up;
  /// [mm] every triangle but the answer and its runner-ups was at least this far; 0: unknown
  std::vector<double> clearance;
};

class MeshIndex {
 public:
  /// Builds the BVH (copies what it needs; `mesh` may go away afterwards).
  /// Throws std::invalid_argument for a mesh without triangles or with
  /// indices out of range, or for a backend this build does not have.
  explicit MeshIndex(const io::Mesh& mesh, const MeshIndexOptions& options = {});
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
  /// `max_distance` empty: unbounded; else one bound per query, beyond which
  /// nothing is found.
  void closest(const std::vector<Eigen::Vector3d>& queries, const std::vector<double>& max_distance,
               std::vector<ClosestPoint>& out, int threads = 0, BatchOrder order = BatchOrder::kSpatial) const;

  /// Batch query with one search-radius hint per query (`hints` empty: none).
  /// The search first looks within the hint; when nothing lies there, it
  /// searches again unbounded. Every answer is therefore the closest point an
  /// unbounded query gives, and a hint that bounds the distance makes it
  /// cheap: a point that moved by m since its previous correspondence, d
  /// away, is at most d + m from the surface (what ICP knows). A NaN,
  /// negative or infinite hint means unbounded. Returns how many queries
  /// found nothing within their hint and were searched again.
  std::size_t closestWithHints(const std::vector<Eigen::Vector3d>& queries, const std::vector<double>& hints,
                               std::vector<ClosestPoint>& out, int threads = 0,
                               BatchOrder order = BatchOrder::kSpatial) const;

  /// closestWithHints for a batch asked again and again while its points
  /// move a little (the steps of an ICP); the answers are the same, bit for
  /// bit. `track` carries what the last ask learnt (empty at the first). A
  /// query measures its previous triangle and runner-ups again; when the
  /// nearest of them is nearer than any other triangle can have come (the
  /// clearance less how far the query moved), it is the answer, without a
  /// search. The others are searched, looking `spare_mm` beyond
  /// their nearest triangle, which gives them a clearance of up to that for
  /// the next ask: about twice the next motion is what makes the next ask
  /// cheap. Returns how many queries were searched. The VTK backend learns no
  /// clearance: it searches every query. `limits`: `hints` are limits, as
  /// `max_distance` of closest(), and the answers are those of closest().
  std::size_t closestTracked(const std::vector<Eigen::Vector3d>& queries, const std::vector<double>& hints,
                             double spare_mm, std::vector<ClosestPoint>& out, TrackedQueries& track, int threads = 0,
                             BatchOrder order = BatchOrder::kSpatial, bool limits = false) const;

  [[nodiscard]] std::size_t triangleCount() const;
  /// Every edge shared by exactly two triangles.
  [[nodiscard]] bool closed() const;
  /// Normals were flipped because the closed mesh winds inward.
  [[nodiscard]] bool flippedWinding() const;
  /// Triangle vertex positions [mm] and outward unit normal.
  [[nodiscard]] Eigen::Vector3d vertex(std::size_t triangle, int corner) const;
  [[nodiscard]] Eigen::Vector3d faceNormal(std::size_t triangle) const;
  [[nodiscard]] double triangleArea(std::size_t triangle) const;
  /// Which BVH library answers the queries.
  [[nodiscard]] MeshIndexBackend backend() const;

  struct Impl;  ///< defined in mesh_index.cpp only

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace pivotal::pipeline
