#pragma once
// 63-bit Morton codes (a Z-order curve): sorting by them puts points that
// are near each other in space near each other in memory. The mesh index
// orders its triangles so, the surface registration the queries of a level.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace pivotal::pipeline::detail {

/// Spreads the low 21 bits of x to every third bit.
inline std::uint64_t spreadBits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

/// Maps the box [lo, hi] onto the 21-bit grid of mortonCode.
inline Eigen::Vector3d mortonScale(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return (hi - lo).cwiseMax(1e-300).cwiseInverse() * double((1u << 21) - 1);
}

/// The Morton code of p in the box starting at lo, with `scale` from
/// mortonScale. Coordinates outside the grid (or NaN, from an overflowing
/// box) are clamped to it: the code only orders, it never indexes.
inline std::uint64_t mortonCode(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& scale) {
  std::uint64_t code = 0;
  for (int k = 0; k < 3; ++k) {
    double u = (p[k] - lo[k]) * scale[k];
    if (!(u > 0.0)) u = 0.0;
    if (u > double((1u << 21) - 1)) u = double((1u << 21) - 1);
    code |= spreadBits(static_cast<std::uint64_t>(u)) << k;
  }
  return code;
}

/// Sorts `items`, indices of `points`, by the Morton codes of their points
/// in the bounding box of the finite ones; a point that is not finite goes
/// last. Ties keep the lower index first, so the order is the same every
/// run. Returns false, leaving `items` as they are, when they are in that
/// order already. `parallel`: keys and sort on oneTBB's threads (those of
/// the caller's task arena), else on the calling thread only. Instantiated
/// for std::uint32_t and std::size_t (morton.cpp).
template <class Index>
bool sortByMorton(const std::vector<Eigen::Vector3d>& points, std::vector<Index>& items, bool parallel);

}  // namespace pivotal::pipeline::detail
