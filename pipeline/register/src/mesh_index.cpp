// The mesh index's core: geometry, topology and pseudo-normals, the signed
// answer, and the bounded / hinted batch queries; the BVH search itself is a
// backend (mesh_index_search.h).
#include "pivotal/register/mesh_index.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <boost/sort/spreadsort/integer_sort.hpp>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>

#include "mesh_index_search.h"
#include "morton.h"
#include "triangle_distance.h"

namespace pivotal::pipeline {

namespace detail {

// Which triangles use each vertex (compressed rows, triangles ascending,
// each once even when a degenerate triangle repeats the vertex).
struct VertexTriangles {
  IndexVector<std::uint32_t> start;     // nv + 1
  IndexVector<std::uint32_t> triangle;  // start[v] .. start[v + 1]
  void build(const SearchMesh& mesh) {
    start.assign(mesh.vertices.size() + 1, 0);
    const auto repeated = [](const Eigen::Vector3i& tri, int k) {
      return (k >= 1 && tri[k] == tri[0]) || (k == 2 && tri[2] == tri[1]);
    };
    for (const auto& tri : mesh.triangles)
      for (int k = 0; k < 3; ++k)
        if (!repeated(tri, k)) ++start[static_cast<std::size_t>(tri[k]) + 1];
    for (std::size_t v = 1; v < start.size(); ++v) start[v] += start[v - 1];
    triangle.resize(start.back());
    IndexVector<std::uint32_t> next(start.begin(), start.end() - 1);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
      for (int k = 0; k < 3; ++k)
        if (!repeated(mesh.triangles[t], k))
          triangle[next[static_cast<std::size_t>(mesh.triangles[t][k])]++] = static_cast<std::uint32_t>(t);
  }
};

}  // namespace detail

using detail::IndexVector;
using detail::NearestTriangle;
using detail::TriangleFeature;

struct MeshIndex::Impl {
  // Geometry in double, shifted by `origin` (the bounding box centre), in
  // the internal order (see spatialOrder); every per-triangle array below
  // follows it.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  detail::SearchMesh mesh;
  IndexVector<std::uint32_t> original_triangle;  // internal -> the caller's index
  IndexVector<std::uint32_t> internal_triangle;  // the caller's index -> internal
  // A face's outward normal is its corner record's unit normal, negated
  // when the winding is flipped, +z (or -z) for zero area (faceNormal
  // below); its area comes from the corners when asked for. (Both were
  // arrays of their own, written at every build: a tenth of its time.)
  // The triangles of each vertex: for the edges' partners, and for a
  // vertex's angle-weighted pseudo-normal, formed when a query lands on the
  // vertex (few do; forming them all was a third of the build).
  detail::VertexTriangles rows;
  IndexVector<char> vertex_on_boundary;
  // Per triangle and edge (AB, BC, CA), 3 per triangle: the triangle across
  // the edge, or kBoundary (no other triangle: an open boundary) or
  // kNonManifold (three or more share it; its pseudo-normal is in
  // `nonmanifold_normal`). An edge's pseudo-normal is the sum of the face
  // normals of its triangles, formed when a query lands on it (stored per
  // edge slot it was a third of the index's memory, and the build was
  // mostly first-touch faults).
  static constexpr std::uint32_t kBoundary = 0xffffffffu;
  static constexpr std::uint32_t kNonManifold = 0xfffffffeu;
  IndexVector<std::uint32_t> edge_neighbor;
  std::vector<std::pair<std::uint64_t, Eigen::Vector3d>> nonmanifold_normal;  // (3 * triangle + edge), sorted
  bool closed = true;
  bool flipped = false;
  MeshIndexBackend backend = MeshIndexBackend::kEmbree;
  std::unique_ptr<detail::TriangleSearch> search;  // reads `mesh`, declared after it
};

namespace {

// Triangle t's unit outward normal.
Eigen::Vector3d outwardNormal(const MeshIndex::Impl& impl, std::size_t t) {
  const Eigen::Vector3d& n = impl.mesh.corners[t].n;
  const Eigen::Vector3d unit = n.isZero(0.0) ? Eigen::Vector3d::UnitZ() : n;
  return impl.flipped ? Eigen::Vector3d(-unit) : unit;
}

// Angle-weighted vertex pseudo-normal (Thürmer & Wüthrich 1998), outward,
// unnormalised: the face normals of the vertex's triangles weighted by their
// angles at it, in ascending triangle order.
Eigen::Vector3d vertexPseudoNormal(const MeshIndex::Impl& impl, std::size_t v) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::uint32_t i = impl.rows.start[v]; i != impl.rows.start[v + 1]; ++i) {
    const std::uint32_t t = impl.rows.triangle[i];
    if (impl.mesh.corners[t].n.isZero(0.0)) continue;  // zero area
    const auto& tri = impl.mesh.triangles[t];
    const auto& c = impl.mesh.corners[t];
    const Eigen::Vector3d* p[3] = {&c.a, &c.b, &c.c};
    for (int k = 0; k < 3; ++k) {
      if (static_cast<std::size_t>(tri[k]) != v) continue;
      const Eigen::Vector3d u = *p[(k + 1) % 3] - *p[k], w = *p[(k + 2) % 3] - *p[k];
      sum += std::atan2(u.cross(w).norm(), u.dot(w)) * outwardNormal(impl, t);
    }
  }
  return sum;
}

