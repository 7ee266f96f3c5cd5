#pragma once
// Exact closest point on one triangle, with the feature it lies on (the face
// interior, an edge or a vertex): the per-primitive test a BVH point query
// needs. Embree's rtcPointQuery walks its BVH and hands each candidate
// triangle to a callback; the distance to the triangle is ours to compute.
// Region-based method of Ericson, Real-Time Collision Detection (2005) §5.1.5,
// in double.

#include <Eigen/Geometry>
#include <cstdint>

namespace pivotal::pipeline::detail {

/// Where on the triangle (a, b, c) the closest point lies.
enum class TriangleFeature : std::uint8_t {
  kFace,
  kEdgeAB,
  kEdgeBC,
  kEdgeCA,
  kVertexA,
  kVertexB,
  kVertexC,
};

struct TriangleClosest {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  TriangleFeature feature = TriangleFeature::kFace;
};

/// Closest point to p on the triangle (a, b, c) with unit normal `n`,
/// (b - a) x (c - a) normalised, or zero when that cross product is
/// (computed once per triangle, not per query).
/// Degenerate (zero-area) triangles are handled: the answer is then on one
/// of their edges.
TriangleClosest closestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c, const Eigen::Vector3d& n);

}  // namespace pivotal::pipeline::detail
