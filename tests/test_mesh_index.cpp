// Exact closest points on meshes, through each BVH backend (Embree 3, VTK's
// static cell locator) with our triangle test, against a brute-force search
// over every triangle with an independent point-triangle distance (plane
// projection, else the nearest of the three edges), on random points near
// and far, points on edges and vertices, an open patch and slivers; bounded
// and hinted batches; one surface registration through either backend.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "cli_test_util.h"
#include "pivotal/register/mesh_index.h"
#include "pivotal/register/surface_registration.h"
#include "pivotal/simulate/simulate_session.h"
#include "surface_test_util.h"
#include "test_util.h"

namespace pivotal::pipeline {
namespace {

Eigen::Vector3d onSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& s, const Eigen::Vector3d& e) {
  const Eigen::Vector3d d = e - s;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - s).dot(d) / len2, 0.0, 1.0) : 0.0;
  return s + t * d;
}

// Independent of the library's region test: the projection onto the plane
// when it falls inside (barycentric by least squares), else the edges.
double bruteTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                     const Eigen::Vector3d& c) {
  double best =
      std::min({(onSegment(p, a, b) - p).norm(), (onSegment(p, b, c) - p).norm(), (onSegment(p, c, a) - p).norm()});
  const Eigen::Vector3d n2 = (b - a).cross(c - a);
  if (n2.norm() > 1e-12 * (b - a).squaredNorm()) {
    const Eigen::Vector3d n = n2.normalized();
    const Eigen::Vector3d proj = p - n.dot(p - a) * n;
    Eigen::Matrix<double, 3, 2> basis;
    basis << b - a, c - a;
    const Eigen::Vector2d uv = basis.colPivHouseholderQr().solve(proj - a);
    if (uv.x() >= 0.0 && uv.y() >= 0.0 && uv.sum() <= 1.0) best = std::min(best, std::abs(n.dot(p - a)));
  }
  return best;
}

double bruteMesh(const io::Mesh& m, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : m.triangles)
    best = std::min(
        best, bruteTriangle(p, m.vertices[static_cast<std::size_t>(t[0])], m.vertices[static_cast<std::size_t>(t[1])],
                            m.vertices[static_cast<std::size_t>(t[2])]));
  return best;
}

// An open, wavy height-field patch of 2·n² triangles over [0, 50]² mm.
io::Mesh makePatch(int n) {
  return test::heightFieldMesh(n, 50.0,
                               [](double x, double y) { return 3.0 * std::sin(x / 8.0) * std::cos(y / 11.0); });
}

// Queries of every kind around a mesh: near the surface, exactly on edges and
// vertices (and just off them), inside, and far away (1e4 mm).
std::vector<Eigen::Vector3d> queries(const io::Mesh& m, std::mt19937_64& rng, int count) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_int_distribution<std::size_t> tri(0, m.triangles.size() - 1);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < count; ++i) {
    const auto& t = m.triangles[tri(rng)];
    const Eigen::Vector3d a = m.vertices[static_cast<std::size_t>(t[0])];
    const Eigen::Vector3d b = m.vertices[static_cast<std::size_t>(t[1])];
    const Eigen::Vector3d c = m.vertices[static_cast<std::size_t>(t[2])];
    const Eigen::Vector3d jitter(g(rng), g(rng), g(rng));
    switch (i % 6) {
      case 0:
        out.push_back(a + u(rng) * (b - a));
        break;  // on an edge
      case 1:
        out.push_back(b);
        break;  // on a vertex
      case 2:
        out.push_back(c + 1e-3 * jitter);
        break;  // just off a vertex
      case 3:
        out.push_back((a + b + c) / 3.0 + 2.0 * jitter);
        break;  // near the surface
      case 4:
        out.push_back(1e4 * jitter.normalized());
        break;  // far away
      default:
        out.push_back(0.3 * (a + b + c) / 3.0 + 20.0 * jitter);
        break;  // inside / around
    }
  }
  return out;
}

