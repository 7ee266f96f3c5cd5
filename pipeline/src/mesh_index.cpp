// The mesh index's core: geometry, topology and pseudo-normals, the signed
// answer, and the bounded / hinted batch queries; the BVH search itself is a
// backend (mesh_index_search.h).
#include "pivotal/pipeline/mesh_index.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <string>

#include "mesh_index_search.h"
#include "triangle_distance.h"

namespace pivotal::pipeline {

using detail::NearestTriangle;
using detail::TriangleFeature;

struct MeshIndex::Impl {
  // Geometry in double, shifted by `origin` (the bounding box centre), in
  // the internal order (see spatialOrder); every per-triangle array below
  // follows it.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  detail::SearchMesh mesh;
  std::vector<std::uint32_t> original_triangle;  // internal -> the caller's index
  std::vector<std::uint32_t> internal_triangle;  // the caller's index -> internal
  std::vector<Eigen::Vector3d> face_normal;  // unit, outward
  std::vector<double> face_area;
  std::vector<Eigen::Vector3d> vertex_normal;  // angle-weighted pseudo-normal
  std::vector<char> vertex_on_boundary;
  std::vector<Eigen::Vector3d> edge_normal;  // per triangle and edge (AB, BC, CA): 3 per triangle
  std::vector<char> edge_on_boundary;        // same layout
  bool closed = true;
  bool flipped = false;
  MeshIndexBackend backend = MeshIndexBackend::kEmbree;
  std::unique_ptr<detail::TriangleSearch> search;  // reads `mesh`, declared after it
};

namespace {

ClosestPoint finish(const MeshIndex::Impl& impl, const Eigen::Vector3d& query, const NearestTriangle& s) {
  ClosestPoint out;
  const std::size_t t = s.triangle;
  out.triangle = static_cast<std::int64_t>(impl.original_triangle[t]);
  out.point = s.hit.point + impl.origin;
  out.normal = impl.face_normal[t];
  out.distance = std::sqrt(s.d2);
  Eigen::Vector3d pseudo = out.normal;
  const auto& tri = impl.mesh.triangles[t];
  switch (s.hit.feature) {
    case TriangleFeature::kFace:
      break;
    case TriangleFeature::kEdgeAB:
    case TriangleFeature::kEdgeBC:
    case TriangleFeature::kEdgeCA: {
      const std::size_t e = 3 * t + (s.hit.feature == TriangleFeature::kEdgeAB   ? 0
                                     : s.hit.feature == TriangleFeature::kEdgeBC ? 1
                                                                                 : 2);
      pseudo = impl.edge_normal[e];
      out.on_boundary = impl.edge_on_boundary[e] != 0;
      break;
    }
    case TriangleFeature::kVertexA:
    case TriangleFeature::kVertexB:
    case TriangleFeature::kVertexC: {
      const int k = s.hit.feature == TriangleFeature::kVertexA ? 0 : s.hit.feature == TriangleFeature::kVertexB ? 1 : 2;
      const auto v = static_cast<std::size_t>(tri[k]);
      pseudo = impl.vertex_normal[v];
      out.on_boundary = impl.vertex_on_boundary[v] != 0;
      break;
    }
  }
  const Eigen::Vector3d diff = query - s.hit.point;
  if (s.hit.feature == TriangleFeature::kFace) {
    // Inside the face the signed distance is n·(query - point) and its gradient n.
    out.signed_distance = out.normal.dot(diff);
    out.gradient = out.normal;
  } else if (out.distance > 0.0) {
    const double side = diff.dot(pseudo) >= 0.0 ? 1.0 : -1.0;
    out.signed_distance = side * out.distance;
    out.gradient = side * diff / out.distance;
  } else {
    out.signed_distance = 0.0;
    out.gradient = pseudo.normalized();
  }
  return out;
}

enum class Radius { kLimit, kHint };

// One query. kLimit: nothing beyond `radius` is found. kHint: `radius` is
// where to look first; found nothing there, look everywhere. `retried`
// counts the second searches.
ClosestPoint queryOne(const MeshIndex::Impl& impl, const Eigen::Vector3d& query, double radius, Radius use,
                      std::size_t* retried = nullptr) {
  if (!query.allFinite()) return {};
  if (use == Radius::kHint && !(radius >= 0.0)) radius = std::numeric_limits<double>::infinity();
  if (std::isnan(radius) || radius < 0.0) return {};
  const Eigen::Vector3d q = query - impl.origin;
  NearestTriangle n = impl.search->nearest(q, radius);
  // The search guarantees its answer only within the radius (a triangle it
  // met beyond it need not be the nearest one).
  if (n.found() && std::sqrt(n.d2) <= radius) return finish(impl, q, n);
  if (use == Radius::kLimit || !std::isfinite(radius)) return {};
  if (retried) ++*retried;
  n = impl.search->nearest(q, std::numeric_limits<double>::infinity());
  return n.found() ? finish(impl, q, n) : ClosestPoint{};
}

void runBatch(const MeshIndex::Impl& impl, const std::vector<Eigen::Vector3d>& queries,
              const std::vector<double>& radius, Radius use, std::vector<ClosestPoint>& out, int threads,
              std::atomic<std::size_t>& retried) {
  if (!radius.empty() && radius.size() != queries.size())
    throw std::invalid_argument("mesh index: " + std::to_string(radius.size()) + (use == Radius::kHint ? " hints" : " bounds") +
                                " for " + std::to_string(queries.size()) + " queries");
  out.resize(queries.size());
  const auto run = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, queries.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        std::size_t again = 0;
                        for (std::size_t i = r.begin(); i != r.end(); ++i)
                          out[i] = queryOne(impl, queries[i],
                                            radius.empty() ? std::numeric_limits<double>::infinity() : radius[i], use,
                                            &again);
                        if (again) retried += again;
                      });
  };
  if (threads <= 0) {
    run();
  } else {
    tbb::task_arena arena(threads);
    arena.execute(run);
  }
}

