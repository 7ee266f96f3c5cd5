#include "triangle_distance.h"

#include <algorithm>

namespace pivotal::pipeline::detail {

namespace {

// The closest of the three edges: the answer for a zero-area triangle.
TriangleClosest closestOnEdges(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c) {
  auto onSegment = [&p](const Eigen::Vector3d& s, const Eigen::Vector3d& e) {
    const Eigen::Vector3d d = e - s;
    const double len2 = d.squaredNorm();
    const double t = len2 > 0.0 ? std::min(1.0, std::max(0.0, (p - s).dot(d) / len2)) : 0.0;
    return Eigen::Vector3d(s + t * d);
  };
  TriangleClosest best{onSegment(a, b), TriangleFeature::kEdgeAB};
  const Eigen::Vector3d q_bc = onSegment(b, c), q_ca = onSegment(c, a);
  if ((q_bc - p).squaredNorm() < (best.point - p).squaredNorm()) best = {q_bc, TriangleFeature::kEdgeBC};
  if ((q_ca - p).squaredNorm() < (best.point - p).squaredNorm()) best = {q_ca, TriangleFeature::kEdgeCA};
  return best;
}

}  // namespace

TriangleClosest closestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c, const Eigen::Vector3d& n) {
  // Exactly zero area (a repeated corner, or three collinear ones): the
  // region tests below would divide 0 by 0 on an edge of zero length.
  if (n.x() == 0.0 && n.y() == 0.0 && n.z() == 0.0) return closestOnEdges(p, a, b, c);
  // Voronoi regions of the vertices, then of the edges, then the face, each
  // decided by barycentric-like dot products (Ericson §5.1.5).
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {a, TriangleFeature::kVertexA};

  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {b, TriangleFeature::kVertexB};

  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    return {a + v * ab, TriangleFeature::kEdgeAB};
  }

  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {c, TriangleFeature::kVertexC};

  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    return {a + w * ac, TriangleFeature::kEdgeCA};
  }

  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {b + w * (c - b), TriangleFeature::kEdgeBC};
  }

  const double sum = va + vb + vc;
  if (!(sum > 0.0)) return closestOnEdges(p, a, b, c);  // a sliver the tests above let through (rounding)
  // Inside the face: project along the unit normal rather than through the
  // barycentric ratios, which lose digits on slivers (products of long edges).
  return {p - n.dot(ap) * n, TriangleFeature::kFace};
}

}  // namespace pivotal::pipeline::detail