void expectMatchesBruteForce(const io::Mesh& m, int count, std::uint64_t seed, MeshIndexBackend backend) {
  const MeshIndex index(m, {backend});
  ASSERT_EQ(index.backend(), backend);
  std::mt19937_64 rng(seed);
  const auto qs = queries(m, rng, count);
  std::vector<ClosestPoint> batch;
  index.closest(qs, {}, batch, 2);
  for (std::size_t i = 0; i < qs.size(); ++i) {
    const double truth = bruteMesh(m, qs[i]);
    const ClosestPoint one = index.closest(qs[i]);
    ASSERT_TRUE(one.found()) << "query " << i;
    const double tol = 1e-9 * std::max(1.0, qs[i].norm()) + 1e-9;
    EXPECT_NEAR(one.distance, truth, tol) << "query " << i << " at " << qs[i].transpose();
    EXPECT_NEAR((one.point - qs[i]).norm(), one.distance, tol);
    EXPECT_NEAR(std::abs(one.signed_distance), one.distance, tol);
    // The reported point lies on the reported triangle.
    const auto& t = m.triangles[static_cast<std::size_t>(one.triangle)];
    EXPECT_NEAR(bruteTriangle(one.point, m.vertices[static_cast<std::size_t>(t[0])],
                              m.vertices[static_cast<std::size_t>(t[1])], m.vertices[static_cast<std::size_t>(t[2])]),
                0.0, tol);
    EXPECT_EQ(batch[i].triangle, one.triangle);
    EXPECT_EQ(batch[i].distance, one.distance);
  }
}

// Every test runs through every backend this build has.
class MeshIndexBackends : public ::testing::TestWithParam<MeshIndexBackend> {
 protected:
  [[nodiscard]] MeshIndexOptions options() const { return {GetParam()}; }
};

std::vector<MeshIndexBackend> builtBackends() {
  std::vector<MeshIndexBackend> out;
  for (const auto b : {MeshIndexBackend::kEmbree, MeshIndexBackend::kVtk})
    if (meshIndexBackendAvailable(b)) out.push_back(b);
  return out;
}

INSTANTIATE_TEST_SUITE_P(Each, MeshIndexBackends, ::testing::ValuesIn(builtBackends()),
                         [](const ::testing::TestParamInfo<MeshIndexBackend>& p) {
                           return std::string(meshIndexBackendName(p.param));
                         });

TEST_P(MeshIndexBackends, ClosedPhantomMatchesBruteForce) {
  expectMatchesBruteForce(makePhantomMesh(30, 36), pivotal::test::scaled(600, 120), 11, GetParam());
}

TEST_P(MeshIndexBackends, OpenPatchMatchesBruteForce) {
  expectMatchesBruteForce(makePatch(20), pivotal::test::scaled(600, 120), 12, GetParam());
}

TEST_P(MeshIndexBackends, SliversMatchBruteForce) {
  // Fans of very thin triangles (aspect ratio ~1e5) and a needle.
  io::Mesh m;
  m.vertices.emplace_back(0.0, 0.0, 0.0);
  for (int i = 0; i <= 40; ++i) m.vertices.emplace_back(100.0, 1e-3 * i, 0.01 * std::sin(i));
  for (int i = 1; i <= 40; ++i) m.triangles.emplace_back(0, i, i + 1);
  const int base = static_cast<int>(m.vertices.size());
  m.vertices.emplace_back(0.0, 10.0, 0.0);
  m.vertices.emplace_back(50.0, 10.0, 1e-7);
  m.vertices.emplace_back(100.0, 10.0, 0.0);  // collinear-ish: a needle
  m.triangles.emplace_back(base, base + 1, base + 2);
  expectMatchesBruteForce(m, pivotal::test::scaled(600, 120), 13, GetParam());
}

