// The Morton sort of morton.h: the mesh index orders large query batches
// with it, the surface registration the points of each level.
#include "morton.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cstddef>
#include <limits>
#include <utility>

namespace pivotal::pipeline::detail {

template <class Index>
bool sortByMorton(const std::vector<Eigen::Vector3d>& points, std::vector<Index>& items, bool parallel) {
  if (items.size() < 2) return false;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Index i : items)
    if (points[i].allFinite()) {
      lo = lo.cwiseMin(points[i]);
      hi = hi.cwiseMax(points[i]);
    }
  const Eigen::Vector3d scale = mortonScale(lo, hi);
  // (code, index): unique, so any sort gives the same order.
  std::vector<std::pair<std::uint64_t, Index>> keys(items.size());
  const auto fill = [&](std::size_t begin, std::size_t end) {
    for (std::size_t j = begin; j != end; ++j) {
      const Eigen::Vector3d& p = points[items[j]];
      keys[j] = {p.allFinite() ? mortonCode(p, lo, scale) : std::numeric_limits<std::uint64_t>::max(), items[j]};
    }
  };
  if (parallel)
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, keys.size(), 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) { fill(r.begin(), r.end()); });
  else
    fill(0, keys.size());
  if (std::is_sorted(keys.begin(), keys.end())) return false;
  if (parallel)
    tbb::parallel_sort(keys.begin(), keys.end());
  else
    std::sort(keys.begin(), keys.end());
  for (std::size_t j = 0; j < keys.size(); ++j) items[j] = keys[j].second;
  return true;
}

template bool sortByMorton<std::uint32_t>(const std::vector<Eigen::Vector3d>&, std::vector<std::uint32_t>&, bool);
template bool sortByMorton<std::size_t>(const std::vector<Eigen::Vector3d>&, std::vector<std::size_t>&, bool);

}  // namespace pivotal::pipeline::detail
