#include "simulate_mesh.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pivotal/cal/numbers.h"
#include "pivotal/simulate/simulate_session.h"

namespace pivotal::pipeline {

namespace detail {

MeshGeometry::MeshGeometry(const io::Mesh& mesh) : mesh_(mesh) {
  if (mesh.triangles.empty()) throw std::invalid_argument("simulator: the mesh has no triangles");
  // A closed, consistently wound mesh has a positive signed volume when its
  // triangles wind outward; flip every normal otherwise.
  double volume = 0.0, area = 0.0;
  tri_normal_.reserve(mesh.triangles.size());
  vertex_normal_.assign(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (const auto& t : mesh.triangles) {
    const auto& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const auto& b = mesh.vertices[static_cast<std::size_t>(t[1])];
    const auto& c = mesh.vertices[static_cast<std::size_t>(t[2])];
    const Eigen::Vector3d n2 = (b - a).cross(c - a);
    volume += a.dot(b.cross(c)) / 6.0;
    area += 0.5 * n2.norm();
    cumulative_area_.push_back(area);
    centroid_ += 0.5 * n2.norm() * (a + b + c) / 3.0;
    tri_normal_.push_back(n2.normalized());
    for (int k = 0; k < 3; ++k) vertex_normal_[static_cast<std::size_t>(t[k])] += n2;
  }
  centroid_ /= area;
  const double sign = volume >= 0.0 ? 1.0 : -1.0;
  for (auto& n : tri_normal_) n *= sign;
  for (auto& n : vertex_normal_) n = (sign * n).normalized();
}

SurfacePoint MeshGeometry::sample(std::mt19937_64& rng) const {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double at = u(rng) * cumulative_area_.back();
  const auto t = static_cast<std::size_t>(std::lower_bound(cumulative_area_.begin(), cumulative_area_.end(), at) -
                                          cumulative_area_.begin());
  const auto& tri = mesh_.triangles[std::min(t, mesh_.triangles.size() - 1)];
  double r1 = u(rng), r2 = u(rng);
  if (r1 + r2 > 1.0) {
    r1 = 1.0 - r1;
    r2 = 1.0 - r2;
  }
  const auto& a = mesh_.vertices[static_cast<std::size_t>(tri[0])];
  const auto& b = mesh_.vertices[static_cast<std::size_t>(tri[1])];
  const auto& c = mesh_.vertices[static_cast<std::size_t>(tri[2])];
  return {a + r1 * (b - a) + r2 * (c - a), tri_normal_[t], t};
}

Eigen::Vector3d MeshGeometry::normalNear(const Eigen::Vector3d& point) const {
  std::size_t best = 0;
  double best_d = 1e300;
  for (std::size_t i = 0; i < mesh_.vertices.size(); ++i) {
    const double d = (mesh_.vertices[i] - point).squaredNorm();
    if (d < best_d && vertex_normal_[i].allFinite()) {
      best_d = d;
      best = i;
    }
  }
  return vertex_normal_[best];
}

std::vector<std::size_t> MeshGeometry::trianglesIn(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const {
  std::vector<std::size_t> out;
  for (std::size_t t = 0; t < mesh_.triangles.size(); ++t) {
    Eigen::Vector3d tlo = mesh_.vertices[static_cast<std::size_t>(mesh_.triangles[t][0])], thi = tlo;
    for (int k = 1; k < 3; ++k) {
      tlo = tlo.cwiseMin(mesh_.vertices[static_cast<std::size_t>(mesh_.triangles[t][k])]);
      thi = thi.cwiseMax(mesh_.vertices[static_cast<std::size_t>(mesh_.triangles[t][k])]);
    }
    if ((tlo.array() <= hi.array()).all() && (thi.array() >= lo.array()).all()) out.push_back(t);
  }
  return out;
}

std::optional<SurfacePoint> MeshGeometry::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_t,
                                               const std::vector<std::size_t>& candidates) const {
  // Möller–Trumbore (1997) ray/triangle intersection.
  std::optional<SurfacePoint> best;
  double best_t = max_t;
  for (const std::size_t t : candidates) {
    const auto& a = mesh_.vertices[static_cast<std::size_t>(mesh_.triangles[t][0])];
    const Eigen::Vector3d e1 = mesh_.vertices[static_cast<std::size_t>(mesh_.triangles[t][1])] - a;
    const Eigen::Vector3d e2 = mesh_.vertices[static_cast<std::size_t>(mesh_.triangles[t][2])] - a;
    const Eigen::Vector3d pv = dir.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-14) continue;
    const Eigen::Vector3d tv = origin - a;
    const double u = tv.dot(pv) / det;
    if (u < 0.0 || u > 1.0) continue;
    const Eigen::Vector3d qv = tv.cross(e1);
    const double v = dir.dot(qv) / det;
    if (v < 0.0 || u + v > 1.0) continue;
    const double dist = e2.dot(qv) / det;
    if (dist <= 0.0 || dist >= best_t) continue;
    best_t = dist;
    Eigen::Vector3d n = tri_normal_[t];
    if (n.dot(dir) > 0.0) n = -n;
    best = SurfacePoint{origin + dist * dir, n, t};
  }
  return best;
}

}  // namespace detail

std::vector<Eigen::Vector3d> pickSpreadVertices(const io::Mesh& mesh, int count) {
  std::vector<Eigen::Vector3d> out;
  if (mesh.vertices.empty() || count <= 0) return out;
  // Farthest-point sampling from the vertex farthest from the centroid.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : mesh.vertices) mean += v;
  mean /= static_cast<double>(mesh.vertices.size());
  std::vector<double> dist(mesh.vertices.size());
  for (std::size_t i = 0; i < dist.size(); ++i) dist[i] = (mesh.vertices[i] - mean).squaredNorm();
  for (int k = 0; k < count; ++k) {
    const auto next = static_cast<std::size_t>(std::max_element(dist.begin(), dist.end()) - dist.begin());
    out.push_back(mesh.vertices[next]);
    for (std::size_t i = 0; i < dist.size(); ++i)
      dist[i] = k == 0 ? (mesh.vertices[i] - out.back()).squaredNorm()
                       : std::min(dist[i], (mesh.vertices[i] - out.back()).squaredNorm());
  }
  return out;
}

io::Mesh makePhantomMesh(int rings, int segments) {
  if (rings < 4 || segments < 4) throw std::invalid_argument("makePhantomMesh: at least 4 rings and 4 segments");
  io::Mesh m;
  const double pi = kPi;
  const Eigen::Vector3d nose = Eigen::Vector3d(0.6, 0.5, 0.62).normalized();
  // A lumpy ellipsoid: no plane or axis of symmetry (the lumps and the nose
  // break them), so a registration to it is well posed.
  auto surface = [&](double theta, double phi) {
    const double ux = std::sin(theta) * std::cos(phi), uy = std::sin(theta) * std::sin(phi), uz = std::cos(theta);
    const double to_nose2 = 2.0 - 2.0 * (ux * nose.x() + uy * nose.y() + uz * nose.z());  // |u - nose|², both unit
    const double lump = 1.0 + 0.10 * std::sin(3.0 * phi) * std::sin(2.0 * theta) + 0.06 * std::cos(5.0 * theta + phi) +
                        0.25 * std::exp(-to_nose2 / 0.05);
    return Eigen::Vector3d(60.0 * ux * lump, 42.0 * uy * lump, 30.0 * uz * lump);
  };
  m.vertices.push_back(surface(0.0, 0.0));  // north pole
  for (int r = 1; r < rings; ++r)
    for (int s = 0; s < segments; ++s) m.vertices.push_back(surface(pi * r / rings, 2.0 * pi * s / segments));
  m.vertices.push_back(surface(pi, 0.0));  // south pole
  const int south = static_cast<int>(m.vertices.size()) - 1;
  auto ring = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) m.triangles.emplace_back(0, ring(1, s), ring(1, s + 1));
  for (int r = 1; r + 1 < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      m.triangles.emplace_back(ring(r, s), ring(r + 1, s), ring(r + 1, s + 1));
      m.triangles.emplace_back(ring(r, s), ring(r + 1, s + 1), ring(r, s + 1));
    }
  for (int s = 0; s < segments; ++s) m.triangles.emplace_back(south, ring(rings - 1, s + 1), ring(rings - 1, s));
  return m;
}

}  // namespace pivotal::pipeline