TEST_P(MeshIndexBackends, DegenerateTrianglesMatchBruteForce) {
  // Zero-area triangles (repeated and collinear corners) beside a sound one,
  // and a mesh of nothing but a collinear triangle.
  io::Mesh m;
  m.vertices = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {20, 5, 3}, {30, 5, 3}, {40, 5, 3}};
  m.triangles = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(3, 4, 5), Eigen::Vector3i(3, 3, 4)};
  expectMatchesBruteForce(m, pivotal::test::scaled(300, 60), 14, GetParam());
  // A triangle that repeats a vertex, alone: nothing else covers its segment.
  io::Mesh lone;
  lone.vertices = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {20, 5, 3}, {30, 5, 3}};
  lone.triangles = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(3, 3, 4)};
  expectMatchesBruteForce(lone, pivotal::test::scaled(300, 60), 16, GetParam());
  io::Mesh needle;
  needle.vertices = {{0, 0, 0}, {5, 5, 5}, {10, 10, 10}};
  needle.triangles = {Eigen::Vector3i(0, 1, 2)};
  expectMatchesBruteForce(needle, pivotal::test::scaled(120, 30), 15, GetParam());
}

TEST_P(MeshIndexBackends, SignIsInsideOutsideOnAClosedMesh) {
  // The phantom is star-shaped about the origin: s·v is inside for s < 1 and
  // outside for s > 1 for every surface point v.
  const io::Mesh m = makePhantomMesh(40, 48);
  const MeshIndex index(m, options());
  EXPECT_TRUE(index.closed());
  EXPECT_FALSE(index.flippedWinding());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> s(0.2, 0.97), o(1.03, 3.0);
  std::uniform_int_distribution<std::size_t> v(0, m.vertices.size() - 1);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d p = m.vertices[v(rng)];
    EXPECT_LT(index.closest(s(rng) * p).signed_distance, 0.0);
    EXPECT_GT(index.closest(o(rng) * p).signed_distance, 0.0);
    EXPECT_EQ(index.closest(p).signed_distance, 0.0);
    EXPECT_FALSE(index.closest(p).on_boundary);
  }
  // The same mesh wound inward gives the same signs (the normals are flipped).
  io::Mesh inward = m;
  for (auto& t : inward.triangles) std::swap(t[1], t[2]);
  const MeshIndex flipped(inward, options());
  EXPECT_TRUE(flipped.flippedWinding());
  EXPECT_LT(flipped.closest(0.5 * m.vertices[7]).signed_distance, 0.0);
  EXPECT_GT(flipped.closest(1.5 * m.vertices[7]).signed_distance, 0.0);
}

TEST_P(MeshIndexBackends, OpenPatchSignAndBoundary) {
  const MeshIndex index(makePatch(10), options());
  EXPECT_FALSE(index.closed());
  const ClosestPoint above = index.closest({25.0, 25.0, 10.0});
  EXPECT_GT(above.signed_distance, 0.0);  // the patch winds with +z normals
  EXPECT_FALSE(above.on_boundary);
  EXPECT_NEAR(above.gradient.dot(above.normal), 1.0, 1e-12);
  EXPECT_LT(index.closest({25.0, 25.0, -10.0}).signed_distance, 0.0);
  const ClosestPoint beyond = index.closest({70.0, 25.0, 0.0});
  EXPECT_TRUE(beyond.on_boundary);
  EXPECT_NEAR(beyond.point.x(), 50.0, 1e-9);
}

// The pseudo-normals and boundary flags the index forms, against a plain
// reference built here with a map of edges: every vertex and edge midpoint
// queried exactly (distance 0, so the gradient is the feature's normalised
// pseudo-normal), on a closed mesh, the same wound inward, an open patch and
// a fin of three triangles on one edge (non-manifold). Vertices sit on even
// integers, so the midpoints and the region tests are exact: a point on an
// edge is never taken for a point inside the face by rounding.
io::Mesh onEvenIntegers(io::Mesh m, double scale) {
  for (auto& v : m.vertices) v = 2.0 * (0.5 * scale * v).array().round().matrix();
  return m;
}