// Spreads the low 21 bits of x to every third bit (for a 63-bit Morton code).
std::uint64_t spreadBits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

// The internal order: triangles sorted by the Morton code of their centroid
// (a Z-order curve through the bounding box), vertices by first use. The
// triangles a query meets then sit next to each other in memory instead of
// across the file's order, which cuts the cache misses of the per-candidate
// test and of the answer's normals (on the 1M-triangle phantom, sweep-order
// queries on one thread ran about a quarter faster). Only ties between
// equally near triangles depend on the order.
void spatialOrder(const io::Mesh& mesh, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                  MeshIndex::Impl& impl) {
  const std::size_t nt = mesh.triangles.size();
  const Eigen::Vector3d scale = (hi - lo).cwiseMax(1e-300).cwiseInverse() * double((1u << 21) - 1);
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keys(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d c = (mesh.vertices[static_cast<std::size_t>(tri[0])] +
                               mesh.vertices[static_cast<std::size_t>(tri[1])] +
                               mesh.vertices[static_cast<std::size_t>(tri[2])]) / 3.0;
    const Eigen::Vector3d u = ((c - lo).cwiseProduct(scale)).cwiseMax(0.0);
    keys[t] = {spreadBits(static_cast<std::uint64_t>(u.x())) | spreadBits(static_cast<std::uint64_t>(u.y())) << 1 |
                   spreadBits(static_cast<std::uint64_t>(u.z())) << 2,
               static_cast<std::uint32_t>(t)};
  }
  std::sort(keys.begin(), keys.end());
  impl.original_triangle.resize(nt);
  impl.internal_triangle.resize(nt);
  impl.mesh.triangles.resize(nt);
  std::vector<int> vertex_map(mesh.vertices.size(), -1);
  impl.mesh.vertices.clear();
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint32_t original = keys[t].second;
    impl.original_triangle[t] = original;
    impl.internal_triangle[original] = static_cast<std::uint32_t>(t);
    for (int k = 0; k < 3; ++k) {
      const auto v = static_cast<std::size_t>(mesh.triangles[original][k]);
      if (vertex_map[v] < 0) {
        vertex_map[v] = static_cast<int>(impl.mesh.vertices.size());
        impl.mesh.vertices.push_back(mesh.vertices[v] - impl.origin);
      }
      impl.mesh.triangles[t][k] = vertex_map[v];
    }
  }
  impl.mesh.corners.resize(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const auto& tri = impl.mesh.triangles[t];
    impl.mesh.corners[t] = {impl.mesh.vertices[static_cast<std::size_t>(tri[0])],
                            impl.mesh.vertices[static_cast<std::size_t>(tri[1])],
                            impl.mesh.vertices[static_cast<std::size_t>(tri[2])]};
  }
}