ClosestPoint finish(const MeshIndex::Impl& impl, const Eigen::Vector3d& query, const NearestTriangle& s) {
  ClosestPoint out;
  const std::size_t t = s.triangle;
  out.triangle = static_cast<std::int64_t>(impl.original_triangle[t]);
  out.point = s.hit.point + impl.origin;
  out.normal = outwardNormal(impl, t);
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
      const std::uint32_t across = impl.edge_neighbor[e];
      if (across == MeshIndex::Impl::kBoundary) {
        out.on_boundary = true;  // the pseudo-normal of a lone edge is its face's normal
      } else if (across == MeshIndex::Impl::kNonManifold) {
        const auto it = std::lower_bound(impl.nonmanifold_normal.begin(), impl.nonmanifold_normal.end(), e,
                                         [](const auto& x, std::size_t slot) { return x.first < slot; });
        pseudo = it->second;
      } else {
        pseudo = outwardNormal(impl, t) + outwardNormal(impl, across);
      }
      break;
    }
    case TriangleFeature::kVertexA:
    case TriangleFeature::kVertexB:
    case TriangleFeature::kVertexC: {
      const int k = s.hit.feature == TriangleFeature::kVertexA ? 0 : s.hit.feature == TriangleFeature::kVertexB ? 1 : 2;
      const auto v = static_cast<std::size_t>(tri[k]);
      pseudo = vertexPseudoNormal(impl, v);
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
// counts the second searches. `seed` (in and out): the internal index of a
// triangle near the query, the answer of the previous query of a batch,
// which goes in as the search's start (in sweep order the answer, or a
// neighbour of it, bounds the search to a sphere about as small as the
// distance itself); the answer is the same with or without it. `spare`
// [mm]: look that much farther, and put in `nearest` the nearest triangle
// (even one beyond a limit) with how far every other triangle is
// (TriangleSearch::nearest); the answer is the same.
ClosestPoint queryOne(const MeshIndex::Impl& impl, const Eigen::Vector3d& query, double radius, Radius use,
                      std::size_t* retried = nullptr, std::uint32_t* seed = nullptr, double spare = 0.0,
                      NearestTriangle* nearest = nullptr) {
  if (nearest) *nearest = {};
  if (!query.allFinite()) return {};
  if (use == Radius::kHint && !(radius >= 0.0)) radius = std::numeric_limits<double>::infinity();
  if (std::isnan(radius) || radius < 0.0) return {};
  const double limit = radius;
  radius += spare;
  const Eigen::Vector3d q = query - impl.origin;
  NearestTriangle start;
  // Only an unbounded query gains by it: a hint or bound is tight already,
  // and the start's exact test would cost more than it saves.
  if (seed && *seed != NearestTriangle::kNone && !std::isfinite(radius)) {
    start.triangle = *seed;
    start.hit = detail::closestOn(impl.mesh, *seed, q);
    start.d2 = (start.hit.point - q).squaredNorm();
  }
  const auto answer = [&](const NearestTriangle& n) {
    if (seed) *seed = n.triangle;
    if (nearest) *nearest = n;
    return finish(impl, q, n);
  };
  NearestTriangle n = impl.search->nearest(q, radius, start, spare);
  // The search guarantees its answer only within the radius (a triangle it
  // met beyond it need not be the nearest one).
  if (n.found() && std::sqrt(n.d2) <= radius) {
    if (use == Radius::kHint || std::sqrt(n.d2) <= limit) return answer(n);
    if (seed) *seed = n.triangle;  // nothing within the limit; the nearest is known
    if (nearest) *nearest = n;
    return {};
  }
  if (use == Radius::kLimit || !std::isfinite(radius)) return {};
  if (retried) ++*retried;
  n = impl.search->nearest(q, std::numeric_limits<double>::infinity(), start, spare);
  return n.found() ? answer(n) : ClosestPoint{};
}

// The order to answer a large batch in: its queries sorted by the Morton
// code of their position, unless they already are (the surface registration
// sorts its own). A sweep in the order it was digitized crosses the surface
// in strokes, and each query's candidate triangles are mostly ones no
// recent query touched, a cache miss each; in Morton order the strokes that
// pass near each other are answered together. On the 1M-triangle phantom
// (bench_closest) a 200 000-point sweep took about 1.5x longer in stroke
// order than in Morton order. Empty: answer in the given order.
std::vector<std::uint32_t> answerOrder(const std::vector<Eigen::Vector3d>& queries, BatchOrder how) {
  constexpr std::size_t kMinBatch = 4096;  // below it the queries' triangles fit in cache anyway
  if (how == BatchOrder::kAsGiven || queries.size() < kMinBatch || queries.size() > std::size_t{0xffffffffu}) return {};
  std::vector<std::uint32_t> order(queries.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<std::uint32_t>(i);
  if (!detail::sortByMorton(queries, order, true)) return {};
  return order;
}

// Runs f on `threads` threads (0: all cores).
template <class F>
void onThreads(int threads, const F& f) {
  if (threads <= 0) {
    f();
  } else {
    tbb::task_arena arena(threads);
    arena.execute(f);
  }
}

void runBatch(const MeshIndex::Impl& impl, const std::vector<Eigen::Vector3d>& queries,
              const std::vector<double>& radius, Radius use, std::vector<ClosestPoint>& out, int threads,
              BatchOrder how, std::atomic<std::size_t>& retried) {
  if (!radius.empty() && radius.size() != queries.size())
    throw std::invalid_argument("mesh index: " + std::to_string(radius.size()) +
                                (use == Radius::kHint ? " hints" : " bounds") + " for " +
                                std::to_string(queries.size()) + " queries");
  out.resize(queries.size());
  const auto run = [&] {
    const std::vector<std::uint32_t> order = answerOrder(queries, how);
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, queries.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
          std::size_t again = 0;
          std::uint32_t seed = NearestTriangle::kNone;  // the previous answer: a triangle near this query
          for (std::size_t k = r.begin(); k != r.end(); ++k) {
            const std::size_t i = order.empty() ? k : order[k];
            out[i] = queryOne(impl, queries[i], radius.empty() ? std::numeric_limits<double>::infinity() : radius[i],
                              use, &again, &seed);
          }
          if (again) retried += again;
        });
  };
  onThreads(threads, run);
}

