// Writing and reading a 10^6-point digitized cloud: PCD binary_compressed
// (the default), PCD binary and PLY binary. Reports time per run (Google
// Benchmark) and the file size in bytes (counter `bytes`). Every write goes
// through PCL to a temporary file, gets its metadata line and is written
// atomically (writeCloud), so the figures include that second pass.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <random>

#include "pivotal/io/cloud_io.h"

namespace {

namespace fs = std::filesystem;
using pivotal::io::CloudEncoding;
using pivotal::io::CloudPoint;

const std::vector<CloudPoint>& cloud() {
  static const std::vector<CloudPoint> pts = [] {
    // A sweep: points along strokes on a surface, 100 Hz epoch timestamps.
    std::mt19937_64 rng(3);
    std::normal_distribution<double> n(0.0, 0.1);
    std::vector<CloudPoint> v(1000000);
    for (std::size_t i = 0; i < v.size(); ++i) {
      const double s = static_cast<double>(i) * 0.01;
      v[i].position_mm = {40.0 * std::sin(0.01 * s) + n(rng), 0.05 * s + n(rng), -950.0 + 5.0 * std::cos(0.3 * s)};
      v[i].timestamp_s = 1778067471.318767 + s;
      v[i].frame = static_cast<std::int64_t>(i);
      v[i].distance_mm = static_cast<float>(n(rng));
    }
    return v;
  }();
  return pts;
}

std::string scratch(const char* name) {
  return (fs::temp_directory_path() / ("pivotal_bench_cloud_" + std::to_string(::getpid()) + name)).string();
}

void write(benchmark::State& state, const char* name, CloudEncoding enc) {
  const std::string path = scratch(name);
  const auto& pts = cloud();
  pivotal::io::CloudMetadata meta;
  meta.frame = "Reference";
  for (auto _ : state) pivotal::io::writeCloud(path, pts, meta, enc);
  state.counters["bytes"] = static_cast<double>(fs::file_size(path));
  state.counters["points"] = static_cast<double>(pts.size());
  fs::remove(path);
}

void read(benchmark::State& state, const char* name, CloudEncoding enc) {
  const std::string path = scratch(name);
  pivotal::io::writeCloud(path, cloud(), {}, enc);
  for (auto _ : state) benchmark::DoNotOptimize(pivotal::io::readCloud(path));
  state.counters["bytes"] = static_cast<double>(fs::file_size(path));
  fs::remove(path);
}

void BM_WritePcdCompressed(benchmark::State& s) { write(s, ".pcd", CloudEncoding::kBinaryCompressed); }
void BM_WritePcdBinary(benchmark::State& s) { write(s, ".pcd", CloudEncoding::kBinary); }
void BM_WritePlyBinary(benchmark::State& s) { write(s, ".ply", CloudEncoding::kBinary); }
void BM_ReadPcdCompressed(benchmark::State& s) { read(s, ".pcd", CloudEncoding::kBinaryCompressed); }
void BM_ReadPcdBinary(benchmark::State& s) { read(s, ".pcd", CloudEncoding::kBinary); }
void BM_ReadPlyBinary(benchmark::State& s) { read(s, ".ply", CloudEncoding::kBinary); }

BENCHMARK(BM_WritePcdCompressed)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WritePcdBinary)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WritePlyBinary)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadPcdCompressed)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadPcdBinary)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadPlyBinary)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