struct ReferenceTopology {
  std::vector<Eigen::Vector3d> face, vertex;
  std::map<std::pair<int, int>, std::vector<int>> edges;  // (low, high) -> triangles, one per slot
  bool closed = true;
  explicit ReferenceTopology(const io::Mesh& m) : vertex(m.vertices.size(), Eigen::Vector3d::Zero()) {
    double volume = 0.0;
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
      const auto& tri = m.triangles[t];
      Eigen::Vector3d p[3];
      for (int k = 0; k < 3; ++k) p[k] = m.vertices[static_cast<std::size_t>(tri[k])];
      const Eigen::Vector3d n2 = (p[1] - p[0]).cross(p[2] - p[0]);
      face.push_back(n2.norm() > 0.0 ? Eigen::Vector3d(n2.normalized()) : Eigen::Vector3d::UnitZ());
      volume += p[0].dot(p[1].cross(p[2]));
      for (int k = 0; k < 3 && n2.norm() > 0.0; ++k) {
        const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], w = p[(k + 2) % 3] - p[k];
        vertex[static_cast<std::size_t>(tri[k])] +=
            std::acos(std::clamp(u.normalized().dot(w.normalized()), -1.0, 1.0)) * face.back();
      }
      for (int e = 0; e < 3; ++e) edges[std::minmax(tri[e], tri[(e + 1) % 3])].push_back(static_cast<int>(t));
    }
    for (const auto& [key, tris] : edges) closed = closed && tris.size() == 2;
    if (closed && volume < 0.0) {
      for (auto& n : face) n = -n;
      for (auto& n : vertex) n = -n;
    }
  }
  [[nodiscard]] Eigen::Vector3d edge(int i, int j) const {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const int t : edges.at(std::minmax(i, j))) sum += face[static_cast<std::size_t>(t)];
    return sum.normalized();
  }
  [[nodiscard]] bool boundaryVertex(int v) const {
    for (const auto& [key, tris] : edges)
      if (tris.size() == 1 && (key.first == v || key.second == v)) return true;
    return false;
  }
};

void expectReferenceTopology(const io::Mesh& m, MeshIndexBackend backend, bool closed, bool flipped) {
  const MeshIndex index(m, {backend});
  const ReferenceTopology ref(m);
  ASSERT_EQ(ref.closed, closed);
  EXPECT_EQ(index.closed(), closed);
  EXPECT_EQ(index.flippedWinding(), flipped);
  for (std::size_t v = 0; v < m.vertices.size(); ++v) {
    const ClosestPoint c = index.closest(m.vertices[v]);
    ASSERT_EQ(c.distance, 0.0) << "vertex " << v;
    EXPECT_LT((c.gradient - ref.vertex[v].normalized()).norm(), 1e-9) << "vertex " << v;
    EXPECT_EQ(c.on_boundary, ref.boundaryVertex(static_cast<int>(v))) << "vertex " << v;
  }
  for (const auto& [key, tris] : ref.edges) {
    if (key.first == key.second) continue;  // the repeated vertex's "edge" is a point: a vertex query above
    const Eigen::Vector3d mid =
        0.5 * (m.vertices[static_cast<std::size_t>(key.first)] + m.vertices[static_cast<std::size_t>(key.second)]);
    const ClosestPoint c = index.closest(mid);
    ASSERT_LT(c.distance, 1e-12) << "edge " << key.first << "-" << key.second;
    EXPECT_LT((c.gradient - ref.edge(key.first, key.second)).norm(), 1e-9) << "edge " << key.first << "-" << key.second;
    EXPECT_EQ(c.on_boundary, tris.size() == 1) << "edge " << key.first << "-" << key.second;
  }
}

TEST_P(MeshIndexBackends, PseudoNormalsAndBoundariesMatchAReference) {
  const io::Mesh closed = onEvenIntegers(makePhantomMesh(12, 14), 10.0);
  expectReferenceTopology(closed, GetParam(), true, false);
  io::Mesh inward = closed;
  for (auto& t : inward.triangles) std::swap(t[1], t[2]);
  expectReferenceTopology(inward, GetParam(), true, true);
  expectReferenceTopology(onEvenIntegers(makePatch(6), 10.0), GetParam(), false, false);
  // Three blades on the edge 0-1, one more triangle off a blade, three
  // blades on the edge 5-6 beyond it (other normals, so a lookup of the
  // wrong non-manifold edge shows), and a triangle that repeats a vertex
  // (zero area: its edge 1-5 counts twice, so 1-5 is shared three times).
  io::Mesh fin;
  fin.vertices = {{0, 0, 0},  {0, 0, 10},  {8, 0, 3},  {-4, 7, 5},  {-4, -7, 4},
                  {12, 6, 3}, {20, 14, 9}, {26, 4, 2}, {10, 18, 0}, {22, 20, -6}};
  fin.triangles = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(1, 0, 3), Eigen::Vector3i(0, 1, 4),
                   Eigen::Vector3i(2, 1, 5), Eigen::Vector3i(5, 6, 7), Eigen::Vector3i(6, 5, 8),
                   Eigen::Vector3i(5, 6, 9), Eigen::Vector3i(1, 1, 5)};
  expectReferenceTopology(fin, GetParam(), false, false);
}

