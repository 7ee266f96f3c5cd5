// The Embree 3 backend of MeshIndex: rtcPointQuery walks Embree's BVH (built
// from float copies of the vertices) and hands every triangle whose leaf
// meets the query sphere to a callback, which runs pivotal's exact double
// test and shrinks the sphere to the best distance so far.
#include <embree3/rtcore.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "mesh_index_search.h"

namespace pivotal::pipeline::detail {
namespace {

class EmbreeSearch final : public TriangleSearch {
 public:
  explicit EmbreeSearch(const SearchMesh& mesh);
  ~EmbreeSearch() override {
    if (scene_) rtcReleaseScene(scene_);
    if (device_) rtcReleaseDevice(device_);
  }
  EmbreeSearch(const EmbreeSearch&) = delete;
  EmbreeSearch& operator=(const EmbreeSearch&) = delete;

  [[nodiscard]] NearestTriangle nearest(const Eigen::Vector3d& q, double radius, const NearestTriangle& start,
                                        double spare) const override;

 private:
  const SearchMesh& mesh_;
  // Added to every search radius: Embree's node bounds come from float
  // vertices, which lie up to a few ulps away from the double ones.
  float slack_ = 0.0f;
  // Kept by the cheap bounds of the callback: far more than double rounding
  // moves a distance on a mesh of this extent, far less than any geometry.
  double margin_ = 0.0;
  // Float copies of the vertices, padded as Embree reads them (16 bytes at
  // the last one); the index buffer is the mesh's own, shared.
  IndexVector<float> vertices_;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

struct QueryState {
  const SearchMesh* mesh;
  Eigen::Vector3d query;
  float slack;
  double margin;  // [mm]: what rounding may move a squared distance's root by
  double spare;   // [mm]: how far beyond the best to keep looking
  NearestTriangle best;
  double skip_above = std::numeric_limits<double>::infinity();  // (|best| + spare + margin)^2
  // The runner-ups (nearest first) and the nearest of the others measured.
  static constexpr double kFar = std::numeric_limits<double>::infinity();
  std::array<double, NearestTriangle::kRunnerUps> runner_d2{kFar, kFar, kFar};
  double beyond_d2 = kFar;
  // A measured triangle that is not the best: a runner-up if among the
  // nearest (the one it pushes out counts in beyond_d2), else in beyond_d2.
  // Kept only for a search with a spare: no one reads them otherwise.
  void runnerUp(std::uint32_t t, double d2) {
    constexpr std::size_t n = NearestTriangle::kRunnerUps;
    auto& up = best.runner_up;
    for (std::size_t k = 0; k < n; ++k)
      if (up[k] == t) return;  // (the start may come again)
    std::size_t k = n;
    while (k > 0 && d2 < runner_d2[k - 1]) --k;
    if (k == n) {
      beyond_d2 = std::min(beyond_d2, d2);
      return;
    }
    beyond_d2 = std::min(beyond_d2, runner_d2[n - 1]);
    for (std::size_t j = n - 1; j > k; --j) {
      runner_d2[j] = runner_d2[j - 1];
      up[j] = up[j - 1];
    }
    runner_d2[k] = d2;
    up[k] = t;
  }
  void take(const NearestTriangle& nearer) {
    const NearestTriangle old = best;
    best.triangle = nearer.triangle;
    best.d2 = nearer.d2;
    best.hit = nearer.hit;
    if (spare > 0.0 && old.found()) runnerUp(old.triangle, old.d2);
    const double d = std::sqrt(nearer.d2) + spare + margin;
    skip_above = d * d;
  }
};

// Embree calls this for every triangle of each BVH leaf that meets the query
// sphere, and every triangle of a leaf is tested, near the sphere or not.
// A cheap lower bound on the distance to the triangle, the distance to its
// bounding box (exact: minima, maxima and one rounded difference per axis),
// skips the exact test for those that cannot beat the best so far; the
// margin keeps every triangle that rounding could make the nearest. (The
// distance to the triangle's plane would bound it too, but not through the
// rounded normal of a sliver.) The exact test then shrinks the sphere to the
// best distance.
bool pointQueryCallback(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<QueryState*>(args->userPtr);
  const SearchMesh::Corners& t = state->mesh->corners[args->primID];
  const Eigen::Vector3d& q = state->query;
  const Eigen::Vector3d lo = t.a.cwiseMin(t.b).cwiseMin(t.c), hi = t.a.cwiseMax(t.b).cwiseMax(t.c);
  const Eigen::Vector3d outside = (lo - q).cwiseMax(q - hi).cwiseMax(0.0);
  if (outside.squaredNorm() > state->skip_above) return false;
  const TriangleClosest hit = closestOnTriangle(q, t.a, t.b, t.c, t.n);
  const double d2 = (hit.point - q).squaredNorm();
  const NearestTriangle& best = state->best;
  if (d2 < best.d2 || (d2 == best.d2 && args->primID < best.triangle)) {
    state->take({args->primID, d2, hit});
    const float r = static_cast<float>(std::sqrt(d2) + state->spare) * (1.0f + 1e-6f) + state->slack;
    if (r < args->query->radius) {
      args->query->radius = r;
      return true;
    }
  } else if (state->spare > 0.0 && args->primID != best.triangle) {  // (the start may come again)
    state->runnerUp(args->primID, d2);
  }
  return false;
}

EmbreeSearch::EmbreeSearch(const SearchMesh& mesh) : mesh_(mesh) {
  slack_ = static_cast<float>(1e-5 * mesh.extent);
  margin_ = 1e-12 * mesh.extent;
  vertices_.resize(3 * mesh.vertices.size() + 1);  // before any Embree object: may throw
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    for (int k = 0; k < 3; ++k)
      vertices_[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(mesh.vertices[i][k]);
  device_ = rtcNewDevice(nullptr);
  if (!device_) throw std::runtime_error("mesh index: Embree device could not be created");
  scene_ = rtcNewScene(device_);
  // Low (Embree's Morton-code builder): on the 1M-triangle phantom it builds
  // in about half the time of medium (SAH binning) and answers sweep-order
  // queries as fast (BENCHMARK.md, "Closest points"); high quality (spatial
  // splits) took twice as long as medium and answered no faster.
  rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_LOW);
  RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
  // Eigen::Vector3i is three packed ints, non-negative here: Embree's UINT3.
  static_assert(sizeof(Eigen::Vector3i) == 3 * sizeof(unsigned), "Vector3i is not packed");
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices_.data(), 0, 3 * sizeof(float),
                             mesh.vertices.size());
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, mesh.triangles.data(), 0,
                             3 * sizeof(unsigned), mesh.triangles.size());
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene_, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene_);
  if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) {
    // The destructor does not run for a constructor that throws.
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
    throw std::runtime_error("mesh index: Embree could not build the BVH");
  }
}