// The batch of closestTracked: a query measures its previous triangle and
// runner-ups again, and when the nearest of them is nearer than its
// clearance less how far it moved, that one is the answer without a search
// (no other triangle can have come nearer); the rest are searched with
// `spare` and get runner-ups and a clearance for the next ask.
std::size_t runTracked(const MeshIndex::Impl& impl, const std::vector<Eigen::Vector3d>& queries,
                       const std::vector<double>& hints, Radius use, double spare, std::vector<ClosestPoint>& out,
                       TrackedQueries& track, int threads, BatchOrder how) {
  if (!hints.empty() && hints.size() != queries.size())
    throw std::invalid_argument("mesh index: " + std::to_string(hints.size()) + " hints for " +
                                std::to_string(queries.size()) + " queries");
  if (!(spare >= 0.0) || !std::isfinite(spare)) spare = 0.0;
  const std::size_t n = queries.size();
  static_assert(std::tuple_size<decltype(TrackedQueries::runner_up)::value_type>::value == NearestTriangle::kRunnerUps,
                "TrackedQueries keeps the search's runner-ups");
  constexpr std::array<std::uint32_t, NearestTriangle::kRunnerUps> kNoRunnerUp{
      NearestTriangle::kNone, NearestTriangle::kNone, NearestTriangle::kNone};
  const bool known = track.owner == &impl && track.point.size() == n && track.triangle.size() == n &&
                     track.runner_up.size() == n && track.clearance.size() == n;
  if (!known) {
    track.owner = &impl;
    track.point.assign(n, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
    track.triangle.assign(n, NearestTriangle::kNone);
    track.runner_up.assign(n, kNoRunnerUp);
    track.clearance.assign(n, 0.0);
  }
  // What rounding may add to a distance and a motion: the test below keeps
  // the previous triangle only when it is nearer by more than that.
  const double margin = 1e-12 * impl.mesh.extent;
  out.resize(n);
  std::atomic<std::size_t> searched{0};
  const auto run = [&] {
    const std::vector<std::uint32_t> order = answerOrder(queries, how);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const tbb::blocked_range<std::size_t>& r) {
      std::size_t searches = 0;
      std::uint32_t seed = NearestTriangle::kNone;
      for (std::size_t k = r.begin(); k != r.end(); ++k) {
        const std::size_t i = order.empty() ? k : order[k];
        const Eigen::Vector3d& query = queries[i];
        const std::uint32_t t = track.triangle[i];
        if (t != NearestTriangle::kNone && track.clearance[i] > 0.0 && query.allFinite()) {
          const double moved = (query - track.point[i]).norm() + margin;
          const Eigen::Vector3d q = query - impl.origin;
          // The nearest of the kept ones, by the search's rule (the lower
          // internal index among equally near ones).
          NearestTriangle keep;
          std::array<std::uint32_t, 1 + NearestTriangle::kRunnerUps> kept{};
          kept[0] = t;
          for (std::size_t u = 0; u < NearestTriangle::kRunnerUps; ++u) kept[u + 1] = track.runner_up[i][u];
          for (const std::uint32_t c : kept) {
            if (c == NearestTriangle::kNone) continue;
            const detail::TriangleClosest hit = detail::closestOn(impl.mesh, c, q);
            const double d2 = (hit.point - q).squaredNorm();
            if (d2 < keep.d2 || (d2 == keep.d2 && c < keep.triangle)) {
              keep.triangle = c;
              keep.d2 = d2;
              keep.hit = hit;
            }
          }
          const double limit = hints.empty() ? std::numeric_limits<double>::infinity() : hints[i];
          if (std::sqrt(keep.d2) + moved + margin < track.clearance[i] &&
              (use == Radius::kHint || limit >= std::sqrt(keep.d2))) {
            out[i] = finish(impl, q, keep);
            track.point[i] = query;
            track.clearance[i] -= moved;
            if (keep.triangle != t) {  // the same set kept: the answer first, the others as runner-ups
              for (auto& other : track.runner_up[i])
                if (other == keep.triangle) other = t;
              track.triangle[i] = keep.triangle;
            }
            seed = keep.triangle;
            continue;
          }
        }
        ++searches;
        NearestTriangle nearest;
        out[i] = queryOne(impl, query, hints.empty() ? std::numeric_limits<double>::infinity() : hints[i], use, nullptr,
                          &seed, spare, &nearest);
        track.point[i] = query;
        track.triangle[i] = nearest.triangle;
        track.runner_up[i] = nearest.runner_up;
        track.clearance[i] = nearest.found() ? nearest.clearance : 0.0;
      }
      if (searches) searched += searches;
    });
  };
  onThreads(threads, run);
  return searched.load();
}

