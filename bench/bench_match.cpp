// Landmark matching by geometry (pivotal register --match auto): time per
// match against the number of model landmarks N, with 2 extra and 2 missing
// digitized points and FLE 0.5 mm, on random layouts in a 160 x 120 x 90 mm
// region. Counters: the triangle pairs tried and whether the answer was right.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <numeric>
#include <random>

#include "pivotal/register/landmark_matching.h"

namespace {

struct Layout {
  std::vector<Eigen::Vector3d> model, digitized;
  std::vector<long> truth;  // per digitized point: its model index, or -1
};

Layout layout(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 0.5 / std::sqrt(3.0));
  const auto inBox = [&] { return Eigen::Vector3d(160.0 * u(rng), 120.0 * u(rng), 90.0 * u(rng)); };
  Layout l;
  while (static_cast<int>(l.model.size()) < n) {
    const Eigen::Vector3d p = inBox();
    if (std::all_of(l.model.begin(), l.model.end(), [&](const Eigen::Vector3d& q) { return (p - q).norm() > 10.0; }))
      l.model.push_back(p);
  }
  const Eigen::Matrix3d r = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  std::vector<std::pair<Eigen::Vector3d, long>> pts;
  for (int k = 2; k < n; ++k)
    pts.emplace_back(r * l.model[k] + Eigen::Vector3d(0, 0, -1000) + Eigen::Vector3d(g(rng), g(rng), g(rng)), k);
  for (int k = 0; k < 2; ++k) pts.emplace_back(r * inBox() + Eigen::Vector3d(0, 0, -1000), -1);
  std::shuffle(pts.begin(), pts.end(), rng);
  for (const auto& [p, m] : pts) {
    l.digitized.push_back(p);
    l.truth.push_back(m);
  }
  return l;
}

void BM_MatchLandmarks(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<Layout> layouts;
  for (std::uint64_t s = 0; s < 16; ++s) layouts.push_back(layout(n, 100 + s));
  std::size_t k = 0, hypotheses = 0, right = 0, runs = 0;
  for (auto _ : state) {
    const Layout& l = layouts[k++ % layouts.size()];
    const pivotal::pipeline::LandmarkMatch m = pivotal::pipeline::matchLandmarks(l.digitized, l.model);
    hypotheses += m.hypotheses;
    bool ok = !m.ambiguous && m.best.pairs.size() == static_cast<std::size_t>(n - 2);
    for (const auto& [d, mi] : m.best.pairs) ok = ok && l.truth[d] == static_cast<long>(mi);
    right += ok ? 1 : 0;
    ++runs;
    benchmark::DoNotOptimize(m);
  }
  state.counters["hypotheses"] = static_cast<double>(hypotheses) / static_cast<double>(runs);
  state.counters["right"] = static_cast<double>(right) / static_cast<double>(runs);
}
BENCHMARK(BM_MatchLandmarks)->Arg(5)->Arg(6)->Arg(8)->Arg(10)->Arg(15)->Arg(20)->Arg(30)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