NearestTriangle EmbreeSearch::nearest(const Eigen::Vector3d& q, double radius, const NearestTriangle& start,
                                      double spare) const {
  QueryState state{&mesh_, q, slack_, margin_, spare, {}};
  if (start.found()) state.take(start);
  RTCPointQuery query;
  query.x = static_cast<float>(q.x());
  query.y = static_cast<float>(q.y());
  query.z = static_cast<float>(q.z());
  query.time = 0.0f;
  if (start.found()) radius = std::min(radius, std::sqrt(start.d2) + spare);
  query.radius = std::isfinite(radius) && radius < 1e30 ? static_cast<float>(radius) * (1.0f + 1e-6f) + slack_
                                                        : std::numeric_limits<float>::infinity();
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(scene_, &query, &context, pointQueryCallback, &state);
  // What the search did not test lies beyond the sphere it ended with, the
  // best distance + spare (the float slack covers the rounding of Embree's
  // bounds), or beyond the radius it was given; what it tested and skipped
  // lies beyond the same; the rest it measured.
  if (state.best.found() && spare > 0.0)
    state.best.clearance =
        std::max(0.0, std::min({std::sqrt(state.beyond_d2), std::sqrt(state.best.d2) + spare, radius}) - margin_);
  return state.best;
}

}  // namespace

std::unique_ptr<TriangleSearch> makeEmbreeSearch(const SearchMesh& mesh) {
  return std::make_unique<EmbreeSearch>(mesh);
}

}  // namespace pivotal::pipeline::detail