// The internal order: triangles sorted by the Morton code of their centroid
// (a Z-order curve through the bounding box), vertices by first use. The
// triangles a query meets then sit next to each other in memory instead of
// across the file's order, which cuts the cache misses of the per-candidate
// test and of the answer's normals (on the 1M-triangle phantom, sweep-order
// queries on one thread ran about a quarter faster). Only ties between
// equally near triangles depend on the order.
void spatialOrder(const io::Mesh& mesh, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, MeshIndex::Impl& impl) {
  const std::size_t nt = mesh.triangles.size();
  const Eigen::Vector3d scale = detail::mortonScale(lo, hi);
  // One 64-bit key per triangle: the top bits of its Morton code above the
  // caller's index (unique keys: the order is the same every run). Plain
  // integers sort by radix (Boost's spreadsort, one thread): for 10^6 keys
  // 27 ms and 30 ms of CPU, where oneTBB's parallel sort of (code, index)
  // pairs took 38 ms and 72 ms of CPU on two threads.
  int index_bits = 1;
  while (index_bits < 32 && (std::uint64_t{1} << index_bits) < nt) ++index_bits;
  const int code_shift = 63 - (64 - index_bits);  // keep 64 - index_bits of the 63 code bits
  IndexVector<std::uint64_t> keys(nt);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t t = r.begin(); t != r.end(); ++t) {
      const auto& tri = mesh.triangles[t];
      const Eigen::Vector3d c =
          (mesh.vertices[static_cast<std::size_t>(tri[0])] + mesh.vertices[static_cast<std::size_t>(tri[1])] +
           mesh.vertices[static_cast<std::size_t>(tri[2])]) /
          3.0;
      keys[t] = (detail::mortonCode(c, lo, scale) >> code_shift) << index_bits | t;
    }
  });
  boost::sort::spreadsort::integer_sort(keys.begin(), keys.end());
  const std::uint64_t index_mask = (std::uint64_t{1} << index_bits) - 1;
  impl.original_triangle.resize(nt);
  impl.internal_triangle.resize(nt);
  impl.mesh.triangles.resize(nt);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t t = r.begin(); t != r.end(); ++t) {
      const auto original = static_cast<std::uint32_t>(keys[t] & index_mask);
      impl.original_triangle[t] = original;
      impl.internal_triangle[original] = static_cast<std::uint32_t>(t);
      impl.mesh.triangles[t] = mesh.triangles[original];
    }
  });
  impl.mesh.vertices.resize(mesh.vertices.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mesh.vertices.size(), 4096),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t v = r.begin(); v != r.end(); ++v)
                        impl.mesh.vertices[v] = mesh.vertices[v] - impl.origin;
                    });
  // Each triangle's corners and unit normal, from one cross product.
  impl.mesh.corners.resize(nt);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t t = r.begin(); t != r.end(); ++t) {
      const auto& tri = impl.mesh.triangles[t];
      const Eigen::Vector3d& a = impl.mesh.vertices[static_cast<std::size_t>(tri[0])];
      const Eigen::Vector3d& b = impl.mesh.vertices[static_cast<std::size_t>(tri[1])];
      const Eigen::Vector3d& c = impl.mesh.vertices[static_cast<std::size_t>(tri[2])];
      const Eigen::Vector3d n2 = (b - a).cross(c - a);
      const double len = n2.norm();
      const Eigen::Vector3d n = len > 0.0 ? Eigen::Vector3d(n2 / len) : Eigen::Vector3d::Zero();
      impl.mesh.corners[t] = {a, b, c, n};
    }
  });
}

