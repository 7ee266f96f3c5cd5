#include "pivotal/pipeline/mesh_index.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "triangle_distance.h"

namespace pivotal::pipeline {

using detail::TriangleFeature;

struct MeshIndex::Impl {
  // Geometry in double, shifted by `origin` (the bounding box centre) so that
  // the float copy Embree builds its BVH from loses as little as possible.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> vertices;  // shifted
  std::vector<Eigen::Vector3i> triangles;
  std::vector<Eigen::Vector3d> face_normal;    // unit, outward
  std::vector<double> face_area;
  std::vector<Eigen::Vector3d> vertex_normal;  // angle-weighted pseudo-normal
  std::vector<char> vertex_on_boundary;
  std::vector<Eigen::Vector3d> edge_normal;    // per triangle and edge (AB, BC, CA): 3 per triangle
  std::vector<char> edge_on_boundary;          // same layout
  bool closed = true;
  bool flipped = false;
  // Float slack added to every search radius: Embree's node bounds come from
  // float vertices, which lie up to a few ulps away from the double ones.
  float slack = 0.0f;

  RTCDevice device = nullptr;
  RTCScene scene = nullptr;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

struct QueryState {
  const MeshIndex::Impl* impl;
  Eigen::Vector3d query;  // shifted
  double best_d2 = std::numeric_limits<double>::infinity();
  unsigned best_triangle = RTC_INVALID_GEOMETRY_ID;
  detail::TriangleClosest best;
};

// Embree calls this for every triangle whose BVH node meets the query sphere;
// it computes the exact distance and shrinks the sphere to it.
bool pointQueryCallback(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<QueryState*>(args->userPtr);
  const auto& impl = *state->impl;
  const auto& t = impl.triangles[args->primID];
  const auto hit = detail::closestOnTriangle(state->query, impl.vertices[static_cast<std::size_t>(t[0])],
                                             impl.vertices[static_cast<std::size_t>(t[1])],
                                             impl.vertices[static_cast<std::size_t>(t[2])]);
  const double d2 = (hit.point - state->query).squaredNorm();
  if (d2 < state->best_d2 || (d2 == state->best_d2 && args->primID < state->best_triangle)) {
    state->best_d2 = d2;
    state->best_triangle = args->primID;
    state->best = hit;
    const float r = static_cast<float>(std::sqrt(d2)) * (1.0f + 1e-6f) + impl.slack;
    if (r < args->query->radius) {
      args->query->radius = r;
      return true;
    }
  }
  return false;
}

ClosestPoint finish(const MeshIndex::Impl& impl, const QueryState& s) {
  ClosestPoint out;
  if (s.best_triangle == RTC_INVALID_GEOMETRY_ID) return out;
  const std::size_t t = s.best_triangle;
  out.triangle = static_cast<std::int64_t>(t);
  out.point = s.best.point + impl.origin;
  out.normal = impl.face_normal[t];
  out.distance = std::sqrt(s.best_d2);
  Eigen::Vector3d pseudo = out.normal;
  const auto& tri = impl.triangles[t];
  switch (s.best.feature) {
    case TriangleFeature::kFace:
      break;
    case TriangleFeature::kEdgeAB:
    case TriangleFeature::kEdgeBC:
    case TriangleFeature::kEdgeCA: {
      const std::size_t e = 3 * t + (s.best.feature == TriangleFeature::kEdgeAB   ? 0
                                     : s.best.feature == TriangleFeature::kEdgeBC ? 1
                                                                                  : 2);
      pseudo = impl.edge_normal[e];
      out.on_boundary = impl.edge_on_boundary[e] != 0;
      break;
    }
    case TriangleFeature::kVertexA:
    case TriangleFeature::kVertexB:
    case TriangleFeature::kVertexC: {
      const int k = s.best.feature == TriangleFeature::kVertexA ? 0 : s.best.feature == TriangleFeature::kVertexB ? 1 : 2;
      const auto v = static_cast<std::size_t>(tri[k]);
      pseudo = impl.vertex_normal[v];
      out.on_boundary = impl.vertex_on_boundary[v] != 0;
      break;
    }
  }
  const Eigen::Vector3d diff = s.query - s.best.point;
  if (s.best.feature == TriangleFeature::kFace) {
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

ClosestPoint queryOne(const MeshIndex::Impl& impl, const Eigen::Vector3d& query, double max_distance) {
  if (!query.allFinite() || std::isnan(max_distance) || max_distance < 0.0) return {};
  QueryState state{&impl, query - impl.origin, std::numeric_limits<double>::infinity(), RTC_INVALID_GEOMETRY_ID, {}};
  RTCPointQuery q;
  q.x = static_cast<float>(state.query.x());
  q.y = static_cast<float>(state.query.y());
  q.z = static_cast<float>(state.query.z());
  q.time = 0.0f;
  q.radius = std::isfinite(max_distance) && max_distance < 1e30
                 ? static_cast<float>(max_distance) * (1.0f + 1e-6f) + impl.slack
                 : std::numeric_limits<float>::infinity();
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(impl.scene, &q, &context, pointQueryCallback, &state);
  if (state.best_triangle != RTC_INVALID_GEOMETRY_ID && std::sqrt(state.best_d2) > max_distance) return {};
  return finish(impl, state);
}

void buildTopology(MeshIndex::Impl& impl) {
  const std::size_t nt = impl.triangles.size(), nv = impl.vertices.size();
  impl.face_normal.resize(nt);
  impl.face_area.resize(nt);
  impl.vertex_normal.assign(nv, Eigen::Vector3d::Zero());
  double volume = 0.0;
  for (std::size_t t = 0; t < nt; ++t) {
    const auto& tri = impl.triangles[t];
    const Eigen::Vector3d& a = impl.vertices[static_cast<std::size_t>(tri[0])];
    const Eigen::Vector3d& b = impl.vertices[static_cast<std::size_t>(tri[1])];
    const Eigen::Vector3d& c = impl.vertices[static_cast<std::size_t>(tri[2])];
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
      const auto i = static_cast<std::uint64_t>(impl.triangles[t][e]);
      const auto j = static_cast<std::uint64_t>(impl.triangles[t][(e + 1) % 3]);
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

MeshIndex::MeshIndex(const io::Mesh& mesh) : impl_(std::make_unique<Impl>()) {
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
  impl.origin = 0.5 * (lo + hi);
  impl.vertices.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) impl.vertices.push_back(v - impl.origin);
  impl.triangles = mesh.triangles;
  impl.slack = static_cast<float>(1e-5 * std::max(1.0, (hi - lo).norm()));
  buildTopology(impl);

  impl.device = rtcNewDevice(nullptr);
  if (!impl.device) throw std::runtime_error("mesh index: Embree device could not be created");
  impl.scene = rtcNewScene(impl.device);
  rtcSetSceneBuildQuality(impl.scene, RTC_BUILD_QUALITY_MEDIUM);
  RTCGeometry geom = rtcNewGeometry(impl.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                         3 * sizeof(float), impl.vertices.size()));
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                            3 * sizeof(unsigned), impl.triangles.size()));
  if (!vb || !ib) {
    rtcReleaseGeometry(geom);
    throw std::runtime_error("mesh index: Embree could not allocate the mesh buffers");
  }
  for (std::size_t i = 0; i < impl.vertices.size(); ++i)
    for (int k = 0; k < 3; ++k) vb[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(impl.vertices[i][k]);
  for (std::size_t i = 0; i < impl.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) ib[3 * i + static_cast<std::size_t>(k)] = static_cast<unsigned>(impl.triangles[i][k]);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(impl.scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(impl.scene);
  if (rtcGetDeviceError(impl.device) != RTC_ERROR_NONE)
    throw std::runtime_error("mesh index: Embree could not build the BVH");
}

MeshIndex::~MeshIndex() = default;
MeshIndex::MeshIndex(MeshIndex&&) noexcept = default;
MeshIndex& MeshIndex::operator=(MeshIndex&&) noexcept = default;

ClosestPoint MeshIndex::closest(const Eigen::Vector3d& query, double max_distance) const {
  return queryOne(*impl_, query, max_distance);
}

void MeshIndex::closest(const std::vector<Eigen::Vector3d>& queries, const std::vector<double>& max_distance,
                        std::vector<ClosestPoint>& out, int threads) const {
  if (!max_distance.empty() && max_distance.size() != queries.size())
    throw std::invalid_argument("mesh index: " + std::to_string(max_distance.size()) + " bounds for " +
                                std::to_string(queries.size()) + " queries");
  out.resize(queries.size());
  const auto run = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, queries.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i)
                          out[i] = queryOne(*impl_, queries[i],
                                            max_distance.empty() ? std::numeric_limits<double>::infinity()
                                                                 : max_distance[i]);
                      });
  };
  if (threads <= 0) {
    run();
  } else {
    tbb::task_arena arena(threads);
    arena.execute(run);
  }
}

std::size_t MeshIndex::triangleCount() const { return impl_->triangles.size(); }
bool MeshIndex::closed() const { return impl_->closed; }
bool MeshIndex::flippedWinding() const { return impl_->flipped; }
Eigen::Vector3d MeshIndex::vertex(std::size_t triangle, int corner) const {
  return impl_->vertices[static_cast<std::size_t>(impl_->triangles.at(triangle)[corner])] + impl_->origin;
}
Eigen::Vector3d MeshIndex::faceNormal(std::size_t triangle) const { return impl_->face_normal.at(triangle); }
double MeshIndex::triangleArea(std::size_t triangle) const { return impl_->face_area.at(triangle); }
const char* MeshIndex::backend() { return "embree 3"; }

}  // namespace pivotal::pipeline
