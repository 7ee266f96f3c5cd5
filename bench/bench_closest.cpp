// Closest-point queries per second on a 1M-triangle mesh with 2 threads, by
// wall-clock time (UseRealTime: items/s is queries over the batch's wall
// time, both threads together; the CPU column is every thread's CPU time,
// the steadier figure on a shared machine), for each mesh-index backend:
// - sweep order, each search radius hinted as ICP hints it
//   (MeshIndex::closestWithHints): the distance at the previous iteration's
//   pose plus how far the point moved since;
// - sweep order, unbounded;
// - random order, unbounded (the reference row: no coherence, no bound);
// - Morton order, hinted: the sweep sorted by the Morton code of its points,
//   the order the surface registration queries in.
// - Morton order, asked again after a small step (MeshIndex::closestTracked):
//   an ICP's next ask near convergence.
// Each row checks its answers against one unbounded query at a time
// (max_diff_mm: the largest distance between the two closest points;
// other_triangle: answers on another triangle). Plus the index build. The mesh is the procedural phantom at 1.0M
// triangles (120 × 84 × 60 mm, edges about 0.3 mm); the queries are 2·10⁵ points of 1 000 strokes of 200 points 0.3 mm
// apart over the surface, 0.1 mm noise per axis, as a digitized sweep.

#include <benchmark/benchmark.h>
#if PIVOTAL_BENCH_BARE_EMBREE
#include <embree3/rtcore.h>
#endif

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include "morton.h"
#include "pivotal/register/mesh_index.h"
#include "pivotal/simulate/simulate_session.h"
#include "simulate_mesh.h"

namespace {

using namespace pivotal;
using pipeline::BatchOrder;
using pipeline::MeshIndex;
using pipeline::MeshIndexBackend;

constexpr int kThreads = 2;

// The points turned by `deg` about `axis` through their centroid and moved
// by `t`: one ICP step.
std::vector<Eigen::Vector3d> rigidStep(const std::vector<Eigen::Vector3d>& points, double deg,
                                       const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
  step.linear() = Eigen::AngleAxisd(deg * 3.14159265358979323846 / 180.0, axis.normalized()).toRotationMatrix();
  step.translation() = centroid - step.linear() * centroid + t;
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : points) out.push_back(step * p);
  return out;
}

struct QueryScene {
  io::Mesh mesh;
  std::vector<Eigen::Vector3d> sweep, random, morton;
  std::vector<double> bounds, morton_bounds;  // per sweep point; per point of `morton`
};

const QueryScene& queryScene() {
  static const QueryScene q = [] {
    QueryScene s;
    s.mesh = pipeline::makePhantomMesh(700, 715);  // 1.0M triangles
    const pipeline::detail::MeshGeometry geo(s.mesh);
    const MeshIndex index(s.mesh);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g(0.0, 1.0);
    // Strokes over the surface: step 0.3 mm along the tangent plane, back
    // onto the surface through its closest point, then the noise.
    for (int stroke = 0; stroke < 1000; ++stroke) {
      const auto start = geo.sample(rng);
      Eigen::Vector3d p = start.point, n = start.normal;
      Eigen::Vector3d dir = n.unitOrthogonal();
      for (int i = 0; i < 200; ++i) {
        const double turn = 0.2 * g(rng);
        dir = Eigen::AngleAxisd(turn, n) * dir;
        dir = (dir - dir.dot(n) * n).normalized();
        const auto c = index.closest(p + 0.3 * dir);
        p = c.point;
        n = c.normal;
        const double a = g(rng), b = g(rng), e = g(rng);
        s.sweep.push_back(p + 0.1 * Eigen::Vector3d(a, b, e));
      }
    }
    s.random = s.sweep;
    std::shuffle(s.random.begin(), s.random.end(), rng);
    // The previous ICP iteration: the sweep 0.05° and 0.05 mm away (a step
    // near convergence). A point that moved by m from where it was d away from
    // the surface is at most d + m away now: that is its bound.
    const std::vector<Eigen::Vector3d> previous =
        rigidStep(s.sweep, 0.05, Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(0.03, -0.04, 0.0));
    std::vector<pipeline::ClosestPoint> out;
    index.closest(previous, {}, out, kThreads);
    for (std::size_t i = 0; i < previous.size(); ++i)
      s.bounds.push_back(out[i].distance + (previous[i] - s.sweep[i]).norm() + 1e-6);
    // The order the surface registration queries in: the sweep's points
    // sorted by the Morton code of their position (surface_registration.cpp).
    std::vector<std::size_t> order(s.sweep.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    Eigen::Vector3d lo = s.sweep[0], hi = s.sweep[0];
    for (const auto& p : s.sweep) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3d scale = pipeline::detail::mortonScale(lo, hi);
    std::vector<std::uint64_t> code(s.sweep.size());
    for (std::size_t i = 0; i < code.size(); ++i) code[i] = pipeline::detail::mortonCode(s.sweep[i], lo, scale);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return code[a] < code[b]; });
    for (const std::size_t i : order) {
      s.morton.push_back(s.sweep[i]);
      s.morton_bounds.push_back(s.bounds[i]);
    }
    return s;
  }();
  return q;
}