void buildTopology(MeshIndex::Impl& impl) {
  const std::size_t nt = impl.mesh.triangles.size(), nv = impl.mesh.vertices.size();
  impl.face_normal.resize(nt);
  impl.face_area.resize(nt);
  impl.vertex_normal.assign(nv, Eigen::Vector3d::Zero());
  double volume = 0.0;
  for (std::size_t t = 0; t < nt; ++t) {
    const auto& tri = impl.mesh.triangles[t];
    const Eigen::Vector3d& a = impl.mesh.vertices[static_cast<std::size_t>(tri[0])];
    const Eigen::Vector3d& b = impl.mesh.vertices[static_cast<std::size_t>(tri[1])];
    const Eigen::Vector3d& c = impl.mesh.vertices[static_cast<std::size_t>(tri[2])];
    const Eigen::Vector3d n2 = (b - a).cross(c - a);
    const double len = n2.norm();
    impl.face_area[t] = 0.5 * len;
    impl.face_normal[t] = len > 0.0 ? Eigen::Vector3d(n2 / len) : Eigen::Vector3d::UnitZ();
    volume += a.dot(b.cross(c)) / 6.0;
    // Angle-weighted vertex pseudo-normals (Thürmer & Wüthrich 1998).
    const Eigen::Vector3d* p[3] = {&a, &b, &c};
    for (int k = 0; k < 3 && len > 0.0; ++k) {
      const Eigen::Vector3d u = *p[(k + 1) % 3] - *p[k], w = *p[(k + 2) % 3] - *p[k];
      const double angle = std::atan2(u.cross(w).norm(), u.dot(w));
      impl.vertex_normal[static_cast<std::size_t>(tri[k])] += angle * impl.face_normal[t];
    }
  }
  // Edges: sort (min vertex, max vertex, slot) to find each edge's triangles.
  struct EdgeSlot {
    std::uint64_t key;
    std::uint64_t slot;  // 3 * triangle + edge
  };
  std::vector<EdgeSlot> edges;
  edges.reserve(3 * nt);
  for (std::size_t t = 0; t < nt; ++t)
    for (int e = 0; e < 3; ++e) {
      const auto i = static_cast<std::uint64_t>(impl.mesh.triangles[t][e]);
      const auto j = static_cast<std::uint64_t>(impl.mesh.triangles[t][(e + 1) % 3]);
      edges.push_back({(std::min(i, j) << 32) | std::max(i, j), 3 * t + static_cast<std::uint64_t>(e)});
    }
  std::sort(edges.begin(), edges.end(),
            [](const EdgeSlot& x, const EdgeSlot& y) { return x.key < y.key || (x.key == y.key && x.slot < y.slot); });
  impl.edge_normal.assign(3 * nt, Eigen::Vector3d::Zero());
  impl.edge_on_boundary.assign(3 * nt, 0);
  impl.vertex_on_boundary.assign(nv, 0);
  impl.closed = true;
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    while (j < edges.size() && edges[j].key == edges[i].key) sum += impl.face_normal[edges[j++].slot / 3];
    const bool boundary = j - i == 1;
    if (j - i != 2) impl.closed = false;
    for (std::size_t k = i; k < j; ++k) {
      impl.edge_normal[edges[k].slot] = sum;
      impl.edge_on_boundary[edges[k].slot] = boundary ? 1 : 0;
    }
    if (boundary) {
      impl.vertex_on_boundary[edges[i].key >> 32] = 1;
      impl.vertex_on_boundary[edges[i].key & 0xffffffffu] = 1;
    }
    i = j;
  }
  impl.flipped = impl.closed && volume < 0.0;
  const double sign = impl.flipped ? -1.0 : 1.0;
  for (auto& n : impl.face_normal) n *= sign;
  for (auto& n : impl.edge_normal) n *= sign;
  for (auto& n : impl.vertex_normal) n *= sign;
}

}  // namespace