TEST_P(MeshIndexBackends, BoundedQueries) {
  const io::Mesh m = makePhantomMesh(30, 36);
  const MeshIndex index(m, options());
  std::mt19937_64 rng(21);
  const auto qs = queries(m, rng, 300);
  std::vector<double> bounds;
  std::vector<ClosestPoint> unbounded, bounded;
  index.closest(qs, {}, unbounded, 2);
  for (const auto& c : unbounded) bounds.push_back(c.distance * (bounds.size() % 2 ? 1.5 : 0.5));
  index.closest(qs, bounds, bounded, 2);
  for (std::size_t i = 0; i < qs.size(); ++i) {
    if (i % 2 == 1 || unbounded[i].distance == 0.0) {
      ASSERT_TRUE(bounded[i].found()) << i;
      EXPECT_EQ(bounded[i].distance, unbounded[i].distance);
    } else {
      EXPECT_FALSE(bounded[i].found()) << i;
    }
  }
  EXPECT_FALSE(index.closest(Eigen::Vector3d(std::nan(""), 0.0, 0.0)).found());
  EXPECT_THROW(index.closest(qs, {1.0}, bounded), std::invalid_argument);
}

TEST_P(MeshIndexBackends, HintsNeverChangeTheAnswer) {
  // Hints too small (half the distance), exact, generous, zero, negative,
  // NaN and infinite: every answer is the unbounded one, and the searches
  // that found nothing within their hint are counted.
  const io::Mesh m = makePhantomMesh(30, 36);
  const MeshIndex index(m, options());
  std::mt19937_64 rng(22);
  const auto qs = queries(m, rng, 420);
  std::vector<ClosestPoint> unbounded, hinted;
  index.closest(qs, {}, unbounded, 2);
  std::vector<double> hints;
  std::size_t too_small = 0;
  for (std::size_t i = 0; i < qs.size(); ++i) {
    const double d = unbounded[i].distance;
    switch (i % 7) {
      case 0:
        hints.push_back(0.5 * d);
        too_small += d > 0.0;
        break;
      case 1:
        hints.push_back(d);
        break;
      case 2:
        hints.push_back(1.5 * d + 1.0);
        break;
      case 3:
        hints.push_back(0.0);
        too_small += d > 0.0;
        break;
      case 4:
        hints.push_back(-1.0);
        break;
      case 5:
        hints.push_back(std::nan(""));
        break;
      default:
        hints.push_back(std::numeric_limits<double>::infinity());
        break;
    }
  }
  const std::size_t retried = index.closestWithHints(qs, hints, hinted, 2);
  for (std::size_t i = 0; i < qs.size(); ++i) {
    ASSERT_TRUE(hinted[i].found()) << i;
    EXPECT_EQ(hinted[i].distance, unbounded[i].distance) << i;
    EXPECT_EQ(hinted[i].triangle, unbounded[i].triangle) << i;
    EXPECT_EQ(hinted[i].signed_distance, unbounded[i].signed_distance) << i;
  }
  EXPECT_EQ(retried, too_small);
  EXPECT_EQ(index.closestWithHints(qs, {}, hinted, 2), 0u);
  EXPECT_THROW((void)index.closestWithHints(qs, {1.0}, hinted), std::invalid_argument);
}