// The vertex rows and each edge's triangles, found through the rows (a
// counting sort: sorting the 3·n edge keys instead was a third of the
// build). Every sum runs in ascending triangle order, so the result does not
// depend on the threads.
void buildTopology(MeshIndex::Impl& impl) {
  const auto& mesh = impl.mesh;
  const std::size_t nt = mesh.triangles.size(), nv = mesh.vertices.size();
  double volume = 0.0;  // in order: only its sign is used, but the same sign every run
  for (const auto& c : mesh.corners) volume += c.a.dot(c.b.cross(c.c)) / 6.0;

  impl.rows.build(mesh);
  const detail::VertexTriangles& rows = impl.rows;

  // Vertex-centric: each edge is settled by its lower vertex, whose row
  // holds every triangle that has the edge; every slot is written once.
  impl.edge_neighbor.resize(3 * nt);
  impl.nonmanifold_normal.clear();
  std::mutex nonmanifold_mutex;
  std::atomic<bool> open{false};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
    struct Slot {
      std::uint32_t upper;  // the edge's other vertex
      std::uint64_t slot;   // 3 * triangle + edge
      bool operator<(const Slot& o) const { return upper < o.upper || (upper == o.upper && slot < o.slot); }
    };
    std::vector<Slot> slots;
    std::vector<std::pair<std::uint64_t, Eigen::Vector3d>> nonmanifold;
    bool seen_open = false;
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      slots.clear();
      for (std::uint32_t x = rows.start[v]; x != rows.start[v + 1]; ++x) {
        const std::uint32_t t = rows.triangle[x];
        const auto& tri = mesh.triangles[t];
        for (int e = 0; e < 3; ++e) {
          const auto i = static_cast<std::uint32_t>(tri[e]), j = static_cast<std::uint32_t>(tri[(e + 1) % 3]);
          if (std::min(i, j) == v)
            slots.push_back({std::max(i, j), 3 * std::uint64_t{t} + static_cast<std::uint64_t>(e)});
        }
      }
      std::sort(slots.begin(), slots.end());
      for (std::size_t g = 0; g < slots.size();) {
        std::size_t h = g;
        while (h < slots.size() && slots[h].upper == slots[g].upper) ++h;
        if (h - g != 2) seen_open = true;
        for (std::size_t k = g; k < h; ++k)
          impl.edge_neighbor[slots[k].slot] = h - g == 1 ? MeshIndex::Impl::kBoundary
                                              : h - g == 2
                                                  ? static_cast<std::uint32_t>(slots[k == g ? g + 1 : g].slot / 3)
                                                  : MeshIndex::Impl::kNonManifold;
        if (h - g > 2) {  // rare: its pseudo-normal goes in the table
          Eigen::Vector3d sum = Eigen::Vector3d::Zero();
          for (std::size_t k = g; k < h; ++k) sum += outwardNormal(impl, slots[k].slot / 3);
          for (std::size_t k = g; k < h; ++k) nonmanifold.emplace_back(slots[k].slot, sum);
        }
        g = h;
      }
    }
    if (seen_open) open.store(true, std::memory_order_relaxed);
    if (!nonmanifold.empty()) {
      const std::lock_guard<std::mutex> lock(nonmanifold_mutex);
      impl.nonmanifold_normal.insert(impl.nonmanifold_normal.end(), nonmanifold.begin(), nonmanifold.end());
    }
  });
  impl.closed = !open.load();
  std::sort(impl.nonmanifold_normal.begin(), impl.nonmanifold_normal.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  impl.vertex_on_boundary.assign(nv, 0);
  if (!impl.closed) {
    for (std::size_t t = 0; t < nt; ++t)
      for (int e = 0; e < 3; ++e)
        if (impl.edge_neighbor[3 * t + static_cast<std::size_t>(e)] == MeshIndex::Impl::kBoundary) {
          impl.vertex_on_boundary[static_cast<std::size_t>(mesh.triangles[t][e])] = 1;
          impl.vertex_on_boundary[static_cast<std::size_t>(mesh.triangles[t][(e + 1) % 3])] = 1;
        }
  }
  impl.flipped = impl.closed && volume < 0.0;
}

}  // namespace