MeshIndex::MeshIndex(const io::Mesh& mesh, const MeshIndexOptions& options) : impl_(std::make_unique<Impl>()) {
  if (mesh.triangles.empty()) throw std::invalid_argument("mesh index: the mesh has no triangles");
  if (mesh.vertices.size() >= (std::size_t{1} << 32) || mesh.triangles.size() >= (std::size_t{1} << 32))
    throw std::invalid_argument("mesh index: more than 2^32 vertices or triangles");
  auto& impl = *impl_;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const auto& v : mesh.vertices) {
    if (!v.allFinite()) throw std::invalid_argument("mesh index: a vertex is not finite");
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const auto nv = static_cast<int>(mesh.vertices.size());
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k)
      if (t[k] < 0 || t[k] >= nv) throw std::invalid_argument("mesh index: a triangle index is out of range");
  impl.backend = options.backend.value_or(meshIndexBackendAvailable(MeshIndexBackend::kEmbree) ? MeshIndexBackend::kEmbree
                                                                                               : MeshIndexBackend::kVtk);
  if (!meshIndexBackendAvailable(impl.backend))
    throw std::invalid_argument(std::string("mesh index: this build has no ") + meshIndexBackendName(impl.backend) +
                                " backend");
  impl.origin = 0.5 * (lo + hi);
  impl.mesh.vertices.reserve(mesh.vertices.size());
  spatialOrder(mesh, lo, hi, impl);
  impl.mesh.extent = std::max(1.0, (hi - lo).norm());
  buildTopology(impl);
#if PIVOTAL_HAVE_EMBREE
  if (impl.backend == MeshIndexBackend::kEmbree) impl.search = detail::makeEmbreeSearch(impl.mesh);
#endif
  if (!impl.search) impl.search = detail::makeVtkSearch(impl.mesh);
}

MeshIndex::~MeshIndex() = default;
MeshIndex::MeshIndex(MeshIndex&&) noexcept = default;
MeshIndex& MeshIndex::operator=(MeshIndex&&) noexcept = default;

ClosestPoint MeshIndex::closest(const Eigen::Vector3d& query, double max_distance) const {
  return queryOne(*impl_, query, max_distance, Radius::kLimit);
}

void MeshIndex::closest(const std::vector<Eigen::Vector3d>& queries, const std::vector<double>& max_distance,
                        std::vector<ClosestPoint>& out, int threads) const {
  std::atomic<std::size_t> retried{0};
  runBatch(*impl_, queries, max_distance, Radius::kLimit, out, threads, retried);
}

std::size_t MeshIndex::closestWithHints(const std::vector<Eigen::Vector3d>& queries, const std::vector<double>& hints,
                                        std::vector<ClosestPoint>& out, int threads) const {
  std::atomic<std::size_t> retried{0};
  runBatch(*impl_, queries, hints, Radius::kHint, out, threads, retried);
  return retried.load();
}

std::size_t MeshIndex::triangleCount() const { return impl_->mesh.triangles.size(); }
bool MeshIndex::closed() const { return impl_->closed; }
bool MeshIndex::flippedWinding() const { return impl_->flipped; }
Eigen::Vector3d MeshIndex::vertex(std::size_t triangle, int corner) const {
  const std::size_t t = impl_->internal_triangle.at(triangle);
  return impl_->mesh.vertices[static_cast<std::size_t>(impl_->mesh.triangles[t][corner])] + impl_->origin;
}
Eigen::Vector3d MeshIndex::faceNormal(std::size_t triangle) const {
  return impl_->face_normal[impl_->internal_triangle.at(triangle)];
}
double MeshIndex::triangleArea(std::size_t triangle) const {
  return impl_->face_area[impl_->internal_triangle.at(triangle)];
}
MeshIndexBackend MeshIndex::backend() const { return impl_->backend; }

const char* meshIndexBackendName(MeshIndexBackend backend) {
  return backend == MeshIndexBackend::kEmbree ? "embree" : "vtk";
}

std::optional<MeshIndexBackend> parseMeshIndexBackend(const std::string& name) {
  if (name == "embree") return MeshIndexBackend::kEmbree;
  if (name == "vtk") return MeshIndexBackend::kVtk;
  return std::nullopt;
}

bool meshIndexBackendAvailable(MeshIndexBackend backend) {
#if PIVOTAL_HAVE_EMBREE
  (void)backend;
  return true;
#else
  return backend == MeshIndexBackend::kVtk;
#endif
}

}  // namespace pivotal::pipeline