// A batch of 4096 queries or more is answered in Morton order, and an
// unbounded query starts from the previous answer's triangle: neither may
// change an answer. Strokes over the surface (as a sweep is digitized), then
// queries of every kind (ties on edges and vertices, far away, inside), in
// that order and shuffled; each batch answer must be the single query's,
// exactly: the same triangle, point and signed distance.
TEST_P(MeshIndexBackends, LargeBatchesAnswerAsSingleQueriesDo) {
  const io::Mesh m = makePhantomMesh(30, 36);
  const MeshIndex index(m, options());
  std::mt19937_64 rng(23);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_int_distribution<std::size_t> tri(0, m.triangles.size() - 1);
  std::vector<Eigen::Vector3d> qs;
  for (int stroke = 0; stroke < 20; ++stroke) {
    Eigen::Vector3d p = index.vertex(tri(rng), 0);
    Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    for (int i = 0; i < 160; ++i) {
      const ClosestPoint c = index.closest(p + 0.4 * dir);
      dir = (dir - dir.dot(c.normal) * c.normal).normalized();
      p = c.point;
      qs.push_back(p + 0.1 * Eigen::Vector3d(g(rng), g(rng), g(rng)));
    }
  }
  const auto mixed = queries(m, rng, 1800);
  qs.insert(qs.end(), mixed.begin(), mixed.end());
  ASSERT_GE(qs.size(), 4096u);
  std::vector<Eigen::Vector3d> shuffled = qs;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  for (const auto* batch : {&qs, &shuffled}) {
    std::vector<ClosestPoint> single;
    for (const auto& q : *batch) single.push_back(index.closest(q));
    std::vector<double> hints, bounds;
    for (std::size_t i = 0; i < single.size(); ++i) {
      hints.push_back(single[i].distance * (i % 3 == 0 ? 0.5 : i % 3 == 1 ? 1.0 : 3.0));
      bounds.push_back(single[i].distance * (i % 2 == 0 ? 0.5 : 2.0));
    }
    for (const BatchOrder order : {BatchOrder::kSpatial, BatchOrder::kAsGiven}) {
      std::vector<ClosestPoint> unbounded, hinted, bounded;
      index.closest(*batch, {}, unbounded, 2, order);
      (void)index.closestWithHints(*batch, hints, hinted, 2, order);
      index.closest(*batch, bounds, bounded, 2, order);
      for (std::size_t i = 0; i < batch->size(); ++i) {
        SCOPED_TRACE(testing::Message() << "query " << i << (batch == &qs ? " in stroke order" : " shuffled")
                                        << (order == BatchOrder::kSpatial ? ", sorted" : ", as given"));
        for (const ClosestPoint* c : {&unbounded[i], &hinted[i]}) {
          ASSERT_EQ(c->triangle, single[i].triangle);
          ASSERT_EQ(c->point, single[i].point);
          ASSERT_EQ(c->signed_distance, single[i].signed_distance);
          ASSERT_EQ(c->gradient, single[i].gradient);
        }
        if (i % 2 == 1 || single[i].distance == 0.0) {
          ASSERT_EQ(bounded[i].triangle, single[i].triangle);
          ASSERT_EQ(bounded[i].point, single[i].point);
        } else {
          ASSERT_FALSE(bounded[i].found());
        }
      }
    }
  }
}