MeshIndexBackend backendArg(std::int64_t a) { return a == 0 ? MeshIndexBackend::kEmbree : MeshIndexBackend::kVtk; }

const MeshIndex& index(MeshIndexBackend backend) {
  if (backend == MeshIndexBackend::kEmbree) {
    static const MeshIndex embree(queryScene().mesh, {MeshIndexBackend::kEmbree});
    return embree;
  }
  static const MeshIndex vtk(queryScene().mesh, {MeshIndexBackend::kVtk});
  return vtk;
}

// The answers against one unbounded query at a time, to the last bit: the
// largest distance between the two closest points, and the answers on
// another triangle.
void countDifferences(const MeshIndex& idx, const std::vector<Eigen::Vector3d>& queries,
                      const std::vector<pipeline::ClosestPoint>& out, benchmark::State& state) {
  double max_diff = 0.0;
  std::size_t other_triangle = 0;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const pipeline::ClosestPoint one = idx.closest(queries[i]);
    max_diff = std::max(max_diff, (one.point - out[i].point).norm());
    other_triangle += one.triangle != out[i].triangle;
  }
  state.counters["max_diff_mm"] = max_diff;
  state.counters["other_triangle"] = static_cast<double>(other_triangle);
}

// Args: backend (0 Embree, 1 VTK), order (0 sweep, 1 random), hinted (0, 1),
// threads.
void BM_Closest1M(benchmark::State& state) {
  const QueryScene& q = queryScene();
  const MeshIndexBackend backend = backendArg(state.range(0));
  const bool random = state.range(1) == 1, morton = state.range(1) == 2, bounded = state.range(2) == 1;
  const int threads = static_cast<int>(state.range(3));
  const MeshIndex& idx = index(backend);
  const auto& queries = random ? q.random : morton ? q.morton : q.sweep;
  const auto& bounds = morton ? q.morton_bounds : q.bounds;
  const std::vector<double> none;
  std::vector<pipeline::ClosestPoint> out;
  std::size_t retried = 0;
  for (auto _ : state) {
    retried = idx.closestWithHints(queries, bounded ? bounds : none, out, threads);
    benchmark::DoNotOptimize(out.data());
  }
  countDifferences(idx, queries, out, state);
  state.counters["searched_again"] = static_cast<double>(retried);
  state.counters["searched"] = 1.0;  // every query (the CSV output wants the same counters in every row)
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(queries.size()));
  state.SetLabel(std::string(pipeline::meshIndexBackendName(backend)) +
                 (random   ? ", random order"
                  : morton ? ", Morton order"
                           : ", sweep order") +
                 (bounded ? ", hint: previous distance + motion" : ", unbounded") + ", " + std::to_string(threads) +
                 (threads == 1 ? " thread" : " threads"));
}
BENCHMARK(BM_Closest1M)
    ->Args({0, 0, 1, kThreads})
    ->Args({0, 0, 0, kThreads})
    ->Args({0, 1, 0, kThreads})
    ->Args({0, 0, 1, 1})
    ->Args({0, 2, 1, kThreads})
    ->Args({0, 2, 1, 1})
    ->Args({1, 0, 1, kThreads})
    ->Args({1, 0, 0, kThreads})
    ->Args({1, 1, 0, kThreads})
    ->Args({1, 0, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// An ICP's next ask near convergence (MeshIndex::closestTracked): the Morton-
// ordered sweep was asked with a spare of 0.02 mm, then moved by a step of
// 0.005° and 0.005 mm (about 0.01 mm at its ends), and is asked again. A
// point whose triangle is still the nearest for certain keeps it without a
// search; `searched` is the fraction that was searched. The same answers as
// one unbounded query at a time, checked as above. Args: threads.
void BM_ClosestTracked1M(benchmark::State& state) {
  const QueryScene& q = queryScene();
  const int threads = static_cast<int>(state.range(0));
  const MeshIndex& idx = index(MeshIndexBackend::kEmbree);
  const std::vector<Eigen::Vector3d> moved =
      rigidStep(q.morton, 0.005, Eigen::Vector3d(3, 1, 2), Eigen::Vector3d(0.003, 0.004, 0.0));
  std::vector<pipeline::ClosestPoint> first, out;
  std::vector<double> hints(q.morton.size());
  std::size_t searched = 0;
  for (auto _ : state) {
    state.PauseTiming();
    pipeline::TrackedQueries track;
    (void)idx.closestTracked(q.morton, q.morton_bounds, 0.02, first, track, threads, BatchOrder::kAsGiven);
    for (std::size_t i = 0; i < hints.size(); ++i) hints[i] = first[i].distance + (moved[i] - q.morton[i]).norm();
    state.ResumeTiming();
    searched = idx.closestTracked(moved, hints, 0.02, out, track, threads, BatchOrder::kAsGiven);
    benchmark::DoNotOptimize(out.data());
  }
  countDifferences(idx, moved, out, state);
  state.counters["searched"] = static_cast<double>(searched) / static_cast<double>(moved.size());
  state.counters["searched_again"] = std::numeric_limits<double>::quiet_NaN();  // not counted by closestTracked
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(moved.size()));
  state.SetLabel("embree, Morton order, asked again after a 0.005 mm step, " + std::to_string(threads) +
                 (threads == 1 ? " thread" : " threads"));
}
BENCHMARK(BM_ClosestTracked1M)
    ->Arg(kThreads)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

void BM_IndexBuild1M(benchmark::State& state) {
  const QueryScene& q = queryScene();
  const MeshIndexBackend backend = backendArg(state.range(0));
  for (auto _ : state) {
    const MeshIndex built(q.mesh, {backend});
    benchmark::DoNotOptimize(&built);
  }
  state.SetLabel(pipeline::meshIndexBackendName(backend));
}
BENCHMARK(BM_IndexBuild1M)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->Iterations(2);

#if PIVOTAL_BENCH_BARE_EMBREE
// The floor of the Embree index build: what a program that only wants
// Embree's BVH of these triangles does (float vertices, the triangles'
// indices shared, the build quality MeshIndex uses), with no topology,
// normals or spatial order. Device creation is inside, as in MeshIndex.
void BM_BareEmbreeBuild1M(benchmark::State& state) {
  const QueryScene& q = queryScene();
  for (auto _ : state) {
    std::vector<float> vertices(3 * q.mesh.vertices.size() + 1);
    for (std::size_t i = 0; i < q.mesh.vertices.size(); ++i)
      for (int k = 0; k < 3; ++k)
        vertices[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(q.mesh.vertices[i][k]);
    RTCDevice device = rtcNewDevice(nullptr);
    RTCScene scene = rtcNewScene(device);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_LOW);
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices.data(), 0,
                               3 * sizeof(float), q.mesh.vertices.size());
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, q.mesh.triangles.data(), 0,
                               3 * sizeof(unsigned), q.mesh.triangles.size());
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
    benchmark::DoNotOptimize(scene);
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
  }
  state.SetLabel("bare Embree BVH, low quality");
}
BENCHMARK(BM_BareEmbreeBuild1M)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()->Iterations(2);
#endif

}  // namespace

BENCHMARK_MAIN();
