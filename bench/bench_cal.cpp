// Calibration benchmarks: the streamed least squares against a pass that only
// reads the same samples (the memory-bound floor), and the robust method on
// 10⁶ samples with a third outliers.
#include <benchmark/benchmark.h>

#include "pivotal/cal/pivot.h"
#include "pivotal/cal/pivot_lsq.h"
#include "pivotal/cal/simulate.h"

namespace pc = pivotal::cal;

namespace {

struct Arrays {
  std::vector<Eigen::Matrix3d> r;
  std::vector<Eigen::Vector3d> x;
  std::vector<pc::PivotSample> samples;
};

const Arrays& data(std::size_t n, double outliers) {
  static std::map<std::pair<std::size_t, int>, Arrays> cache;
  auto& a = cache[{n, static_cast<int>(outliers * 1000)}];
  if (a.r.empty()) {
    pc::PivotSimOptions o;
    o.samples = static_cast<int>(n);
    o.position_noise_mm = 0.2;
    o.orientation_noise_deg = 0.1;
    o.outlier_fraction = outliers;
    o.seed = 42;
    auto sim = pc::simulatePivot(o);
    for (const auto& s : sim.samples) {
      a.r.push_back(s.rotation);
      a.x.push_back(s.position);
    }
    a.samples = std::move(sim.samples);
  }
  return a;
}

// Seconds per sample, printed with an SI prefix ("5.1n" is 5.1 ns).
void perSample(benchmark::State& state, std::size_t n) {
  state.counters["per_sample"] = benchmark::Counter(
      static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// The floor: touch every number of every sample once.
void BM_ReadSamplesFloor(benchmark::State& state) {
  const auto& a = data(static_cast<std::size_t>(state.range(0)), 0.0);
  for (auto _ : state) {
    Eigen::Matrix3d sr = Eigen::Matrix3d::Zero();
    Eigen::Vector3d sx = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < a.r.size(); ++i) {
      sr += a.r[i];
      sx += a.x[i];
    }
    benchmark::DoNotOptimize(sr);
    benchmark::DoNotOptimize(sx);
  }
  perSample(state, a.r.size());
}

void BM_LeastSquaresSerial(benchmark::State& state) {
  const auto& a = data(static_cast<std::size_t>(state.range(0)), 0.0);
  for (auto _ : state) {
    pc::PivotAccumulator acc;
    for (std::size_t i = 0; i < a.r.size(); ++i) acc.add(a.r[i], a.x[i]);
    auto sol = pc::solve(acc);
    benchmark::DoNotOptimize(sol);
  }
  perSample(state, a.r.size());
}

void BM_LeastSquaresParallel(benchmark::State& state) {
  const auto& a = data(static_cast<std::size_t>(state.range(0)), 0.0);
  for (auto _ : state) {
    auto sol = pc::solve(pc::accumulate(a.r.data(), a.x.data(), a.r.size()));
    benchmark::DoNotOptimize(sol);
  }
  perSample(state, a.r.size());
}

// The whole calibratePivot (checks, fit, every quality measure) for reference.
void BM_CalibrateFull(benchmark::State& state) {
  const auto method = static_cast<pc::PivotMethod>(state.range(1));
  const double outliers = method == pc::PivotMethod::kRobust ? 1.0 / 3.0 : 0.0;
  const auto& a = data(static_cast<std::size_t>(state.range(0)), outliers);
  pc::PivotOptions o;
  o.method = method;
  for (auto _ : state) {
    auto r = pc::calibratePivot(a.samples, o);
    benchmark::DoNotOptimize(r.tip_offset_mm);
  }
  state.SetLabel(pc::toString(method) + std::string(outliers > 0 ? " (1/3 outliers)" : ""));
}

}  // namespace

BENCHMARK(BM_ReadSamplesFloor)->RangeMultiplier(10)->Range(100, 1000000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LeastSquaresSerial)->RangeMultiplier(10)->Range(100, 1000000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LeastSquaresParallel)->RangeMultiplier(10)->Range(100, 1000000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CalibrateFull)
    ->Args({1000000, static_cast<int>(pc::PivotMethod::kRobust)})
    ->Args({1000000, static_cast<int>(pc::PivotMethod::kLeastSquares)})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