// An ICP asks for the same points again and again as they settle:
// closestTracked keeps a point's triangle without a search when nothing
// else can have come nearer. Its answers must be the single queries' (or,
// with limits, the bounded ones') bit for bit, through steps that shrink as
// an ICP's do, a jump, a point that does not move, ties on edges and
// vertices, far points and hints or limits of every kind; and what it
// learnt must hold: every other triangle at least the clearance away.
TEST_P(MeshIndexBackends, TrackedAsksAnswerAsSingleQueriesDo) {
  for (const io::Mesh& m : {makePhantomMesh(20, 24), makePatch(12), onEvenIntegers(makePhantomMesh(6, 8), 10.0)}) {
    const MeshIndex index(m, options());
    std::mt19937_64 rng(41);
    std::normal_distribution<double> g(0.0, 1.0);
    const std::vector<Eigen::Vector3d> start = queries(m, rng, 600);
    TrackedQueries track;
    std::size_t skipped_small = 0, asked_small = 0;
    std::vector<Eigen::Vector3d> qs = start;
    const double steps[] = {0.0, 0.3, 0.03, 0.003, 3e-4, 0.0, 3e-5, 10.0, 1e-3, 1e-4};
    int ask = 0;
    for (const double step : steps) {
      // A small rigid motion of the whole batch, as an ICP step moves it.
      const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      const Eigen::Isometry3d T =
          Eigen::Translation3d(step * axis) * Eigen::AngleAxisd(step / 50.0, axis.unitOrthogonal());
      for (auto& q : qs) q = T * q;
      const bool limits = ask % 3 == 2;
      std::vector<ClosestPoint> single;
      std::vector<double> radius;
      for (std::size_t i = 0; i < qs.size(); ++i) {
        const ClosestPoint c = index.closest(qs[i]);
        const double scale = i % 4 == 0 ? 0.5 : i % 4 == 1 ? 1.0 : i % 4 == 2 ? 3.0 : -1.0;  // -1: none / NaN
        radius.push_back(scale > 0.0 ? c.distance * scale : std::numeric_limits<double>::quiet_NaN());
        single.push_back(limits ? index.closest(qs[i], radius.back()) : c);
      }
      std::vector<ClosestPoint> out;
      const std::size_t searched = index.closestTracked(qs, radius, 0.05, out, track, 2, BatchOrder::kSpatial, limits);
      ASSERT_EQ(out.size(), qs.size());
      for (std::size_t i = 0; i < qs.size(); ++i) {
        SCOPED_TRACE(testing::Message() << "ask " << ask << " (step " << step << " mm" << (limits ? ", limits" : "")
                                        << "), query " << i);
        ASSERT_EQ(out[i].found(), single[i].found());
        if (!single[i].found()) continue;
        ASSERT_EQ(out[i].triangle, single[i].triangle);
        ASSERT_EQ(out[i].point, single[i].point);
        ASSERT_EQ(out[i].signed_distance, single[i].signed_distance);
        ASSERT_EQ(out[i].gradient, single[i].gradient);
        ASSERT_EQ(out[i].on_boundary, single[i].on_boundary);
      }
      // What the track claims, against every triangle (a sample of points):
      // no triangle but the answer and its runner-ups (up to 3, in the
      // index's own numbering) is nearer than the clearance.
      for (std::size_t i = 0; i < qs.size(); i += 7) {
        if (!(track.clearance[i] > 0.0)) continue;
        const ClosestPoint nearest = index.closest(track.point[i]);
        const auto runner_ups = static_cast<std::size_t>(std::count_if(
            track.runner_up[i].begin(), track.runner_up[i].end(), [](std::uint32_t t) { return t != 0xffffffffu; }));
        std::size_t nearer = 0;
        for (std::size_t t = 0; t < m.triangles.size(); ++t) {
          if (static_cast<std::int64_t>(t) == nearest.triangle) continue;
          const auto& tri = m.triangles[t];
          const double d =
              bruteTriangle(track.point[i], m.vertices[static_cast<std::size_t>(tri[0])],
                            m.vertices[static_cast<std::size_t>(tri[1])], m.vertices[static_cast<std::size_t>(tri[2])]);
          nearer += d < track.clearance[i] * (1.0 - 1e-9) - 1e-9 ? 1 : 0;
        }
        ASSERT_LE(nearer, runner_ups) << "query " << i << ": triangles nearer than the clearance " << track.clearance[i]
                                      << " mm";
      }
      if (step <= 3e-4 && ask > 0) {
        asked_small += qs.size();
        skipped_small += qs.size() - searched;
      }
      ++ask;
    }
    if (index.backend() == MeshIndexBackend::kEmbree) {
      // Most points keep their triangle through the small steps (the ties on
      // edges and vertices, a third of these points, never do).
      EXPECT_GT(skipped_small, asked_small / 3) << skipped_small << " of " << asked_small;
    } else {
      EXPECT_EQ(skipped_small, 0u) << "the VTK backend learns no clearance";
    }
    // A track of another index (or another batch) counts as empty.
    const MeshIndex other(m, options());
    std::vector<ClosestPoint> out;
    EXPECT_EQ(other.closestTracked(qs, {}, 0.05, out, track, 2), qs.size());
    std::vector<Eigen::Vector3d> fewer(qs.begin(), qs.begin() + 10);
    EXPECT_EQ(index.closestTracked(fewer, {}, 0.05, out, track, 2), fewer.size());
  }
}