MeshIndex::MeshIndex(const io::Mesh& mesh, const MeshIndexOptions& options) : impl_(std::make_unique<Impl>()) {
  if (mesh.triangles.empty()) throw std::invalid_argument("mesh index: the mesh has no triangles");
  // The vertex rows count 3 entries per triangle in 32 bits.
  if (mesh.vertices.size() >= (std::size_t{1} << 31) || mesh.triangles.size() > std::size_t{0xffffffffu} / 3)
    throw std::invalid_argument("mesh index: 2^31 vertices or 2^32 / 3 triangles or more");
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
  impl.backend = options.backend.value_or(
      meshIndexBackendAvailable(MeshIndexBackend::kEmbree) ? MeshIndexBackend::kEmbree : MeshIndexBackend::kVtk);
  if (!meshIndexBackendAvailable(impl.backend))
    throw std::invalid_argument(std::string("mesh index: this build has no ") + meshIndexBackendName(impl.backend) +
                                " backend");
  impl.origin = 0.5 * (lo + hi);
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
                        std::vector<ClosestPoint>& out, int threads, BatchOrder order) const {
  std::atomic<std::size_t> retried{0};
  runBatch(*impl_, queries, max_distance, Radius::kLimit, out, threads, order, retried);
}

std::size_t MeshIndex::closestWithHints(const std::vector<Eigen::Vector3d>& queries, const std::vector<double>& hints,
                                        std::vector<ClosestPoint>& out, int threads, BatchOrder order) const {
  std::atomic<std::size_t> retried{0};
  runBatch(*impl_, queries, hints, Radius::kHint, out, threads, order, retried);
  return retried.load();
}

