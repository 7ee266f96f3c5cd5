// Exact closest points on meshes (Embree BVH + our triangle test) against a
// brute-force search over every triangle with an independent point-triangle
// distance (plane projection, else the nearest of the three edges), on random
// points near and far, points on edges and vertices, an open patch and slivers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pivotal/pipeline/mesh_index.h"
#include "pivotal/pipeline/simulate_session.h"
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
  double best = std::min({(onSegment(p, a, b) - p).norm(), (onSegment(p, b, c) - p).norm(),
                          (onSegment(p, c, a) - p).norm()});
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
    best = std::min(best, bruteTriangle(p, m.vertices[static_cast<std::size_t>(t[0])],
                                        m.vertices[static_cast<std::size_t>(t[1])],
                                        m.vertices[static_cast<std::size_t>(t[2])]));
  return best;
}

// An open, wavy height-field patch of 2·n² triangles over [0, 50]² mm.
io::Mesh makePatch(int n) {
  return test::heightFieldMesh(n, 50.0, [](double x, double y) { return 3.0 * std::sin(x / 8.0) * std::cos(y / 11.0); });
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
      case 0: out.push_back(a + u(rng) * (b - a)); break;                 // on an edge
      case 1: out.push_back(b); break;                                    // on a vertex
      case 2: out.push_back(c + 1e-3 * jitter); break;                    // just off a vertex
      case 3: out.push_back((a + b + c) / 3.0 + 2.0 * jitter); break;     // near the surface
      case 4: out.push_back(1e4 * jitter.normalized()); break;            // far away
      default: out.push_back(0.3 * (a + b + c) / 3.0 + 20.0 * jitter); break;  // inside / around
    }
  }
  return out;
}

void expectMatchesBruteForce(const io::Mesh& m, int count, std::uint64_t seed) {
  const MeshIndex index(m);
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

TEST(MeshIndex, ClosedPhantomMatchesBruteForce) {
  expectMatchesBruteForce(makePhantomMesh(30, 36), pivotal::test::scaled(600, 120), 11);
}

TEST(MeshIndex, OpenPatchMatchesBruteForce) { expectMatchesBruteForce(makePatch(20), pivotal::test::scaled(600, 120), 12); }

TEST(MeshIndex, SliversMatchBruteForce) {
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
  expectMatchesBruteForce(m, pivotal::test::scaled(600, 120), 13);
}

TEST(MeshIndex, SignIsInsideOutsideOnAClosedMesh) {
  // The phantom is star-shaped about the origin: s·v is inside for s < 1 and
  // outside for s > 1 for every surface point v.
  const io::Mesh m = makePhantomMesh(40, 48);
  const MeshIndex index(m);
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
  const MeshIndex flipped(inward);
  EXPECT_TRUE(flipped.flippedWinding());
  EXPECT_LT(flipped.closest(0.5 * m.vertices[7]).signed_distance, 0.0);
  EXPECT_GT(flipped.closest(1.5 * m.vertices[7]).signed_distance, 0.0);
}

TEST(MeshIndex, OpenPatchSignAndBoundary) {
  const MeshIndex index(makePatch(10));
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

TEST(MeshIndex, BoundedQueries) {
  const io::Mesh m = makePhantomMesh(30, 36);
  const MeshIndex index(m);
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

TEST(MeshIndex, RejectsBadMeshes) {
  io::Mesh empty;
  EXPECT_THROW(MeshIndex{empty}, std::invalid_argument);
  io::Mesh bad;
  bad.vertices = {Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()};
  bad.triangles = {Eigen::Vector3i(0, 1, 3)};
  EXPECT_THROW(MeshIndex{bad}, std::invalid_argument);
}

TEST(MeshIndex, RealLegoPhantom) {
  PIVOTAL_REQUIRE_SHARED("plus/LegoPhantom.stl");
  const io::Mesh m = io::readMesh((pivotal::test::sharedData() / "plus/LegoPhantom.stl").string());
  const MeshIndex index(m);
  std::mt19937_64 rng(31);
  const auto qs = queries(m, rng, pivotal::test::scaled(200, 40));
  for (const auto& q : qs) EXPECT_NEAR(index.closest(q).distance, bruteMesh(m, q), 1e-9 * std::max(1.0, q.norm()));
}

}  // namespace
}  // namespace pivotal::pipeline