TEST_P(MeshIndexBackends, RejectsBadMeshes) {
  io::Mesh empty;
  EXPECT_THROW((MeshIndex{empty, options()}), std::invalid_argument);
  io::Mesh bad;
  bad.vertices = {Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()};
  bad.triangles = {Eigen::Vector3i(0, 1, 3)};
  EXPECT_THROW((MeshIndex{bad, options()}), std::invalid_argument);
}

TEST_P(MeshIndexBackends, RealLegoPhantom) {
  PIVOTAL_REQUIRE_SHARED("plus/LegoPhantom.stl");
  const io::Mesh m = io::readMesh((pivotal::test::sharedData() / "plus/LegoPhantom.stl").string());
  const MeshIndex index(m, options());
  std::mt19937_64 rng(31);
  const auto qs = queries(m, rng, pivotal::test::scaled(200, 40));
  for (const auto& q : qs) EXPECT_NEAR(index.closest(q).distance, bruteMesh(m, q), 1e-9 * std::max(1.0, q.norm()));
}

TEST_P(MeshIndexBackends, SurfaceRegistrationThroughEitherBackend) {
  // The same sweep registered through this backend and through the default
  // one: the same transform (the correspondences are the same exact closest
  // points), and both at the truth.
  const io::Mesh m = makePhantomMesh(60, 72);
  const MeshIndex index(m, options());
  const MeshIndex reference(m);
  const auto sweep = test::sessionSweep(m, 0.1, 0.1, 4);
  Eigen::Isometry3d start = sweep.model_from_reference;
  start.prerotate(Eigen::AngleAxisd(4.0 * 3.14159265358979323846 / 180.0, Eigen::Vector3d(1, 2, 0.5).normalized()));
  start.pretranslate(Eigen::Vector3d(2.0, -3.0, 1.5));
  SurfaceRegistrationSettings settings;
  settings.threads = 2;
  const auto r = registerSurface(index, sweep.points, start.matrix(), settings);
  const auto ref = registerSurface(reference, sweep.points, start.matrix(), settings);
  const auto [rot, tra] = test::transformError(r.model_from_reference, sweep.model_from_reference);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(rot, 0.05);
  EXPECT_LT(tra, 0.1);
  EXPECT_LT((r.model_from_reference - ref.model_from_reference).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(r.iterations, ref.iterations);
  EXPECT_EQ(r.points_used, ref.points_used);
  EXPECT_NEAR(r.rms_mm, ref.rms_mm, 1e-9);
}

TEST(MeshIndex, BackendNames) {
  EXPECT_EQ(parseMeshIndexBackend("embree"), MeshIndexBackend::kEmbree);
  EXPECT_EQ(parseMeshIndexBackend("vtk"), MeshIndexBackend::kVtk);
  EXPECT_FALSE(parseMeshIndexBackend("VTK ").has_value());
  EXPECT_FALSE(parseMeshIndexBackend("octree").has_value());
  EXPECT_STREQ(meshIndexBackendName(MeshIndexBackend::kVtk), "vtk");
  EXPECT_TRUE(meshIndexBackendAvailable(MeshIndexBackend::kVtk));
  const MeshIndex index(makePatch(4));
  EXPECT_EQ(index.backend(),
            meshIndexBackendAvailable(MeshIndexBackend::kEmbree) ? MeshIndexBackend::kEmbree : MeshIndexBackend::kVtk);
}

TEST(MeshIndex, RegisterCliNamesTheBackend) {
  const auto help = test::runPivotal("register --help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.output.find("--mesh-index"), std::string::npos) << help.output;
  const auto bad = test::runPivotal("register --sweep s.pcd --mesh m.stl --mesh-index octree -o r.json");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("octree"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace pivotal::pipeline