std::size_t MeshIndex::closestTracked(const std::vector<Eigen::Vector3d>& queries, const std::vector<double>& hints,
                                      double spare_mm, std::vector<ClosestPoint>& out, TrackedQueries& track,
                                      int threads, BatchOrder order, bool limits) const {
  return runTracked(*impl_, queries, hints, limits ? Radius::kLimit : Radius::kHint, spare_mm, out, track, threads,
                    order);
}

std::size_t MeshIndex::triangleCount() const { return impl_->mesh.triangles.size(); }
bool MeshIndex::closed() const { return impl_->closed; }
bool MeshIndex::flippedWinding() const { return impl_->flipped; }
Eigen::Vector3d MeshIndex::vertex(std::size_t triangle, int corner) const {
  const std::size_t t = impl_->internal_triangle.at(triangle);
  return impl_->mesh.vertices[static_cast<std::size_t>(impl_->mesh.triangles[t][corner])] + impl_->origin;
}
Eigen::Vector3d MeshIndex::faceNormal(std::size_t triangle) const {
  return outwardNormal(*impl_, impl_->internal_triangle.at(triangle));
}
double MeshIndex::triangleArea(std::size_t triangle) const {
  const auto& c = impl_->mesh.corners[impl_->internal_triangle.at(triangle)];
  return 0.5 * (c.b - c.a).cross(c.c - c.a).norm();
}
MeshIndexBackend MeshIndex::backend() const { return impl_->backend; }

const char* meshIndexBackendName(MeshIndexBackend backend) { return cal::nameIn(kMeshIndexBackendNames, backend); }

std::optional<MeshIndexBackend> parseMeshIndexBackend(const std::string& name) {
  return cal::valueIn(kMeshIndexBackendNames, name);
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
